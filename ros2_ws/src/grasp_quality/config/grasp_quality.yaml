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
    jaw_max_approach_angle: 0.17453292519943295  # 10 deg from -z (push_core.gripper.GRASP_APPROACH_TILT_DEG)
    suction_cup_radius: 0.0075        # 15 mm cup
    suction_vacuum_force: 12.37002107350981       # N: 70 kPa on the cup area
    suction_max_approach_angle: 0.17453292519943295
    grasp_translation_sd: 0.002       # m, the cell's execution error (README)
    grasp_rotation_sd: 0.02           # rad
    object_translation_sd: 0.0        # m (folded into the grasp's)
    object_rotation_sd: 0.0           # rad
    # Monotone maps quality -> success probability, fitted on executed grasps
    # (grasp_quality.grippers.POINTS_*_CALIBRATION; docs/results/grasp_calibration_points9)
    jaw_calibration_quality: [0.056879, 0.097475, 0.154728, 0.228065, 0.252275, 0.262593, 0.273705, 0.279437, 0.304454, 0.342895, 0.439942, 0.554484, 0.584278, 0.597377, 0.624656, 0.669101, 0.699134, 0.717075, 0.764995, 0.822197, 0.844894]
    jaw_calibration_probability: [0.08046, 0.190476, 0.258333, 0.305556, 0.333333, 0.358209, 0.368421, 0.413793, 0.490385, 0.59322, 0.615894, 0.694444, 0.695652, 0.764706, 0.777778, 0.780822, 0.840909, 0.9, 0.905325, 0.965517, 1.0]
    suction_calibration_quality: [0.03125, 0.0625, 0.108333, 0.185617, 0.29517, 0.375, 0.40625, 0.4375, 0.500386, 0.577806, 0.625, 0.6875, 0.768592, 0.8125, 0.860491, 0.90625, 0.9375, 0.96875, 1.0]
    suction_calibration_probability: [0.107143, 0.121951, 0.146667, 0.228916, 0.327273, 0.40625, 0.484848, 0.541667, 0.54321, 0.591837, 0.625, 0.695122, 0.721519, 0.75, 0.803571, 0.83871, 0.840426, 0.857143, 0.907634]
