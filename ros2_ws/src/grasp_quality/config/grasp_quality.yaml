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
    # Monotone maps robust quality -> success probability, fitted on executed grasps
    # (grasp_quality.grippers.POINTS_*_CALIBRATION; docs/results/grasp_calibration_points2)
    jaw_calibration_quality: [0.108846, 0.214622, 0.403724, 0.523356, 0.571086, 0.631601, 0.691508, 0.74552, 0.780697]
    jaw_calibration_probability: [0.463415, 0.482759, 0.554585, 0.652174, 0.691358, 0.736842, 0.769231, 0.853659, 0.892857]
    suction_calibration_quality: [0.044085, 0.110887, 0.15625, 0.235169, 0.377604, 0.483929, 0.634267, 0.766509, 0.830163, 0.934429, 1.0]
    suction_calibration_probability: [0.25, 0.258065, 0.333333, 0.40678, 0.52381, 0.714286, 0.751724, 0.754717, 0.76087, 0.861272, 0.900763]
