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
    jaw_max_approach_angle: 0.17453292519943295  # 10 deg from -z (push_core.gripper.JAW_APPROACH_TILT_DEG)
    suction_cup_radius: 0.0075        # 15 mm cup
    suction_vacuum_force: 12.37002107350981       # N: 70 kPa on the cup area
    suction_max_approach_angle: 0.3490658503988659  # 20 deg: the driver's limit
    # The driver's workspace rule (push_core.reach): grasps whose fingertip or pre-grasp
    # point leaves the footprint get no quality. The driver's values (yumi_driver_sim's
    # config/cell.yaml); cell.launch.py and sim.launch.py pass cell.yaml's over these.
    workspace_min: [-0.19, -0.14, 0.0]
    workspace_max: [0.19, 0.14, 0.25]
    approach_height: 0.15
    min_push_height: 0.005
    grasp_translation_sd: 0.002       # m, the cell's execution error (README)
    grasp_rotation_sd: 0.02           # rad
    object_translation_sd: 0.0        # m (folded into the grasp's)
    object_rotation_sd: 0.0           # rad
    # Monotone maps quality -> success probability, fitted on executed grasps
    # (grasp_quality.grippers.POINTS_*_CALIBRATION; docs/results/grasp_calibration_points11)
    jaw_calibration_quality: [0.028977, 0.064844, 0.097515, 0.109457, 0.156438, 0.208248, 0.235703, 0.251152, 0.262593, 0.273705, 0.298999, 0.343534, 0.406568, 0.490621, 0.559703, 0.633357, 0.693748, 0.741303, 0.782131, 0.820074, 0.844894]
    jaw_calibration_probability: [0.05, 0.136364, 0.217391, 0.235294, 0.260664, 0.278689, 0.297619, 0.318182, 0.38806, 0.421053, 0.473684, 0.532258, 0.593407, 0.59434, 0.711712, 0.80531, 0.853933, 0.893333, 0.909091, 0.971429, 1.0]
    suction_calibration_quality: [0.044271, 0.121875, 0.1875, 0.235035, 0.28125, 0.3125, 0.34375, 0.397959, 0.537294, 0.65625, 0.701389, 0.783385, 0.84375, 0.912024, 0.96875, 1.0]
    suction_calibration_probability: [0.135417, 0.163636, 0.25, 0.352113, 0.4, 0.411765, 0.461538, 0.571429, 0.59434, 0.631579, 0.666667, 0.720497, 0.787234, 0.797101, 0.877193, 0.894897]
    # The refined jaw candidates rescored by boosted trees on the points at the grasp
    # (grasp_quality.jaw_rerank; docs/results/grasp_calibration_points13); false: the map
    jaw_rerank: true
