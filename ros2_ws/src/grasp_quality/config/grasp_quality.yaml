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
    # (grasp_quality.grippers.POINTS_*_CALIBRATION; docs/results/grasp_calibration_points7)
    jaw_calibration_quality: [0.045368, 0.085898, 0.152419, 0.2132, 0.235519, 0.25416, 0.274807, 0.317126, 0.380358, 0.414799, 0.445197, 0.488494, 0.517723, 0.528353, 0.559101, 0.589077, 0.619215, 0.658518, 0.681517, 0.698625, 0.711053, 0.732556, 0.759372, 0.791803, 0.822652, 0.846011]
    jaw_calibration_probability: [0.125, 0.153846, 0.233577, 0.246377, 0.344828, 0.354545, 0.429907, 0.496403, 0.549451, 0.559322, 0.602564, 0.617647, 0.648649, 0.666667, 0.672269, 0.681818, 0.765101, 0.785714, 0.814286, 0.837209, 0.852941, 0.902913, 0.90625, 0.92437, 0.979592, 1.0]
    suction_calibration_quality: [0.043629, 0.09375, 0.125, 0.15625, 0.1875, 0.21875, 0.265046, 0.324653, 0.375, 0.437911, 0.517636, 0.5625, 0.609783, 0.65625, 0.704257, 0.766533, 0.830676, 0.891218, 0.9375, 0.96875, 1.0]
    suction_calibration_probability: [0.135266, 0.157895, 0.189189, 0.216667, 0.245902, 0.27451, 0.277778, 0.361111, 0.413793, 0.486842, 0.514851, 0.553571, 0.634783, 0.65625, 0.688406, 0.738372, 0.790816, 0.822785, 0.854054, 0.866935, 0.913128]
