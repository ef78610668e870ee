# CycleStatus.msg — published on /cell_cycle/status by cell_cycle_node (push_cell).
std_msgs/Header header
string state                        # idle, running, stopped
uint32 actions                      # grasps + pushes executed (attempted) so far
uint32 picks                        # grasps that lifted an object out of the bin
uint32 grasp_failures               # grasps executed that picked nothing
uint32 pushes                       # pushes executed
uint32 pushes_without_motion        # executed pushes after which no object had moved
uint32 pushes_without_contact       # planned pushes not sent: the pusher would meet too few of the target's points
uint32 failures                     # actions that failed (grasp missed, push refused or failed)
uint32 consecutive_failures
string last_decision                # grasp, push or stop
string last_reason                  # why (quality, threshold, predicted value, stop cause)
float64 last_quality                # Q_o* of the scene the last decision was made on
uint32 run                          # runs started since the node started (1 = the first); 0 before any
uint32 frames_rejected              # this run: clouds taken after a motion that segmentation_node rejected
uint32 empty_scenes_contradicted    # this run: empty scenes a second, independent capture did not confirm
string degraded                     # what is degraded now ('' when nothing): waiting on a node, frames rejected, retrying
