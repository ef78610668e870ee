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
#: current model (issue 24, jaw grasps raised above where the open fingers land;
#: docs/results/grasp_calibration_points9/calibration.json): 3,858 grasps (1,601 jaw,
#: 2,257 suction), blocks of >= 10 grasps; in-sample ECE jaw 0.133 -> 0.014,
#: suction 0.077 -> 0.005.
POINTS_JAW_CALIBRATION = (
    (0.056879, 0.097475, 0.154728, 0.228065, 0.252275, 0.262593, 0.273705, 0.279437,
     0.304454, 0.342895, 0.439942, 0.554484, 0.584278, 0.597377, 0.624656, 0.669101,
     0.699134, 0.717075, 0.764995, 0.822197, 0.844894),
    (0.08046, 0.190476, 0.258333, 0.305556, 0.333333, 0.358209, 0.368421, 0.413793,
     0.490385, 0.59322, 0.615894, 0.694444, 0.695652, 0.764706, 0.777778, 0.780822,
     0.840909, 0.9, 0.905325, 0.965517, 1.0))
POINTS_SUCTION_CALIBRATION = (
    (0.03125, 0.0625, 0.108333, 0.185617, 0.29517, 0.375, 0.40625, 0.4375, 0.500386,
     0.577806, 0.625, 0.6875, 0.768592, 0.8125, 0.860491, 0.90625, 0.9375, 0.96875, 1.0),
    (0.107143, 0.121951, 0.146667, 0.228916, 0.327273, 0.40625, 0.484848, 0.541667,
     0.54321, 0.591837, 0.625, 0.695122, 0.721519, 0.75, 0.803571, 0.83871, 0.840426,
     0.857143, 0.907634))

#: The noise of the footprint-prism quality on observed (segmented) clouds (issue 12;
#: ``observed_model`` 'prism'): calibrated like :class:`Uncertainty`'s defaults, on 658
#: grasps chosen on segmented sim clouds (3 fused scans) and executed: 0.3 times the
#: pre-calibration pose deviations, friction sd 0.4 (ECE 0.125, from 0.218;
#: docs/results/grasp_calibration).
OBSERVED_UNCERTAINTY = Uncertainty(grasp_translation=0.0015, grasp_rotation=0.0003,
                                   object_translation=0.0003, object_rotation=0.003,
                                   friction_sd=0.4, com_translation=0.00075)
