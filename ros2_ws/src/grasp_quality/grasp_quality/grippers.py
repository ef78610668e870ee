"""Gripper and uncertainty models with ABB YuMi smart gripper defaults.

All values are SI (metres, radians, newtons). Each field names its source:
``[DN2]`` Mahler et al., Dex-Net 2.0 (RSS 2017); ``[DN3]`` Mahler et al., Dex-Net 3.0
(ICRA 2018); ``[YuMi]`` the ABB YuMi smart gripper as fixed in docs/CONVENTIONS.md;
``[ours]`` a choice of this package, with the reason in the comment.
"""

from dataclasses import dataclass, fields

import numpy as np
from push_core.validation import check_positive


def _check_fields(obj, allow_zero=()):
    for f in fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            check_positive(value, f.name, allow_zero=f.name in allow_zero)


@dataclass(frozen=True)
class ParallelJawGripper:
    """Parallel-jaw gripper; grasp frame x = jaw axis, z = approach, origin = jaw centre.

    Attributes
    ----------
    max_width : float
        Largest opening, m [YuMi: 0 to 50 mm].
    min_width : float
        Smallest graspable width, m [YuMi: 0].
    finger_radius : float
        Finger pad radius, m [YuMi: about 10 mm]; the pad is a disc normal to the jaw axis.
    finger_thickness : float
        Finger size along the jaw axis behind the pad, m [ours: 8 mm, YuMi finger].
    finger_length : float
        Finger length along the approach, m [ours: 40 mm, YuMi standard finger].
    palm_size : (3,) float
        Palm box (along jaw, across jaw, along approach), m [ours: YuMi gripper housing].
    grip_force : float
        Grip force, N [YuMi: 20 N]; force closure does not depend on it.
    max_approach_angle : float
        Largest angle between the approach and -z, rad [ours: 30 deg; a top-down bin
        picker, Danielczuk et al. 2018 Sec. III, reaches into the bin from above].
    torsional_friction : float
        Soft-finger torsional coefficient (torque = coefficient * radius * normal force)
        [DN2 uses soft-finger contacts; ours: 0.5 * finger radius lever].
    num_pad_rays : int
        Rays that sample the pad disc when the jaws close [ours: centre + 4 on the rim].
    pad_compliance : float
        Depth by which the soft pad deforms; pad rays within it of the first touch form
        the contact patch, m [ours: 1 mm, rubber finger pads].
    """

    max_width: float = 0.050
    min_width: float = 0.0
    finger_radius: float = 0.010
    finger_thickness: float = 0.008
    finger_length: float = 0.040
    palm_size: tuple = (0.070, 0.040, 0.050)
    grip_force: float = 20.0
    max_approach_angle: float = float(np.deg2rad(30.0))
    torsional_friction: float = 0.5
    num_pad_rays: int = 5
    pad_compliance: float = 0.001

    def __post_init__(self):
        _check_fields(self, allow_zero=('min_width',))
        if self.min_width >= self.max_width:
            raise ValueError(f'expected min_width < max_width, got {self.min_width} >= '
                             f'{self.max_width}')
        if len(self.palm_size) != 3 or min(self.palm_size) <= 0:
            raise ValueError(f'expected 3 positive palm_size values, got {self.palm_size}')


@dataclass(frozen=True)
class SuctionGripper:
    """Single suction cup; contact frame z = approach (into the object).

    Attributes
    ----------
    cup_radius : float
        Cup radius, m [YuMi: 15 mm diameter cup].
    num_perimeter : int
        Perimeter vertices of the spring model [DN3 Sec. IV-B uses a polygonal ring; ours 8].
    cone_height : float
        Height of the cup cone (apex above the contact), m [ours: = radius, 45 deg cone].
    max_strain : float
        Largest relative deformation of any perimeter, flexion or cone spring for a seal
        [DN3 Sec. IV-B: about 10 %].
    vacuum_force : float
        Vacuum force V, N [ours: 70 kPa ejector on a 15 mm cup, pi r^2 dP = 12.4 N].
    torsional_friction : float
        gamma in |tau_z| <= r gamma f_N [DN3 Sec. IV-C form; ours 0.5].
    elastic_limit : float
        kappa in |tau_x|, |tau_y| <= pi r kappa [DN3 Sec. IV-C form; ours V / pi, so the
        bending limit is V r, the moment at which one side of the lip unloads].
    max_approach_angle : float
        Largest angle between the approach and -z, rad [ours: 30 deg, top-down picker].
    cup_length : float
        Cup collision box along the approach, m [ours: 15 mm].
    shaft_size : (3,) float
        Suction tool box above the cup, m [ours: 20 x 20 x 60 mm].
    hole_tolerance : float
        Observed clouds: a perimeter ray with no cloud point within this distance (or
        twice the median point spacing, the larger) meets a hole, m [ours: 2 mm].
    """

    cup_radius: float = 0.0075
    num_perimeter: int = 8
    cone_height: float = 0.0075
    max_strain: float = 0.10
    vacuum_force: float = float(70e3 * np.pi * 0.0075 ** 2)
    torsional_friction: float = 0.5
    elastic_limit: float = float(70e3 * np.pi * 0.0075 ** 2 / np.pi)
    max_approach_angle: float = float(np.deg2rad(30.0))
    cup_length: float = 0.015
    shaft_size: tuple = (0.020, 0.020, 0.060)
    hole_tolerance: float = 0.002

    def __post_init__(self):
        _check_fields(self)
        if self.num_perimeter < 3:
            raise ValueError(f'expected num_perimeter >= 3, got {self.num_perimeter}')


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
        _check_fields(self, allow_zero=tuple(f.name for f in fields(self)))


#: The noise of quality on observed (segmented) clouds, what grasp_quality_node
#: evaluates with: calibrated like :class:`Uncertainty`'s defaults, on 658 grasps chosen
#: on segmented sim clouds (3 fused scans) and executed: 0.3 times the pre-calibration
#: pose deviations, friction sd 0.4 (ECE 0.125, from 0.218; docs/results/grasp_calibration).
OBSERVED_UNCERTAINTY = Uncertainty(grasp_translation=0.0015, grasp_rotation=0.0003,
                                   object_translation=0.0003, object_rotation=0.003,
                                   friction_sd=0.4, com_translation=0.00075)
