"""One simulated grasp's gripper body, drive constraint and clock: the motions both
grippers share (spawn, move, guarded approach, lift and hold).

Internal to :func:`push_sim.grasp_execution.execute_grasp`; the gripper phases
are in :mod:`push_sim.grasp_gripper`.
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from push_sim.grasp_types import GraspExecParams
import pybullet
from scipy.spatial.transform import Rotation
from yumi_motion.grasp_request import GraspRequest


class Canceled(Exception):
    """``should_cancel`` said stop (raised from a simulation step)."""


def _min_jerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s ** 3 * (10.0 - 15.0 * s + 6.0 * s * s)


def segment_time(a: NDArray, b: NDArray, speed: float) -> float:
    """Duration of a straight move a -> b at average ``speed``, at least 0.1 s
    (:meth:`GraspRun.move_line`; the carry's planned time)."""
    return max(float(np.linalg.norm(np.asarray(b) - a)) / speed, 0.1)


class GraspRun:
    """One grasp's bodies, constraint and clock (internal to
    :func:`~push_sim.grasp_execution.execute_grasp`)."""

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
        #: The hold test of the lift and hold (``phase -> failure message or ''``),
        #: kept for the carry to the place point.
        self.check = None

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
            raise Canceled()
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
        self.check = phase_check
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

    # ------------------------------------------------------------ carry
    def snapshot(self) -> 'Held':
        """The gripper and the held object as they are now (reads only: the world is
        not touched, so it steps on exactly as without the carry)."""
        c = self.client
        pos, quat = pybullet.getBasePositionAndOrientation(self.body, physicsClientId=c)
        joints = tuple(pybullet.getJointState(self.body, j, physicsClientId=c)[:2]
                       for j in range(pybullet.getNumJoints(self.body, physicsClientId=c)))
        obj_pos, obj_quat = pybullet.getBasePositionAndOrientation(self.target,
                                                                   physicsClientId=c)
        return Held(tuple(pos), tuple(quat),
                    pybullet.getBaseVelocity(self.body, physicsClientId=c), joints,
                    tuple(obj_pos) + tuple(obj_quat),
                    pybullet.getBaseVelocity(self.target, physicsClientId=c))

    def transfer(self, client: int, held: 'Held', target: int):
        """Go on in world ``client``: the gripper rebuilt there as ``held`` says, holding
        ``target`` (the held object, already loaded there at its pose)."""
        self.client, self.target = client, target
        self.ids = {target: self.object_id}
        self.body = self.drive = self.seal = None
        pybullet.resetBaseVelocity(target, *held.object_velocity, physicsClientId=client)
        self._respawn()
        pybullet.resetBasePositionAndOrientation(self.body, held.position, held.orientation,
                                                 physicsClientId=client)
        pybullet.resetBaseVelocity(self.body, *held.velocity, physicsClientId=client)
        for j, (q, qd) in enumerate(held.joints):
            pybullet.resetJointState(self.body, j, q, qd, physicsClientId=client)
        self._move(np.asarray(held.position))
        self._regrip(held)

    def _respawn(self):
        raise NotImplementedError

    def _regrip(self, held: 'Held'):
        raise NotImplementedError

    def release(self):
        """Let go of the object (the jaws open, the vacuum goes off)."""
        raise NotImplementedError

    def move_line(self, end: NDArray, speed: float, phase: str) -> str:
        """Drive the gripper's body in a straight line to ``end`` (minimum jerk, average
        ``speed``), checking the hold every step; the failure message or ''."""
        start = np.asarray(pybullet.getBasePositionAndOrientation(
            self.body, physicsClientId=self.client)[0])
        n = max(1, int(round(segment_time(start, end, speed) / self.dt)))
        for i in range(1, n + 1):
            self._move(start + (end - start) * _min_jerk(i / n))
            self._step(phase)
            why = self.check(phase) if self.check is not None else ''
            if why:
                return why
        return ''

    def wait(self, seconds: float, phase: str):
        for _ in range(int(round(seconds / self.dt))):
            self._step(phase)


@dataclass(frozen=True)
class Held:
    """The gripper and the held object at one instant (see :meth:`GraspRun.snapshot`):
    the gripper's base pose, base velocity (linear, angular) and joint (position,
    velocity) pairs; the object's (7,) pose and velocity."""

    position: tuple
    orientation: tuple
    velocity: tuple
    joints: tuple
    object_pose: tuple
    object_velocity: tuple
