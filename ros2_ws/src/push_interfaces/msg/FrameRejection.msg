# FrameRejection.msg — published on /perception/rejected by segmentation_node for every
# cloud it skipped (no scene was published for it).
std_msgs/Header header              # the cloud's header as received (its stamp and frame)
string cause                        # short name: units, byte_order, incoherent, below_floor, out_of_view, not_floor, ...
string message                      # why, as the node logs it
