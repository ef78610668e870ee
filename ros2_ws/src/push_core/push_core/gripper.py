"""The cell's gripper, once: the ABB YuMi SmartGripper's jaws and suction cup (SI units).

Grasp quality (``grasp_quality``), the simulated grasps (``push_sim``) and the driver
(``yumi_driver_sim``) all read these dataclasses. Each field names its source:
``[DN2]`` Mahler et al., Dex-Net 2.0 (RSS 2017); ``[DN3]`` Mahler et al., Dex-Net 3.0
(ICRA 2018); ``[YuMi]`` the ABB YuMi smart gripper as fixed in docs/CONVENTIONS.md;
``[ours]`` a choice of this project, with the reason in the comment.
"""

from dataclasses import dataclass
import math

import numpy as np
from push_core.validation import check_positive_fields

#: Largest angle between a grasp's approach and straight down, degrees: the real driver's
#: limit, the one limit of every package (grasp quality samples within it, the sim and the
#: real driver refuse beyond it). yumi_motion's IK tilts the tool along the approach; the
#: driver plans 183 of 200 random suction grasps at 20 deg, nearly every refusal an
#: approach whose pre-grasp point leaves the bin near a wall
#: (docs/results/tilt_cone/reach.json).
MAX_APPROACH_TILT_DEG = 20.0
#: :data:`MAX_APPROACH_TILT_DEG` in radians.
MAX_APPROACH_TILT = math.radians(MAX_APPROACH_TILT_DEG)
#: The jaws' default tilt limit, degrees: below the driver's. The observed jaw model
#: approaches straight down, and the jaw models and their calibration were made with
#: 10 deg [ours].
JAW_APPROACH_TILT_DEG = 10.0
#: The cup's default tilt limit, degrees: the driver's. A cup seals on a face that leans;
#: pile_5 declutter with it: docs/results/grasp_calibration_points11 [ours].
SUCTION_APPROACH_TILT_DEG = MAX_APPROACH_TILT_DEG


def check_approach_angle(angle: float) -> float:
    """``angle`` (rad) if within the real driver's :data:`MAX_APPROACH_TILT`, else ValueError."""
    if not 0.0 < float(angle) <= MAX_APPROACH_TILT + 1e-12:
        raise ValueError(f'expected max_approach_angle in (0, {MAX_APPROACH_TILT:.6f}] rad '
                         f'(the driver executes grasps within {MAX_APPROACH_TILT_DEG:.0f} deg '
                         f'of straight down), got {angle}')
    return float(angle)


def approach_tilt_deg(approach) -> float:
    """Degrees between an approach vector (3,) (any length; a grasp frame's z column)
    and straight down: what :data:`MAX_APPROACH_TILT_DEG` limits."""
    z = np.asarray(approach, dtype=np.float64)
    norm = float(np.linalg.norm(z))
    if z.shape != (3,) or not np.isfinite(norm) or norm == 0.0:
        raise ValueError(f'expected a finite non-zero approach vector (3,), got {z.tolist()}')
    return math.degrees(math.acos(float(np.clip(-z[2] / norm, -1.0, 1.0))))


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
        Largest angle between the approach and -z, rad, at most
        :data:`MAX_APPROACH_TILT` [ours: :data:`JAW_APPROACH_TILT_DEG`, 10 deg; a top-down
        bin picker, Danielczuk et al. 2018 Sec. III, reaches into the bin from above].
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
    max_approach_angle: float = math.radians(JAW_APPROACH_TILT_DEG)
    torsional_friction: float = 0.5
    num_pad_rays: int = 5
    pad_compliance: float = 0.001

    def __post_init__(self):
        check_positive_fields(self, allow_zero=('min_width',))
        check_approach_angle(self.max_approach_angle)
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
        Largest angle between the approach and -z, rad, at most
        :data:`MAX_APPROACH_TILT` [ours: :data:`SUCTION_APPROACH_TILT_DEG`, 20 deg].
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
    max_approach_angle: float = math.radians(SUCTION_APPROACH_TILT_DEG)
    cup_length: float = 0.015
    shaft_size: tuple = (0.020, 0.020, 0.060)
    hole_tolerance: float = 0.002

    def __post_init__(self):
        check_positive_fields(self)
        check_approach_angle(self.max_approach_angle)
        if self.num_perimeter < 3:
            raise ValueError(f'expected num_perimeter >= 3, got {self.num_perimeter}')


#: Largest MOVE_TO target of the SmartGripper RAPID program, mm (it clips there). Whether
#: the target is one finger's travel or the gap between the fingers is a property of the
#: cell's program: ``sg_target_is_gap`` (driver_node) says which; check it on the cell
#: (MOVE_TO 20 and measure: a 40 mm gap means one finger's travel).
SG_MAX_TARGET_MM = 25.0


def sg_target_from_opening(opening: float, target_is_gap: bool = False) -> float:
    """The SmartGripper MOVE_TO target (mm) that opens the jaws to ``opening`` (m gap).

    Raises
    ------
    ValueError
        If ``opening`` is negative, not finite, or beyond what the gripper opens
        (2 x :data:`SG_MAX_TARGET_MM` as one finger's travel, :data:`SG_MAX_TARGET_MM`
        as the gap): never clipped, so a grasp is not tried with jaws narrower than
        planned.
    """
    opening = float(opening)
    largest = SG_MAX_TARGET_MM / 1000.0 * (1.0 if target_is_gap else 2.0)
    if not (math.isfinite(opening) and 0.0 <= opening <= largest + 1e-9):
        raise ValueError(f'expected a jaw opening in [0, {1000.0 * largest:.0f}] mm (the '
                         f"SmartGripper's MOVE_TO range, target as "
                         f"{'the gap' if target_is_gap else 'one finger travel'}), got "
                         f'{1000.0 * opening:.1f} mm')
    return min(SG_MAX_TARGET_MM, 1000.0 * opening / (1.0 if target_is_gap else 2.0))
