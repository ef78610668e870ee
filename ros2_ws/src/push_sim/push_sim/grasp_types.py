"""The settings and the outcome of a simulated grasp (the request it executes:
:mod:`yumi_motion.grasp_request`).

Used by :func:`push_sim.grasp_execution.execute_grasp` (which re-exports them).
"""

from dataclasses import dataclass, field

import numpy as np
from push_core.gripper import ParallelJawGripper, SuctionGripper
from push_sim.suction_seal import SealParams


@dataclass(frozen=True)
class GraspExecParams:
    """Motion and success settings of simulated grasps (SI units).

    Attributes
    ----------
    jaw, suction : gripper models (``grasp_quality.grippers``), the quality model's.
    seal : SealParams
    lip_friction : float
        mu of the cup's wrench limits [``grasp_quality.evaluate.QualityParams.friction``].
    pad_friction : float
        pybullet friction of the finger pads; the contact's coefficient is its product
        with the heap's (0.4..0.8) [ours: 1.0, so the heap's].
    approach_speed : float
        Speed of the simulated approach, m/s [ours: 0.1].
    free_run : float
        Simulated length of the approach before the first contact-free point nearest
        the grasp, m [ours: 0.02].
    clearance : float
        Distance below which the free-line scan counts a body as touched, m.
    overshoot : float
        Suction: how far past the contact the guarded approach may go, m.
    contact_force : float
        The guarded approach stops when the gripper's contact forces sum above this, N.
    close_time : float
        Time the fingers are given to close, s (25 mm per finger at ``finger_speed``).
    finger_speed : float
        Largest finger speed, m/s [ours: 0.1].
    lift_height, lift_time : float
        Lift straight up, m, in s (minimum-jerk profile) [issue 12: 0.10 m].
    hold_time : float
        Held in the air for this long before success is judged, s [issue 12: 1 s].
    min_rise_fraction : float
        Success needs the object to rise at least this fraction of the lift.
    gripper_force : float
        Largest force of the constraint that moves the gripper, N.
    break_steps : int
        Consecutive steps over the seal's limit before it breaks.
    carry_speed : float
        With a place point: average speed of each straight segment of the carry and of
        the return, m/s (minimum-jerk profile: peak 1.9 times it) [ours: 0.25].
    release_time : float
        With a place point: time the gripper waits at the place point after letting go
        (after the jaws' ``close_time`` to open), s [ours: 0.3].
    position_noise, rotation_noise : float
        Standard deviation of the execution error added to the commanded grasp pose
        (per axis, m; rotation vector, rad), drawn from the ``rng`` given to
        :func:`execute_grasp` [default 0: the nominal grasp; a cell's hand-eye and
        robot errors are of the order of 1 mm].
    """

    jaw: ParallelJawGripper = field(default_factory=ParallelJawGripper)
    suction: SuctionGripper = field(default_factory=SuctionGripper)
    seal: SealParams = field(default_factory=SealParams)
    lip_friction: float = 0.5
    pad_friction: float = 1.0
    approach_speed: float = 0.1
    free_run: float = 0.02
    clearance: float = 0.002
    overshoot: float = 0.005
    contact_force: float = 5.0
    close_time: float = 0.35
    finger_speed: float = 0.1
    lift_height: float = 0.10
    lift_time: float = 0.6
    hold_time: float = 1.0
    min_rise_fraction: float = 0.8
    gripper_force: float = 300.0
    break_steps: int = 3
    carry_speed: float = 0.25
    release_time: float = 0.3
    position_noise: float = 0.0
    rotation_noise: float = 0.0

    def __post_init__(self):
        for name in ('lip_friction', 'pad_friction', 'approach_speed', 'free_run',
                     'clearance', 'overshoot', 'contact_force', 'close_time', 'finger_speed',
                     'lift_height', 'lift_time', 'hold_time', 'min_rise_fraction',
                     'gripper_force', 'carry_speed', 'release_time'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f'expected {name} > 0, got {value}')
        for name in ('position_noise', 'rotation_noise'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f'expected {name} >= 0, got {value}')
        if int(self.break_steps) < 1:
            raise ValueError(f'expected break_steps >= 1, got {self.break_steps}')


@dataclass
class GraspOutcome:
    """Result of :func:`execute_grasp`.

    Attributes
    ----------
    success : bool
    message : str
        Why it failed, or what was picked.
    phase : str
        The last phase reached: 'approach', 'close' or 'seal', 'lift', 'hold', and with
        a place point 'return' (after 'place' and 'release').
    rise : float
        Height the object's centre of mass rose by (at the end of the last phase), m.
    contact_stop : bool
        The guarded approach stopped on contact before the grasp pose.
    sealed : bool
        Suction: the cup sealed.
    duration : float
        Simulated seconds.
    object_id : int or None
        The heap id of the object the gripper closed or sealed on (None if none).
    canceled : bool
        ``should_cancel`` stopped the grasp (the gripper let go and left).
    failure : str
        '' on success, else one of :data:`FAILURE_KINDS`: 'collision' (the approach
        stopped on contact before the grasp pose and the grasp failed there),
        'closed_empty' (the jaws closed on nothing), 'slipped' (the object slipped out
        of the jaws or the seal broke during lift or hold, or it rose too little),
        'no_seal' (the cup did not seal), 'canceled', 'dropped' (with a place point:
        the object fell off the gripper during the carry, or came to rest outside the
        output area after the release).
    placed_at : tuple of 3 float or None
        With a place point: where the picked object was put (bin frame); None if it was
        not placed (no place point, or the grasp failed).
    dropped_to : str
        With a place point, after a drop (or a cancel) during the carry: where the
        object came to rest, 'bin' (back in the heap), 'output' (in the output area) or
        'outside' (on the table, in neither); '' otherwise.
    """

    success: bool
    message: str
    phase: str = 'approach'
    rise: float = 0.0
    contact_stop: bool = False
    sealed: bool = False
    duration: float = 0.0
    object_id: int | None = None
    canceled: bool = False
    failure: str = ''
    placed_at: tuple | None = None
    dropped_to: str = ''


#: The failure kinds of :attr:`GraspOutcome.failure` (the per-grasp log's column).
FAILURE_KINDS = ('collision', 'closed_empty', 'slipped', 'no_seal', 'canceled',
                 'dropped')
