# grasp_quality_node parameters (grasp_quality). SI units, bin frame.
# ros2 run grasp_quality grasp_quality_node --ros-args --params-file $(ros2 pkg prefix grasp_quality)/share/grasp_quality/config/grasp_quality.yaml
grasp_quality_node:
  ros__parameters:
    bin_frame: bin                    # scenes in any other frame are rejected
    bin_size: [0.40, 0.30, 0.10]      # inner length (x), width (y), wall height
    seed: 0                           # every request uses this seed: same scene, same answer
    friction: 0.5                     # mean Coulomb friction (Dex-Net 2.0)
    friction_sd: 0.1                  # its sd (Dex-Net 2.0; README, Calibration)
    samples: 32                       # perturbation samples of the refined grasps
    screen_samples: 4                 # samples of the screening pass over all grasps
    refine_count: 5                   # best screened grasps per object and gripper refined
    grasps_per_object: 100            # per object and gripper; a request's nonzero value wins
    density: 300.0                    # kg/m^3: observed mass = occupied columns' volume * density
    max_best_grasps: 20               # length of best_grasps (best of each kind per object)
    jaw_max_width: 0.05               # YuMi smart gripper: 0 to 50 mm
    jaw_finger_radius: 0.01           # finger pad radius
    jaw_finger_length: 0.04           # finger length along the approach
    jaw_max_approach_angle: 0.17453292519943295  # 10 deg from -z: the driver's limit (push_core.gripper)
    suction_cup_radius: 0.0075        # 15 mm cup
    suction_vacuum_force: 12.37002107350981       # N: 70 kPa on the cup area
    suction_max_approach_angle: 0.17453292519943295
    grasp_translation_sd: 0.002       # m, the cell's execution error (README)
    grasp_rotation_sd: 0.02           # rad
    object_translation_sd: 0.0        # m (folded into the grasp's)
    object_rotation_sd: 0.0           # rad
    # Monotone maps quality -> success probability, fitted on executed grasps
    # (grasp_quality.grippers.POINTS_*_CALIBRATION; docs/results/grasp_calibration_points6)
    jaw_calibration_quality: [0.043098, 0.090246, 0.173197, 0.238119, 0.249749, 0.267455, 0.287153, 0.351377, 0.430082, 0.472516, 0.52708, 0.588914, 0.624923, 0.674889, 0.719967, 0.753402, 0.790617, 0.833376]
    jaw_calibration_probability: [0.12, 0.25, 0.260417, 0.357143, 0.4, 0.41573, 0.5, 0.521277, 0.57971, 0.642857, 0.663793, 0.714286, 0.767442, 0.844828, 0.888889, 0.907407, 0.957447, 1.0]
    suction_calibration_quality: [0.042898, 0.11, 0.15625, 0.231938, 0.324074, 0.375, 0.440341, 0.534766, 0.626502, 0.705196, 0.764785, 0.83113, 0.891576, 0.9375, 0.96875, 1.0]
    suction_calibration_probability: [0.109091, 0.186667, 0.21875, 0.247706, 0.388889, 0.423077, 0.469697, 0.4875, 0.653846, 0.686747, 0.752688, 0.798077, 0.826087, 0.868132, 0.875969, 0.919028]
