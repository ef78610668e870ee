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
    # (grasp_quality.grippers.POINTS_*_CALIBRATION; docs/results/grasp_calibration_points4)
    jaw_calibration_quality: [0.227496, 0.354171, 0.532934, 0.624529, 0.67386, 0.700642, 0.714056, 0.798583, 0.863438, 0.874328, 0.888183]
    jaw_calibration_probability: [0.058824, 0.333333, 0.513514, 0.608696, 0.64, 0.714286, 0.727273, 0.788889, 0.833333, 0.9, 0.928571]
    suction_calibration_quality: [0.03125, 0.0625, 0.172535, 0.31108, 0.427591, 0.638178, 0.78125, 0.8125, 0.923878, 1.0]
    suction_calibration_probability: [0.1, 0.210526, 0.28169, 0.409091, 0.414634, 0.578313, 0.7, 0.818182, 0.837607, 0.896359]
