# planner_node parameters (push_planner). Lengths in metres, bin frame.
# ros2 run push_planner planner_node --ros-args --params-file $(ros2 pkg prefix push_planner)/share/push_planner/config/planner.yaml
planner_node:
  ros__parameters:
    policy: boundary_shear          # default when a request's policy is ''; any installed
                                    # policy (push_planner.registry), e.g. finger_clearance
    seed: 0                         # quasi_random draws: the same seed, the same pushes
    bin_frame: bin                  # scenes in any other frame are rejected
    bin_size: [0.40, 0.30, 0.10]    # inner length (x), width (y), wall height
    pusher_size: [0.02, 0.02, 0.05] # closed YuMi jaws: depth along push, width, height
    push_length: 0.10               # pusher travel before clipping to the bin
    push_height: 0.015              # jaw tips above the floor
    free_space_weight: 0.2          # lambda in d_min(p) - lambda * ||p - c|| (Section V)
    n_directions: 16                # uniform directions (max_clearance, free_space)
    resolution: 0.002               # image-space collision check pixel
    free_space_resolution: 0.004    # free-space point image pixel
    approach_clearance: 0.005       # jaws start this far behind the target
    wall_clearance: 0.0             # pusher box to walls; with a margin, narrow the driver's workspace too
    min_travel: 0.01                # shorter (clipped) pushes are rejected
    cluster_distance: 0.10          # cluster_diffusion: largest centroid distance in a cluster
    lookahead_workers: 2            # sim_lookahead: processes simulating its candidates (this one + helpers)
    lookahead_budget: 10.0          # s the lookahead policies may predict for; the rest are left out (said in the message)
    collision_backend: auto         # auto | fcl | image (auto: image for segmented scenes)
