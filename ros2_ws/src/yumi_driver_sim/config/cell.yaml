# driver_node parameters: the cell layout and hard safety limits (bin frame, SI units).
# Read by the node (--params-file / launch) and by yumi_motion.cell_layout in-process.
driver_node:
  ros__parameters:
    # Pose of the bin frame (floor centre, x along the bin length) in the YuMi base
    # frame [x, y, z, qx, qy, qz, qw]: 0.33 m in front of the robot, bin length across.
    base_to_bin: [0.33, 0.0, 0.01, 0.0, 0.0, 0.70710678, 0.70710678]
    # The planner's bound (pusher centre 10 mm inside the walls, wall_clearance 0); with a
    # safety margin m set both: this to the bin half size - 0.01 - m, the planner's
    # wall_clearance to m.
    workspace_min: [-0.19, -0.14, 0.0]
    workspace_max: [0.19, 0.14, 0.25]
    min_push_height: 0.005
    max_push_height: 0.08
    max_push_speed: 0.25
    push_speed: 0.05
    approach_speed: 0.1
    approach_height: 0.15
    min_transit_height: 0.12
    max_push_length: 0.45
    joint_speed_scale: 0.5
    arm: auto
    # Where grasps put the object (the output bin; see the package README): the box it
    # must lie in, and the place pose [x, y, z, qx, qy, qz, qw] of the fingertip (tool
    # down): 7 cm beyond the far (-y) wall, 0.15 m above the bin floor.
    place_min: [-0.45, -0.35, 0.05]
    place_max: [0.45, 0.35, 0.30]
    place_pose: [0.0, -0.22, 0.15, 1.0, 0.0, 0.0, 0.0]
