"""SimCell: the whole simulated cell in-process (no rclpy), deterministic per seed.

::

    cell = SimCell()                       # SimConfig() defaults; world = bin frame
    cell.load_heap(seed=1, n_objects=10)   # drop and settle
    points = cell.render_cloud()           # (h, w, 3) float32, sensor frame, NaN invalid
    scene = cell.ground_truth()            # list of GroundTruthObject, bin frame
    result = cell.execute_push([-0.1, 0, 0.015], [0.05, 0, 0.015])
    saved = cell.state(); cell.restore(saved)

The driver node in ``mode:=sim`` and the experiment runner both use this class.
"""

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.frames import pose_from_matrix, transform_points
from push_sim import bin_world, camera, heap
from push_sim.bin_world import BinParams
from push_sim.camera import CameraParams
from push_sim.heap import HeapObject, HeapParams, HeapState
from push_sim.objects import ObjectParams
from push_sim.output_area import OutputArea
import pybullet
from yumi_motion.cell_layout import CellLayout, check_layout
from yumi_motion.grasp_motion import GraspPlan, plan_grasp
from yumi_motion.push_motion import PHASES, plan_push, PushPlan, PushRefused
from yumi_motion.yumi import default_cache_dir, YumiKinematics


@dataclass(frozen=True)
class SimConfig:
    """All settings of the simulated cell (see each dataclass for units).

    Attributes
    ----------
    cache_dir : str
        Generated URDF/OBJ files ('' = :func:`default_cache_dir`).
    with_robot : bool
        Load the YuMi stand-in into the world (pushes need it).
    noise : bool
        Apply the camera noise model.
    settle_after_push : float
        Minimum simulated time the heap settles after the arm is home, seconds.
    teleport_free_moves : bool
        Skip simulating the joint moves from home to the approach point above the
        bin and back (they happen above the walls, away from the objects): the arm is
        set there directly. The descent, push and retract are always simulated.
    """

    bin: BinParams = field(default_factory=BinParams)
    objects: ObjectParams = field(default_factory=ObjectParams)
    heap: HeapParams = field(default_factory=HeapParams)
    camera: CameraParams = field(default_factory=CameraParams)
    layout: CellLayout = field(default_factory=CellLayout)
    cache_dir: str = ''
    with_robot: bool = True
    noise: bool = True
    settle_after_push: float = 0.3
    teleport_free_moves: bool = True


@dataclass
class PushResult:
    """Outcome of :meth:`SimCell.execute_push`.

    Attributes
    ----------
    success : bool
    message : str
    arm : str
        The arm that pushed ('' if refused).
    tcp_path : (n, 3) float64
        Fingertip positions actually reached during the push phase, bin frame.
    displacement : dict
        Object id -> (3,) translation of its centre of mass, metres.
    rotation : dict
        Object id -> rotation angle of the object, radians.
    duration : float
        Simulated seconds from the first arm motion to settled.
    canceled : bool
    """

    success: bool
    message: str
    arm: str = ''
    tcp_path: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    displacement: dict = field(default_factory=dict)
    rotation: dict = field(default_factory=dict)
    duration: float = 0.0
    canceled: bool = False


class SimCell:
    """The pybullet bin world with the YuMi stand-in and the depth camera.

    Parameters
    ----------
    config : SimConfig, optional
    """

    def __init__(self, config: SimConfig | None = None):
        config = config or SimConfig()
        self.config = replace(config, layout=check_layout(config.layout),
                              cache_dir=config.cache_dir or default_cache_dir())
        self.client = bin_world.connect()
        self._kin_client = bin_world.connect()
        # Planning runs on its own client with the robot at the origin (pybullet's IK
        # wants an unrotated base); the world client holds the robot at its cell pose.
        self.kinematics = YumiKinematics(self._kin_client, (0, 0, 0, 0, 0, 0, 1),
                                         self.config.cache_dir,
                                         world_T_bin=self.config.layout.base_T_bin())
        self._base_pose = pose_from_matrix(self.config.layout.bin_T_base())
        self.robot = None
        self.bodies = {}
        self.specs = {}
        self._state = None
        self._frame = 0
        self.last_rgb = None
        self._output = None
        self._build(friction=float(np.mean(self.config.bin.friction_range)))

    # ----------------------------------------------------------------- world
    def _build(self, friction: float):
        self._close_output()
        bin_world.reset_world(self.client, self.config.bin)
        self.bin_body = bin_world.create_bin(self.client, self.config.bin, friction)
        self.robot = None
        if self.config.with_robot:
            self.robot = YumiKinematics(self.client, self._base_pose, self.config.cache_dir)
        self.bodies, self.specs = {}, {}
        self.friction = friction

    def output_area(self, place: ArrayLike) -> OutputArea:
        """The output tray under ``place`` (bin frame), where grasps with that place point
        put their objects (:mod:`push_sim.output_area`, its own pybullet world). Built
        on first use; a new place point builds a new, empty one, and so does a new heap.

        Raises
        ------
        ValueError
            If no tray fits beside the bin under ``place``.
        """
        place = tuple(float(v) for v in np.asarray(place, dtype=np.float64))
        if self._output is None or self._output.place != place:
            area = OutputArea(place, self.config.bin, self.friction)
            self._close_output()
            self._output = area
        return self._output

    @property
    def output(self) -> OutputArea | None:
        """The output area grasps placed into since the last heap load (None if none)."""
        return self._output

    def _close_output(self):
        if getattr(self, '_output', None) is not None:
            self._output.close()
        self._output = None

    def close(self):
        """Disconnect the pybullet clients (the output area's too)."""
        self._close_output()
        for client in (self.client, self._kin_client):
            if pybullet.isConnected(client):
                pybullet.disconnect(client)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def load_heap(self, seed: int, n_objects: int | None = None) -> HeapState:
        """Drop ``n_objects`` seeded objects into an empty bin and settle them.

        Objects that bounce out of the bin are removed. Returns the settled state.
        """
        if isinstance(seed, bool) or int(seed) != seed or seed < 0:
            raise ValueError(f'expected a non-negative integer seed, got {seed!r}')
        n = self.config.heap.n_objects if n_objects is None else n_objects
        rng = np.random.default_rng(int(seed))
        friction = bin_world.sample_friction(rng, self.config.bin)
        specs = heap.sample_specs(rng, n, self.config.objects)
        poses = heap.drop_poses(rng, specs, self.config.bin, self.config.heap)
        self._build(friction)
        for i, (spec, pose) in enumerate(zip(specs, poses)):
            self.bodies[i] = heap.spawn_object(self.client, spec, pose, friction,
                                               self.config.objects, self.config.cache_dir)
            self.specs[i] = spec
        t = heap.settle(self.client, list(self.bodies.values()), self.config.heap,
                        self.config.bin.time_step)
        self._remove_escaped()
        self._frame = 0
        self._state = HeapState(seed=int(seed), friction=friction,
                                bin_size=tuple(self.config.bin.size), settle_time=t)
        self._state = self.state()
        return self._state

    def _remove_escaped(self) -> list:
        """Remove the objects whose centre of mass left the bin; their ids."""
        out = []
        for obj_id in sorted(self.bodies):
            if not heap.in_bin(heap.body_pose(self.client, self.bodies[obj_id]),
                               self.config.bin.size):
                pybullet.removeBody(self.bodies.pop(obj_id), physicsClientId=self.client)
                self.specs.pop(obj_id)
                out.append(obj_id)
        return out

    def remove_escaped(self) -> list:
        """Remove the objects that left the bin (a grasp or a push threw them out, a drop
        bounced them over a wall); returns their ids (as :meth:`execute_push` and
        :meth:`load_heap` do without telling)."""
        return self._remove_escaped()

    def clear(self, seed: int, friction: float) -> None:
        """An empty bin (a new world) with ``friction``, for objects given by
        :meth:`add_body`; ``seed`` names the heap (its camera frames' noise)."""
        self._build(float(friction))
        self._state = HeapState(seed=int(seed), friction=self.friction,
                                bin_size=tuple(self.config.bin.size))
        self._frame = 0

    def add_body(self, obj_id: int, body: int, spec) -> None:
        """Make ``body`` (loaded in :attr:`client`) heap object ``obj_id``; ``spec`` is
        what :meth:`state` reports for it (an ObjectSpec, or the caller's own record of
        an object loaded from a file: such a state cannot be restored)."""
        if int(obj_id) in self.bodies:
            raise ValueError(f'expected a new object id, got {obj_id} (already in the bin)')
        self.bodies[int(obj_id)] = int(body)
        self.specs[int(obj_id)] = spec

    @property
    def has_heap(self) -> bool:
        """Whether a heap was loaded or restored."""
        return self._state is not None

    def state(self) -> HeapState:
        """The current heap as a :class:`HeapState` (poses read from the world)."""
        if self._state is None:
            raise ValueError('expected a loaded heap, got none (call load_heap first)')
        objects = [HeapObject(i, self.specs[i], heap.body_pose(self.client, self.bodies[i]))
                   for i in sorted(self.bodies)]
        return HeapState(seed=self._state.seed, friction=self.friction,
                         bin_size=tuple(self.config.bin.size), objects=objects,
                         settle_time=self._state.settle_time)

    def restore(self, state: HeapState) -> None:
        """Rebuild the world with exactly the objects and poses of ``state``."""
        if not np.allclose(state.bin_size, self.config.bin.size):
            raise ValueError(f'expected a heap for bin_size {self.config.bin.size}, '
                             f'got {state.bin_size}')
        self._build(state.friction)
        for obj in state.objects:
            self.bodies[obj.id] = heap.spawn_object(self.client, obj.spec, obj.pose,
                                                    state.friction, self.config.objects,
                                                    self.config.cache_dir)
            self.specs[obj.id] = obj.spec
        self._state = HeapState(seed=state.seed, friction=state.friction,
                                bin_size=tuple(state.bin_size), settle_time=state.settle_time)
        self._frame = 0

    def ground_truth(self, with_touches: bool = True) -> list:
        """Per-object ground truth (mesh, pose, mass, COM, footprint, height), bin frame."""
        out = [heap.ground_truth_object(self.client, self.bodies[i], i, self.specs[i],
                                        self.config.objects) for i in sorted(self.bodies)]
        if with_touches:
            touches = heap.touching_pairs(self.client, self.bodies,
                                          self.config.heap.contact_distance)
            for obj in out:
                obj.touches = touches[obj.id]
        return out

    # ---------------------------------------------------------------- camera
    @property
    def sensor_to_bin(self) -> tuple:
        """Pose of the camera's optical frame in the bin frame (perception parameter)."""
        return tuple(self.config.camera.sensor_to_bin)

    def render(self, seed: int | None = None, scan_multiplier: int | None = None
               ) -> tuple[NDArray[np.float32], NDArray]:
        """Organised cloud (h, w, 3) float32 in the sensor frame and object-id mask.

        The noise of frame k of a heap is seeded by (heap seed, k) unless ``seed`` is
        given, so a sequence of frames is reproducible. ``scan_multiplier`` (default
        the camera's) > 1 fuses that many scans into the frame
        (:func:`~push_sim.camera.fuse_scans`; scan j seeded by ``[*key, j]``).
        Mask values are object ids, -1 for the bin, table, robot, the output area
        (:meth:`output_area`, rendered with the bin's world), nothing, or a pixel the
        frame has no valid point for. The colour image of the same view
        (h, w, 3) uint8 is kept in :attr:`last_rgb` (for figures).
        """
        params = self.config.camera
        if scan_multiplier is not None:
            params = replace(params, scan_multiplier=camera.check_scan_multiplier(
                scan_multiplier))
        rngs = None
        if self.config.noise:
            key = seed if seed is not None else (
                [self._state.seed if self._state else 0, self._frame])
            rngs = camera.scan_generators(key, params.scan_multiplier)
            self._frame += 1
        # The output area beside the bin is in the camera's view: its world is seen too.
        others = () if self._output is None else (self._output.client,)
        points, bodies, self.last_rgb = camera.render_cloud_rgb(self.client, params, rngs,
                                                                others)
        ids = np.full(bodies.shape, -1, dtype=np.int64)
        for obj_id, body in self.bodies.items():
            ids[bodies == body] = obj_id
        ids[~np.isfinite(points[..., 2])] = -1
        return points, ids

    def render_cloud(self, seed: int | None = None, scan_multiplier: int | None = None
                     ) -> NDArray[np.float32]:
        """Organised cloud (h, w, 3) float32, sensor frame, NaN where invalid."""
        return self.render(seed, scan_multiplier)[0]

    # ------------------------------------------------------------------ push
    def plan_push(self, start: ArrayLike, end: ArrayLike,
                  speed: float | None = None) -> PushPlan:
        """Check and plan a push (bin frame) without moving; raises PushRefused."""
        return plan_push(self.kinematics, self.config.layout, start, end, speed)

    def plan_grasp(self, kind: str, position: ArrayLike, orientation: ArrayLike,
                   width: float, place_pose: ArrayLike | None = None) -> GraspPlan:
        """Check and plan a grasp (bin frame) on the YuMi model from home, as the real
        driver does before it moves (:func:`yumi_motion.grasp_motion.plan_grasp`), without
        moving; raises GraspRefused. The sim's free gripper executes grasps no arm
        reaches: the cycle's callers ask this first and refuse what the arm cannot do."""
        return plan_grasp(self.kinematics, self.config.layout, kind, position, orientation,
                          float(width), place_pose=place_pose)

    def execute_push(self, start: ArrayLike, end: ArrayLike, speed: float | None = None,
                     feedback=None, should_cancel=None) -> PushResult:
        """Plan, then execute a push with closed jaws and let the heap settle.

        Parameters
        ----------
        start, end : (3,) float
            Fingertip start and end, bin frame, metres, same z.
        speed : float, optional
            Push speed, m/s.
        feedback : callable(progress, tcp_bin), optional
            Called about every 20 ms of simulated time with progress in [0, 1]
            along the push and the fingertip position (3,) in the bin frame.
        should_cancel : callable() -> bool, optional
            Polled every step; when true the arm leaves the push, retracts and the
            result has ``canceled=True``.

        Returns
        -------
        PushResult
            ``success=False`` with the reason if the push was refused (nothing moved).
        """
        try:
            plan = self.plan_push(start, end, speed)
        except PushRefused as exc:
            return PushResult(False, f'push refused: {exc}')
        if self.robot is None:
            return PushResult(False, 'push refused: the cell was built without the robot')
        before = {i: heap.body_pose(self.client, b) for i, b in self.bodies.items()}
        tcp_path, t, canceled = self._run_plan(plan, feedback, should_cancel)
        t += heap.settle(self.client, list(self.bodies.values()), self.config.heap,
                         self.config.bin.time_step, min_time=self.config.settle_after_push)
        self._remove_escaped()
        result = PushResult(not canceled, 'canceled' if canceled else 'push executed',
                            arm=plan.arm, tcp_path=tcp_path, duration=t, canceled=canceled)
        for i, body in self.bodies.items():
            after = heap.body_pose(self.client, body)
            result.displacement[i] = after[:3] - before[i][:3]
            dot = abs(float(np.dot(after[3:], before[i][3:])))
            result.rotation[i] = 2.0 * float(np.arccos(min(1.0, dot)))
        return result

    def _drive(self, arm: str, q: NDArray):
        joints = self.robot.arm_joints[arm]
        pybullet.setJointMotorControlArray(
            self.robot.body, joints, pybullet.POSITION_CONTROL, targetPositions=q.tolist(),
            forces=[300.0] * len(joints), positionGains=[0.3] * len(joints),
            physicsClientId=self.client)
        fingers = self.robot.finger_joints[arm]
        pybullet.setJointMotorControlArray(
            self.robot.body, fingers, pybullet.POSITION_CONTROL, targetPositions=[0.0, 0.0],
            forces=[20.0, 20.0], physicsClientId=self.client)

    def _run_plan(self, plan: PushPlan, feedback, should_cancel):
        """Track the plan with position control; returns (push tcp path, time, canceled)."""
        dt = self.config.bin.time_step
        arm = plan.arm
        push_idx = plan.push_indices()
        t_push0, t_push1 = plan.t[push_idx[0] - 1], plan.t[push_idx[-1]]
        tcp_path, steps, canceled = [], 0, False
        t_end = plan.t[-1] + 0.2
        t = 0.0
        if self.config.teleport_free_moves:
            free = np.flatnonzero(plan.phase != PHASES.index('move'))
            t = float(plan.t[free[0] - 1])
            self.robot.set_arm(arm, plan.q[free[0] - 1])
            home = np.flatnonzero(plan.phase == PHASES.index('home'))
            t_end = float(plan.t[home[0] - 1]) + 0.2
        t0 = t
        while t < t_end:
            if should_cancel is not None and should_cancel():
                canceled = True
                break
            q = np.array([np.interp(t, plan.t, plan.q[:, j]) for j in range(7)])
            self._drive(arm, q)
            pybullet.stepSimulation(physicsClientId=self.client)
            steps += 1
            t = t0 + steps * dt
            if t_push0 <= t <= t_push1:
                tcp = self.robot.tcp_world(arm)[0]
                tcp_path.append(tcp)
                if feedback is not None and steps % 5 == 0:
                    feedback(float(np.clip((t - t_push0) / (t_push1 - t_push0), 0, 1)), tcp)
        if canceled:
            t += self._retreat(arm)
        elif feedback is not None:
            feedback(1.0, self.robot.tcp_world(arm)[0])
        if self.config.teleport_free_moves:
            home = self.robot.home(arm)
            self.robot.set_arm(arm, home)
            # The motors must hold home too: left at the last target they would drive
            # the arm back over the bin while the heap settles, into the camera's view.
            self._drive(arm, home)
        return np.array(tcp_path).reshape(-1, 3), t - t0, canceled

    def _retreat(self, arm: str) -> float:
        """After a cancel: lift straight up from where the arm is, then go home."""
        tcp = self.robot.tcp_world(arm)[0]
        q_now = self.robot.arm_q(arm)
        lift = tcp.copy()
        lift[2] = max(tcp[2], self.config.layout.approach_height)
        base_T_bin = self.config.layout.base_T_bin()
        rot = base_T_bin[:3, :3] @ self.robot.tcp_world(arm)[1]
        yaw = float(np.arctan2(-rot[0, 1], rot[0, 0]))
        try:
            tcp_b, lift_b = transform_points(base_T_bin, np.stack([tcp, lift]))
            path = self.kinematics.follow_line(arm, tcp_b, lift_b, yaw, q_now).q
        except ValueError:
            path = q_now[None]
        finally:
            self.kinematics.set_arm(arm, self.kinematics.home(arm))
        targets = list(path) + ([] if self.config.teleport_free_moves
                                else [self.robot.home(arm)])
        dt = self.config.bin.time_step
        steps = 0
        for q in targets:
            for _ in range(48):
                self._drive(arm, np.asarray(q))
                pybullet.stepSimulation(physicsClientId=self.client)
                steps += 1
        return steps * dt


__all__ = ['PHASES', 'PushRefused', 'PushResult', 'SimCell', 'SimConfig']
