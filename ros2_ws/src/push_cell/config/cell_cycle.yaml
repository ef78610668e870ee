# cell_cycle_node (push_cell): grasp when a grasp is good, push when it pays.
cell_cycle_node:
  ros__parameters:
    decision: threshold            # threshold (Algorithm 1) | value (calibrated Psi_p > Q_o*, Section III) | grasp_only
    quality_threshold: 0.5         # threshold mode: grasp when Q_o* > this
    policy: boundary_shear         # value mode needs sim_lookahead or quality_lookahead
    max_actions: 50
    max_consecutive_failures: 2    # failed actions in a row (VGN's 2); a push that moved nothing counts
    max_pushes_between_picks: 3    # then grasp the best there is (or stop) until a pick
    grasps_per_object: 0           # 0 = grasp_quality_node's default
    capture_service: /capture      # '' with a free-running camera; the PhoXi: /phoxi_camera/trigger_frame
    capture_type: std_srvs/srv/Trigger  # the PhoXi: phoxi_camera_msgs/srv/TriggerFrame
    frame_acquisition_time: 0.0    # s; a free-running camera: its longest acquisition
    scene_timeout: 30.0            # s
    capture_retry: 5.0             # s; 0 = never re-capture
    service_timeout: 30.0          # s
    motion_timeout: 120.0          # s
    retries: 2
    moved_tolerance: 0.005         # m
    pusher_size: [0.02, 0.02, 0.05]  # m, depth, width, height: planner_node's pusher_size
    min_contact_points: 3          # send a push only if the swept pusher meets this many target points; 0 = no check
    node_timeout: 1.75             # s without /diagnostics from a node it calls: lost
    node_wait: 60.0                # s the cycle holds for a lost node, then stops with ERROR
    # value mode: predicted Q_o* after a push -> chance the next action picks (isotonic,
    # docs/results/clutter_removal/push_calibration/calibration.json; [0., 1.] both = raw)
    push_calibration_predicted: [0.9375]
    push_calibration_picked: [0.261364]
    # an object whose grasp missed, followed from scene to scene within this (floor plane)
    miss_radius: 0.04              # m
    # its grasps' quality -> chance they pick; [0., 1.] both = as it is (the map fitted in
    # docs/results/retry_memory/fit/calibration.json did not pick more held out)
    retry_calibration_predicted: [0.0, 1.0]
    retry_calibration_picked: [0.0, 1.0]
    autostart: false
