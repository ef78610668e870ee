# segmentation_node defaults for the cell (and the simulated cell).
# ros2 run push_perception segmentation_node --ros-args --params-file <this file>
segmentation_node:
  ros__parameters:
    bin_frame: bin
    sensor_frame: phoxi_camera_sensor # the PhoXi ROS 2 driver's frame_id; '' accepts any frame
    # Pose of the sensor frame in the bin frame, [x, y, z, qx, qy, qz, qw]:
    # p_bin = R p_sensor + t. Cell default: 0.80 m above the floor centre, looking
    # down (180 deg about x). Replace with the hand-eye calibration result.
    sensor_to_bin: [0.0, 0.0, 0.80, 1.0, 0.0, 0.0, 0.0]
    bin_size: [0.40, 0.30, 0.10]      # inner length (x), width (y), wall height; m
    voxel_size: 0.003                 # m; 0 disables downsampling
    cluster_tolerance: 0.01           # m (PCL)
    min_cluster_size: 20              # voxels (PCL; smaller clusters are dropped)
    max_cluster_size: 100000          # voxels (PCL; larger clusters are dropped)
    floor_margin: 0.005               # m above the floor plane counted as floor
    wall_margin: 0.005                # m from each wall counted as wall
    refit_floor: false                # refit the floor plane to absorb calibration error
    floor_band: 0.01                  # m around z = 0 used for the refit
    max_points: 4000000               # larger clouds are skipped with a warning
    segmentation_method: edges        # or 'euclidean' (the paper's clusters, unsplit)
    depth_jump: 0.01                  # edges: depth discontinuity, relative to depth (PCL)
    crease_angle: 0.4363323129985824  # rad (25 deg); edges: concave creases sharper split (LCCP)
    publish_markers: true
    min_floor_points: 1000            # an empty scene needs this many points on the bin floor
    stale_after: 5.0                  # s without a cloud: /diagnostics STALE
    min_floor_coverage: 0.6           # an empty scene needs the floor seen over this share of the bin
    min_floor_hole: 0.02              # m: and no unseen floor patch this wide enclosed by floor (0 = off)
    min_thin_height: 0.0015           # m: nor a floor patch that wide this high above it (0 = off)
    warn_period: 10.0                 # s: each cause of a skipped frame is logged at most once per period
