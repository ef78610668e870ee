"""Uncertainty models of robust grasp quality; the gripper geometry is :mod:`push_core.gripper`.

All values are SI (metres, radians, newtons). Each field names its source:
``[DN2]`` Mahler et al., Dex-Net 2.0 (RSS 2017); ``[DN3]`` Mahler et al., Dex-Net 3.0
(ICRA 2018); ``[YuMi]`` the ABB YuMi smart gripper as fixed in docs/CONVENTIONS.md;
``[ours]`` a choice of this package, with the reason in the comment.
"""

from dataclasses import dataclass, fields

# The cell's gripper, defined once in push_core (re-exported: part of this module's API).
from push_core.gripper import ParallelJawGripper, SuctionGripper  # noqa: F401
from push_core.validation import check_positive_fields


@dataclass(frozen=True)
class Uncertainty:
    """Gaussian perturbations of robust quality [DN2 Sec. III; DN3 Sec. IV-D].

    The defaults are calibrated against grasps executed in the simulated cell (issue 12;
    ``push_experiment.grasp_calibration``, docs/results/grasp_calibration): the
    Dex-Net-style values the project started from (``PRE_CALIBRATION`` there: grasp 5 mm
    and 0.001 rad, object 1 mm and 0.01 rad, centre of mass 2.5 mm, friction sd 0.1)
    were strongly underconfident (executed success 0.82 against a mean prediction of
    0.41 for the jaws); on 1,022 executed mesh-quality grasps the lowest expected
    calibration error (0.099, from 0.259) is at 0.2 times those pose deviations with a
    friction sd of 0.4, which are the defaults below. That friction sd lies at the edge
    of the fit's grid and above the simulated cell's spread of friction (U(0.4, 0.8),
    sd 0.12): it widens the predictions where the model is too sure, it does not
    measure friction. Quality on observed clouds has its own fit
    (:data:`OBSERVED_UNCERTAINTY`).

    Attributes
    ----------
    grasp_translation, grasp_rotation : float
        Standard deviation of the gripper pose, m and rad [calibrated: 1 mm, 0.0002 rad].
    object_translation, object_rotation : float
        Standard deviation of the object pose (rotation about its centre of mass), m, rad
        [calibrated: 0.2 mm, 0.002 rad].
    friction_sd : float
        Standard deviation of the friction coefficient [calibrated: 0.4; DN2: 0.1].
    com_translation : float
        Standard deviation of the centre of mass (suction), m [calibrated: 0.5 mm].
    """

    grasp_translation: float = 0.001
    grasp_rotation: float = 0.0002
    object_translation: float = 0.0002
    object_rotation: float = 0.002
    friction_sd: float = 0.4
    com_translation: float = 0.0005

    def __post_init__(self):
        check_positive_fields(self, allow_zero=tuple(f.name for f in fields(self)))


#: The noise of quality planned on observed points (``QualityParams.observed_model``
#: 'points', grasp_quality_node's default): the cell's execution error itself (2 mm per
#: axis, 0.02 rad; ``push_experiment.config.CELL_GRASP_ERROR``, what the simulated and
#: the real cell apply) on the gripper pose, the object pose folded into it, friction sd
#: 0.1 (Dex-Net 2.0), centre of mass 2 mm. The earlier fit (0.3 times this, friction sd
#: 0.3; docs/results/grasp_calibration_points/fit.json) shrank the noise to lower the
#: ECE; issue 24's second pass keeps the physical noise and calibrates with a monotone
#: map instead (``QualityParams.jaw_calibration``, docs/results/grasp_calibration_points2).
POINTS_UNCERTAINTY = Uncertainty(grasp_translation=0.002, grasp_rotation=0.02,
                                 object_translation=0.0, object_rotation=0.0,
                                 friction_sd=0.1, com_translation=0.002)

#: Monotone maps (knots_x, knots_y) of the points model's quality (the jaws' hold
#: probability, :mod:`grasp_quality.jaw_hold`; suction's robust quality) to a success
#: probability per gripper (``QualityParams.jaw_calibration`` / ``suction_calibration``,
#: grasp_quality_node's ``*_calibration_quality`` / ``*_probability``): isotonic
#: regression on the executed grasps of fit heaps 2760..3059 of seed 2026 with the
#: current model (issue 24, the cup's cone 20 deg; docs/results/grasp_calibration_points11/
#: calibration.json, on grasp_calibration_points10's diagnosis rows): 4,340 grasps (1,601
#: jaw, 2,739 suction), blocks of >= 10 grasps; in-sample ECE jaw 0.134 -> 0.015,
#: suction 0.094 -> 0.006.
POINTS_JAW_CALIBRATION = (
    (0.028977, 0.064844, 0.097515, 0.109457, 0.156438, 0.208248, 0.235703, 0.251152, 0.262593,
     0.273705, 0.298999, 0.343534, 0.406568, 0.490621, 0.559703, 0.633357, 0.693748, 0.741303,
     0.782131, 0.820074, 0.844894),
    (0.05, 0.136364, 0.217391, 0.235294, 0.260664, 0.278689, 0.297619, 0.318182, 0.38806,
     0.421053, 0.473684, 0.532258, 0.593407, 0.59434, 0.711712, 0.80531, 0.853933, 0.893333,
     0.909091, 0.971429, 1.0))
POINTS_SUCTION_CALIBRATION = (
    (0.044271, 0.121875, 0.1875, 0.235035, 0.28125, 0.3125, 0.34375, 0.397959, 0.537294, 0.65625,
     0.701389, 0.783385, 0.84375, 0.912024, 0.96875, 1.0),
    (0.135417, 0.163636, 0.25, 0.352113, 0.4, 0.411765, 0.461538, 0.571429, 0.59434, 0.631579,
     0.666667, 0.720497, 0.787234, 0.797101, 0.877193, 0.894897))

#: The noise of the footprint-prism quality on observed (segmented) clouds (issue 12;
#: ``observed_model`` 'prism'): calibrated like :class:`Uncertainty`'s defaults, on 658
#: grasps chosen on segmented sim clouds (3 fused scans) and executed: 0.3 times the
#: pre-calibration pose deviations, friction sd 0.4 (ECE 0.125, from 0.218;
#: docs/results/grasp_calibration).
OBSERVED_UNCERTAINTY = Uncertainty(grasp_translation=0.0015, grasp_rotation=0.0003,
                                   object_translation=0.0003, object_rotation=0.003,
                                   friction_sd=0.4, com_translation=0.00075)
