"""The two grippers' bodies and phases in pybullet: the parallel jaws (approach, close,
lift, hold) and the suction cup (approach, seal, attach, lift, hold).

See :mod:`push_sim.grasp_execution` for what each phase does and when a grasp
succeeded.
"""

import numpy as np
from numpy.typing import NDArray
from push_core.gripper import ParallelJawGripper, SuctionGripper
from push_sim.grasp_run import GraspRun
from push_sim.grasp_types import GraspOutcome
from push_sim.suction_seal import (lip_distance, ring_rays, seal_from_ring,
                                   wrench_within_limits)
import pybullet

_FAR = [0.0, 0.0, 50.0]


class JawRun(GraspRun):
    """A parallel-jaw grasp."""

    def execute(self) -> GraspOutcome:
        p, g = self.params, self.params.jaw
        self._spawn_jaw(g)
        self._report('approach', True)
        stopped = self._approach(0.0)
        self._report('close', True)
        self._drive_fingers(0.5 * g.max_width)
        for _ in range(int(round(p.close_time / self.dt))):
            self._step('close')
        if self.target is None:
            held = [b for b in self.ids if self._fingers_touch(b)]
            if held:
                self._set_target(min(held, key=self.ids.get))
        if self.target is None or not self._fingers_touch():
            return GraspOutcome(False, self._closed_on_nothing(stopped), 'close',
                                self._rise(), stopped,
                                failure='collision' if stopped else 'closed_empty')

        def check(phase):
            return '' if self._fingers_touch() else f'object slipped out during {phase}'
        why = self._lift(check)
        rise = self._rise()
        phase = 'hold' if not why or 'hold' in why else 'lift'
        if not why and rise < p.min_rise_fraction * p.lift_height:
            why = f'object rose only {rise * 1000:.0f} mm of {p.lift_height * 1000:.0f} mm'
        if why:
            return GraspOutcome(False, why, phase, rise, stopped, failure='slipped')
        return GraspOutcome(True, f'picked object {self.object_id} with the jaws',
                            'hold', rise, stopped)

    def _respawn(self):
        self._spawn_jaw(self.params.jaw)

    def _regrip(self, held):
        self._drive_fingers(0.5 * self.params.jaw.max_width)

    def release(self):
        self._drive_fingers(0.0)

    def _drive_fingers(self, target: float):
        for j in (0, 1):
            pybullet.setJointMotorControl2(
                self.body, j, pybullet.POSITION_CONTROL, targetPosition=target,
                force=self.params.jaw.grip_force, maxVelocity=self.params.finger_speed,
                physicsClientId=self.client)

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


class CupRun(GraspRun):
    """A suction grasp."""

    def execute(self) -> GraspOutcome:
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
            return GraspOutcome(False, f'no seal: {seal.reason}', 'seal', 0.0, stopped,
                                failure='collision' if stopped and self._off_target()
                                else 'no_seal')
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
                                stopped, True, failure='slipped')
        if rise < p.min_rise_fraction * p.lift_height:
            return GraspOutcome(False, f'object rose only {rise * 1000:.0f} mm', 'hold',
                                rise, stopped, True, failure='slipped')
        return GraspOutcome(True, f'picked object {self.object_id} by suction', 'hold',
                            rise, stopped, True)

    def _respawn(self):
        self._spawn_cup(self.params.suction)

    def _regrip(self, held):
        self._attach(held.position, held.orientation)

    def release(self):
        if self.seal is not None:
            pybullet.removeConstraint(self.seal, physicsClientId=self.client)
            self.seal = None

    def _off_target(self) -> bool:
        """The cup or its shaft touches a body other than the one under the cup."""
        touching = {c[2] for c in pybullet.getContactPoints(self.body,
                                                            physicsClientId=self.client)}
        return bool(touching - {self.target})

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
