"""Executing a grasp in the simulated cell: parallel jaws or the suction cup, in pybullet.

::

    outcome = execute_grasp(cell, 'parallel_jaw', position, quat_xyzw, width, object_id)
    outcome.success, outcome.message

A grasp is given as ``grasp_quality`` returns it (``grasp_quality.conversions.
grasp_msg_from_result``): ``position`` is the jaw centre (suction: the contact point),
the orientation's columns are x = jaw axis and z = approach (pointing from the gripper
into the bin), bin frame (the pybullet world of :class:`~yumi_driver_sim.sim_cell.
SimCell`).

The gripper is a free-floating body, not the YuMi arm. Reasons: the stand-in's IK
(``YumiKinematics.solve``) only points the tool straight down, while grasps approach up
to 30 deg from vertical; and a calibration needs thousands of grasps at well under a
second each. The free gripper is driven by a stiff fixed constraint (the arm's
position control) and has the geometry ``grasp_quality`` checks grasps with
(``grasp_quality.grippers.ParallelJawGripper``: fingers 8 x 20 x 40 mm at the full
50 mm opening, pads centred on the jaw centre, 70 x 40 x 50 mm palm behind them;
``SuctionGripper``: a 15 mm cup 15 mm long on a 20 x 20 x 60 mm shaft), so what the
quality model calls a collision is one here too; collisions of the arm's links above
the gripper are not modelled. Its pose never depends on the arm's joint state.

Parallel jaw (Dex-Net 2.0 style top-down grasp):

1. approach: the gripper, open, comes down the approach line from above the bin; the
   part of the line that is free (no body within ``clearance``, checked by pybullet's
   closest points) is skipped, the last ``free_run`` metres and beyond are simulated,
   as a guarded move that stops when the gripper feels more than ``contact_force``
   (fingers landing on a wall or on another object stop it there);
2. close: both fingers close with position control limited to the grip force (20 N);
3. lift: 0.10 m straight up with a minimum-jerk profile;
4. hold: 1 s. Success: the object rose at least ``min_rise_fraction`` of the lift and
   still touches both fingers.

Suction: approach along the contact normal (guarded, stops on contact), seal test
(:mod:`yumi_driver_sim.suction_seal`: ring of the cup cast onto the object), attach
with a fixed constraint at the lip, lift and hold; at every step the wrench the
constraint carries (gravity, inertia, the heap's contacts) is tested against the
seal's limit surface with the quality model's constants, and the seal breaks (the
constraint is removed) when it is exceeded for ``break_steps`` steps in a row.
Success: the seal held and the object rose with the cup.

A picked object leaves the bin (removed from the world and from ``cell.bodies``);
then (``settle=True``) the heap settles. Everything is deterministic: the same heap
state and grasp give the same outcome.
"""

from dataclasses import dataclass, field

from grasp_quality.grippers import ParallelJawGripper, SuctionGripper
import numpy as np
from numpy.typing import ArrayLike, NDArray
import pybullet
from scipy.spatial.transform import Rotation
from yumi_driver_sim import heap
from yumi_driver_sim.suction_seal import (lip_distance, ring_rays, seal_from_ring,
                                          SealParams, wrench_within_limits)

GRASP_KINDS = ('parallel_jaw', 'suction')
_FAR = [0.0, 0.0, 50.0]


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
    position_noise: float = 0.0
    rotation_noise: float = 0.0

    def __post_init__(self):
        for name in ('lip_friction', 'pad_friction', 'approach_speed', 'free_run',
                     'clearance', 'overshoot', 'contact_force', 'close_time', 'finger_speed',
                     'lift_height', 'lift_time', 'hold_time', 'min_rise_fraction',
                     'gripper_force'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f'expected {name} > 0, got {value}')
        for name in ('position_noise', 'rotation_noise'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f'expected {name} >= 0, got {value}')
        if int(self.break_steps) < 1:
            raise ValueError(f'expected break_steps >= 1, got {self.break_steps}')


@dataclass(frozen=True)
class GraspRequest:
    """A validated grasp (see :func:`check_grasp`): bin frame, rotation columns x = jaw
    axis, z = approach."""

    kind: str
    position: NDArray[np.float64]
    rotation: NDArray[np.float64]
    width: float
    object_id: int | None


@dataclass
class GraspOutcome:
    """Result of :func:`execute_grasp`.

    Attributes
    ----------
    success : bool
    message : str
        Why it failed, or what was picked.
    phase : str
        The last phase reached: 'approach', 'close' or 'seal', 'lift', 'hold'.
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


class _Canceled(Exception):
    pass


def check_grasp(kind: str, position: ArrayLike, orientation: ArrayLike, width: float,
                object_id: int, object_ids, jaw: ParallelJawGripper) -> GraspRequest:
    """Validate a grasp before anything moves.

    Parameters
    ----------
    kind : str
        'parallel_jaw' or 'suction'.
    position : (3,) float
        Jaw centre or suction contact, bin frame, metres.
    orientation : (4,) quaternion x, y, z, w or (3, 3) rotation
        Columns x = jaw axis, z = approach.
    width : float
        Jaw opening at the contacts, metres (ignored for suction).
    object_id : int or None
        The heap's id of the object to pick; None: whatever object the gripper
        closes or seals on (a grasp planned on an observed cloud, whose cluster ids
        are not the simulator's).
    object_ids : collection of int
        Ids of the objects in the heap.

    Raises
    ------
    ValueError
        Naming the problem: unknown kind, non-finite pose, a zero quaternion or
        non-orthonormal rotation, a width outside 0..max_width, an object not in the heap.
    """
    if kind not in GRASP_KINDS:
        raise ValueError(f'expected grasp kind in {GRASP_KINDS}, got {kind!r}')
    pos = np.asarray(position, dtype=np.float64)
    if pos.shape != (3,) or not np.all(np.isfinite(pos)):
        raise ValueError(f'expected a finite (3,) grasp position, got {np.round(pos, 4)}')
    rot = _rotation(orientation)
    if kind == 'parallel_jaw':
        w = float(width)
        if not (np.isfinite(w) and 0.0 <= w <= jaw.max_width):
            raise ValueError(f'expected a jaw width in [0, {jaw.max_width}] m, got {width}')
    else:
        w = 0.0
    if object_id is None:
        return GraspRequest(kind, pos, rot, w, None)
    if isinstance(object_id, bool) or int(object_id) != object_id:
        raise ValueError(f'expected an integer object id, got {object_id!r}')
    if int(object_id) not in set(int(i) for i in object_ids):
        raise ValueError(f'expected an object id of the heap {sorted(object_ids)}, '
                         f'got {object_id}')
    return GraspRequest(kind, pos, rot, w, int(object_id))


def _rotation(orientation: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(orientation, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise ValueError('expected a finite grasp orientation, got NaN/inf')
    if arr.shape == (4,):
        norm = float(np.linalg.norm(arr))
        if norm < 1e-6:
            raise ValueError('expected a unit quaternion (x, y, z, w), got a zero one')
        return Rotation.from_quat(arr / norm).as_matrix()
    if arr.shape == (3, 3):
        if not (np.allclose(arr.T @ arr, np.eye(3), atol=1e-4) and np.linalg.det(arr) > 0):
            raise ValueError('expected a rotation matrix (orthonormal, det 1), got '
                             f'{np.round(arr, 4).tolist()}')
        return arr.copy()
    raise ValueError(f'expected a (4,) quaternion or (3, 3) rotation, got shape {arr.shape}')


def execute_grasp(cell, kind: str, position: ArrayLike, orientation: ArrayLike,
                  width: float, object_id: int | None,
                  params: GraspExecParams | None = None,
                  feedback=None, settle: bool = True,
                  rng: np.random.Generator | None = None,
                  should_cancel=None) -> GraspOutcome:
    """Execute one grasp on the cell's heap; see the module docstring.

    Parameters
    ----------
    cell : yumi_driver_sim.sim_cell.SimCell
        With a loaded or restored heap. The picked object is removed from it.
    kind, position, orientation, width, object_id
        See :func:`check_grasp`.
    params : GraspExecParams, optional
    feedback : callable(progress, phase), optional
        Called at every phase change and about every 50 ms of simulated time with
        progress in [0, 1] over the grasp's motion and the phase name.
    settle : bool
        Let the heap settle after the grasp (leave False when the heap is restored next).
    rng : numpy.random.Generator, optional
        Draws the execution error when ``params`` has position or rotation noise
        (required then, so that the same seed gives the same outcome).
    should_cancel : callable() -> bool, optional
        Polled every step; when true the gripper lets go (the jaws open, the seal is
        released), leaves, and the outcome has ``canceled=True``.

    Returns
    -------
    GraspOutcome

    Raises
    ------
    ValueError
        A bad grasp (see :func:`check_grasp`) or no heap loaded; nothing moved.
    """
    params = params or GraspExecParams()
    if not cell.has_heap:
        raise ValueError('expected a loaded heap, got none (call load_heap first)')
    grasp = check_grasp(kind, position, orientation, width, object_id, cell.bodies.keys(),
                        params.jaw)
    grasp = _perturbed(grasp, params, rng)
    run = _Run(cell, grasp, params, feedback, should_cancel)
    try:
        outcome = run.jaw() if grasp.kind == 'parallel_jaw' else run.cup()
    except _Canceled:
        outcome = GraspOutcome(False, f'canceled during {run.phase}', run.phase,
                               run._rise(), canceled=True)
    finally:
        run.cleanup()
    outcome.duration = run.t
    outcome.object_id = run.object_id
    if outcome.success:
        pybullet.removeBody(cell.bodies.pop(run.object_id), physicsClientId=cell.client)
        cell.specs.pop(run.object_id)
    if settle and cell.bodies:
        outcome.duration += heap.settle(cell.client, list(cell.bodies.values()),
                                        cell.config.heap, cell.config.bin.time_step)
    return outcome


def _perturbed(grasp: GraspRequest, params: GraspExecParams,
               rng: np.random.Generator | None) -> GraspRequest:
    """The grasp moved by the execution error of ``params`` (unchanged without noise)."""
    if params.position_noise == 0.0 and params.rotation_noise == 0.0:
        return grasp
    if rng is None:
        raise ValueError('expected an rng with execution noise (position_noise or '
                         'rotation_noise > 0), got None')
    shift = rng.normal(scale=params.position_noise, size=3)
    turn = Rotation.from_rotvec(rng.normal(scale=params.rotation_noise, size=3))
    return GraspRequest(grasp.kind, grasp.position + shift,
                        turn.as_matrix() @ grasp.rotation, grasp.width, grasp.object_id)


def _min_jerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s ** 3 * (10.0 - 15.0 * s + 6.0 * s * s)


class _Run:
    """One grasp's bodies, constraint and clock (internal to :func:`execute_grasp`)."""

    def __init__(self, cell, grasp: GraspRequest, params: GraspExecParams, feedback,
                 should_cancel=None):
        self.cell, self.grasp, self.params, self.feedback = cell, grasp, params, feedback
        self.should_cancel = should_cancel
        self.phase = 'approach'
        self.client = cell.client
        self.dt = cell.config.bin.time_step
        self.object_id = grasp.object_id
        self.target = None if grasp.object_id is None else cell.bodies[grasp.object_id]
        self.ids = {b: i for i, b in cell.bodies.items()}
        self.z_start = {b: float(pybullet.getBasePositionAndOrientation(
            b, physicsClientId=self.client)[0][2]) for b in cell.bodies.values()}
        self.quat = Rotation.from_matrix(grasp.rotation).as_quat().tolist()
        self.body = self.drive = self.seal = None
        self.t, self.steps = 0.0, 0
        self.planned = (params.free_run / params.approach_speed + params.close_time
                        + params.lift_time + params.hold_time)

    # ------------------------------------------------------------ plumbing
    def cleanup(self):
        for cid in (self.seal, self.drive):
            if cid is not None:
                pybullet.removeConstraint(cid, physicsClientId=self.client)
        if self.body is not None:
            pybullet.removeBody(self.body, physicsClientId=self.client)
        self.body = self.drive = self.seal = None

    def _rise(self) -> float:
        if self.target is None:
            return 0.0
        return float(pybullet.getBasePositionAndOrientation(
            self.target, physicsClientId=self.client)[0][2]) - self.z_start[self.target]

    def _set_target(self, body: int):
        self.target, self.object_id = body, self.ids[body]

    def _report(self, phase: str, force: bool = False):
        if self.feedback is not None and (force or self.steps % 12 == 0):
            self.feedback(float(min(self.t / self.planned, 1.0)), phase)

    def _step(self, phase: str):
        self.phase = phase
        if self.should_cancel is not None and self.should_cancel():
            raise _Canceled()
        pybullet.stepSimulation(physicsClientId=self.client)
        self.steps += 1
        self.t = self.steps * self.dt
        self._report(phase)

    def _spawn(self, shapes: int, links: dict | None, mass: float):
        start = self.grasp.position - 0.5 * self.grasp.rotation[:, 2]
        kwargs = links or {}
        self.body = pybullet.createMultiBody(mass, shapes, -1, start.tolist(), self.quat,
                                             physicsClientId=self.client, **kwargs)
        self.drive = pybullet.createConstraint(
            self.body, -1, -1, -1, pybullet.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
            start.tolist(), childFrameOrientation=self.quat, physicsClientId=self.client)
        self._move(start)

    def _move(self, point: NDArray):
        pybullet.changeConstraint(self.drive, point.tolist(), self.quat,
                                  maxForce=self.params.gripper_force,
                                  physicsClientId=self.client)

    def _others(self) -> list:
        n = pybullet.getNumBodies(physicsClientId=self.client)
        ids = [pybullet.getBodyUniqueId(i, physicsClientId=self.client) for i in range(n)]
        return [b for b in ids if b != self.body]

    def _touching(self, others: list) -> bool:
        return any(pybullet.getClosestPoints(self.body, b, self.params.clearance,
                                             physicsClientId=self.client) for b in others)

    def _contact_force(self) -> float:
        return float(sum(c[9] for c in pybullet.getContactPoints(
            self.body, physicsClientId=self.client)))

    # ------------------------------------------------------------ approach
    def _approach(self, end_offset: float) -> bool:
        """Guarded approach to ``position + end_offset * approach``; True on contact.

        The line from above the bin is scanned in steps of twice ``clearance`` for the
        first pose nearest the grasp whose whole way down is free; the simulated
        guarded move starts ``free_run`` behind it.
        """
        p, approach = self.params, self.grasp.rotation[:, 2]
        top = self._start_distance(approach)
        others = self._others()
        s, step = top, 2.0 * p.clearance
        while s > -end_offset:
            nxt = max(s - step, -end_offset)
            self._teleport(self.grasp.position - nxt * approach)
            if self._touching(others):
                break
            s = nxt
        s = min(top, s + p.free_run)
        self._teleport(self.grasp.position - s * approach)
        speed = p.approach_speed * self.dt
        while s > -end_offset:
            s = max(s - speed, -end_offset)
            self._move(self.grasp.position - s * approach)
            self._step('approach')
            if self._contact_force() > p.contact_force:
                self._hold_here()
                return True
        for _ in range(int(0.05 / self.dt)):
            self._step('approach')
        return False

    def _start_distance(self, approach: NDArray) -> float:
        """Distance back along the approach at which the gripper is above everything."""
        tops = [pybullet.getAABB(b, physicsClientId=self.client)[1][2]
                for b in self.cell.bodies.values()]
        top = max(tops + [self.cell.config.bin.size[2]]) + 0.02
        down = max(-float(approach[2]), 0.5)
        reach = 0.5 * self.params.jaw.max_width + self.params.jaw.finger_thickness
        return (top - float(self.grasp.position[2]) + reach) / down + 0.01

    def _teleport(self, point: NDArray):
        pybullet.resetBasePositionAndOrientation(self.body, point.tolist(), self.quat,
                                                 physicsClientId=self.client)
        pybullet.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0],
                                   physicsClientId=self.client)
        self._move(point)

    def _hold_here(self):
        pos, _ = pybullet.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        self._move(np.asarray(pos))

    def _lift(self, phase_check) -> str:
        """Lift and hold; ``phase_check(phase)`` returns a failure message or ''."""
        p = self.params
        pos = np.asarray(pybullet.getBasePositionAndOrientation(
            self.body, physicsClientId=self.client)[0])
        n = max(1, int(round(p.lift_time / self.dt)))
        self._report('lift', True)
        for i in range(1, n + 1):
            self._move(pos + [0.0, 0.0, p.lift_height * _min_jerk(i / n)])
            self._step('lift')
            why = phase_check('lift')
            if why:
                return why
        self._report('hold', True)
        for _ in range(int(round(p.hold_time / self.dt))):
            self._step('hold')
            why = phase_check('hold')
            if why:
                return why
        return ''

    # ------------------------------------------------------------ parallel jaw
    def jaw(self) -> GraspOutcome:
        p, g = self.params, self.params.jaw
        self._spawn_jaw(g)
        self._report('approach', True)
        stopped = self._approach(0.0)
        self._report('close', True)
        for j in (0, 1):
            pybullet.setJointMotorControl2(
                self.body, j, pybullet.POSITION_CONTROL, targetPosition=0.5 * g.max_width,
                force=g.grip_force, maxVelocity=p.finger_speed, physicsClientId=self.client)
        for _ in range(int(round(p.close_time / self.dt))):
            self._step('close')
        if self.target is None:
            held = [b for b in self.ids if self._fingers_touch(b)]
            if held:
                self._set_target(min(held, key=self.ids.get))
        if self.target is None or not self._fingers_touch():
            return GraspOutcome(False, self._closed_on_nothing(stopped), 'close',
                                self._rise(), stopped)

        def check(phase):
            return '' if self._fingers_touch() else f'object slipped out during {phase}'
        why = self._lift(check)
        rise = self._rise()
        phase = 'hold' if not why or 'hold' in why else 'lift'
        if not why and rise < p.min_rise_fraction * p.lift_height:
            why = f'object rose only {rise * 1000:.0f} mm of {p.lift_height * 1000:.0f} mm'
        if why:
            return GraspOutcome(False, why, phase, rise, stopped)
        return GraspOutcome(True, f'picked object {self.object_id} with the jaws',
                            'hold', rise, stopped)

    def _closed_on_nothing(self, stopped: bool) -> str:
        where = 'after the approach stopped on contact' if stopped else ''
        return ' '.join(['jaws closed without holding the object', where]).strip()

    def _fingers_touch(self, body: int | None = None) -> bool:
        body = self.target if body is None else body
        return all(pybullet.getContactPoints(self.body, body, j, -1,
                                             physicsClientId=self.client) for j in (0, 1))

    def _spawn_jaw(self, g: ParallelJawGripper):
        fz = g.finger_radius - 0.5 * g.finger_length
        pz = g.finger_radius - g.finger_length - 0.5 * g.palm_size[2]
        fx = 0.5 * g.max_width + 0.5 * g.finger_thickness
        half_finger = [0.5 * g.finger_thickness, g.finger_radius, 0.5 * g.finger_length]
        palm = pybullet.createCollisionShape(
            pybullet.GEOM_BOX, halfExtents=[0.5 * v for v in g.palm_size],
            collisionFramePosition=[0.0, 0.0, pz], physicsClientId=self.client)
        finger = pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half_finger,
                                               physicsClientId=self.client)
        links = dict(linkMasses=[0.02, 0.02], linkCollisionShapeIndices=[finger, finger],
                     linkVisualShapeIndices=[-1, -1],
                     linkPositions=[[-fx, 0.0, fz], [fx, 0.0, fz]],
                     linkOrientations=[[0, 0, 0, 1]] * 2,
                     linkInertialFramePositions=[[0, 0, 0]] * 2,
                     linkInertialFrameOrientations=[[0, 0, 0, 1]] * 2,
                     linkParentIndices=[0, 0],
                     linkJointTypes=[pybullet.JOINT_PRISMATIC] * 2,
                     linkJointAxis=[[1, 0, 0], [-1, 0, 0]])
        self._spawn(palm, links, 0.3)
        for j in (0, 1):
            pybullet.changeDynamics(self.body, j, lateralFriction=self.params.pad_friction,
                                    physicsClientId=self.client)
            pybullet.setJointMotorControl2(self.body, j, pybullet.POSITION_CONTROL,
                                           targetPosition=0.0, force=g.grip_force,
                                           physicsClientId=self.client)

    # ------------------------------------------------------------ suction
    def cup(self) -> GraspOutcome:
        p, g = self.params, self.params.suction
        self._spawn_cup(g)
        self._report('approach', True)
        stopped = self._approach(p.overshoot)
        self._report('seal', True)
        rot = self.grasp.rotation
        pos, quat = pybullet.getBasePositionAndOrientation(self.body,
                                                           physicsClientId=self.client)
        rot = np.array(pybullet.getMatrixFromQuaternion(quat)).reshape(3, 3)
        starts, ends = ring_rays(pos, rot, g, p.seal)
        pybullet.resetBasePositionAndOrientation(self.body, _FAR, quat,
                                                 physicsClientId=self.client)
        rays = pybullet.rayTestBatch(starts.tolist(), ends.tolist(),
                                     physicsClientId=self.client)
        pybullet.resetBasePositionAndOrientation(self.body, pos, quat,
                                                 physicsClientId=self.client)
        hits = np.array([r[3] for r in rays])
        if self.target is None and rays[0][0] in self.ids:
            self._set_target(rays[0][0])
        on_target = np.array([r[0] == self.target for r in rays])
        seal = seal_from_ring(hits, on_target, rot, g, p.seal)
        if seal.sealed and lip_distance(hits, pos, rot) > p.seal.lip_gap:
            seal = type(seal)(False, 'the cup stopped before touching the object '
                              f'({lip_distance(hits, pos, rot) * 1000:.1f} mm away)')
        if not seal.sealed:
            return GraspOutcome(False, f'no seal: {seal.reason}', 'seal', 0.0, stopped)
        self._attach(pos, quat)
        held = {'bad': 0}

        def check(phase):
            force, torque = self._seal_wrench(rot)
            held['bad'] = 0 if wrench_within_limits(force, torque, g, p.lip_friction) \
                else held['bad'] + 1
            if held['bad'] >= p.break_steps:
                pybullet.removeConstraint(self.seal, physicsClientId=self.client)
                self.seal = None
                return (f'seal broke during {phase} (load {np.round(force, 2).tolist()} N, '
                        f'{np.round(torque, 4).tolist()} N m in the cup frame)')
            return ''
        why = self._lift(check)
        rise = self._rise()
        if why:
            for _ in range(int(0.2 / self.dt)):
                self._step('hold')
            rise = self._rise()
            return GraspOutcome(False, why, 'hold' if 'hold' in why else 'lift', rise,
                                stopped, True)
        if rise < p.min_rise_fraction * p.lift_height:
            return GraspOutcome(False, f'object rose only {rise * 1000:.0f} mm', 'hold',
                                rise, stopped, True)
        return GraspOutcome(True, f'picked object {self.object_id} by suction', 'hold',
                            rise, stopped, True)

    def _spawn_cup(self, g: SuctionGripper):
        shape = pybullet.createCollisionShapeArray(
            [pybullet.GEOM_CYLINDER, pybullet.GEOM_BOX],
            radii=[g.cup_radius, 0.0], lengths=[g.cup_length, 0.0],
            halfExtents=[[0.0, 0.0, 0.0], [0.5 * v for v in g.shaft_size]],
            collisionFramePositions=[[0.0, 0.0, -0.5 * g.cup_length],
                                     [0.0, 0.0, -g.cup_length - 0.5 * g.shaft_size[2]]],
            physicsClientId=self.client)
        self._spawn(shape, None, 0.3)

    def _attach(self, pos, quat):
        """Fixed constraint with its pivot at the lip centre (the Dex-Net contact)."""
        obj_pos, obj_quat = pybullet.getBasePositionAndOrientation(
            self.target, physicsClientId=self.client)
        inv_pos, inv_quat = pybullet.invertTransform(obj_pos, obj_quat)
        child_pos, child_quat = pybullet.multiplyTransforms(inv_pos, inv_quat, pos, quat)
        self.seal = pybullet.createConstraint(
            self.body, -1, self.target, -1, pybullet.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
            child_pos, childFrameOrientation=child_quat, physicsClientId=self.client)
        pybullet.changeConstraint(self.seal, maxForce=1e4, physicsClientId=self.client)

    def _seal_wrench(self, rot: NDArray) -> tuple[NDArray, NDArray]:
        """Force and torque (about the lip centre) the cup applies to the object, cup frame.

        pybullet reports the constraint's wrench on the parent (the cup), world frame.
        """
        state = np.asarray(pybullet.getConstraintState(self.seal, physicsClientId=self.client))
        return rot.T @ -state[:3], rot.T @ -state[3:]
