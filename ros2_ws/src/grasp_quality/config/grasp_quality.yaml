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
    # (grasp_quality.grippers.POINTS_*_CALIBRATION; docs/results/grasp_calibration_points5)
    jaw_calibration_quality: [0.10865, 0.202559, 0.273838, 0.299839, 0.315373, 0.410167, 0.506948, 0.601554, 0.668172, 0.686655, 0.720043, 0.754533, 0.798599, 0.846806, 0.865781, 0.874951, 0.888504, 0.900047]
    jaw_calibration_probability: [0.0, 0.1, 0.119048, 0.307692, 0.375, 0.432432, 0.45098, 0.567568, 0.596774, 0.686275, 0.730061, 0.75, 0.761905, 0.844262, 0.857143, 0.9, 0.924528, 1.0]
    suction_calibration_quality: [0.03125, 0.0625, 0.09375, 0.167289, 0.25, 0.28125, 0.3125, 0.378205, 0.453547, 0.516859, 0.642346, 0.800761, 0.875, 0.944209, 1.0]
    suction_calibration_probability: [0.082353, 0.108108, 0.18, 0.244565, 0.30303, 0.405405, 0.448276, 0.461538, 0.486486, 0.565789, 0.648305, 0.771574, 0.8, 0.855978, 0.901892]
