"""A physics forward model of a linear push: what will the heap look like afterwards?

Policies of Section V choose a push from geometry alone (boundaries, free space,
clearance ratios); whether the push then makes a grasp possible depends on what the
heap does: the target rotates, topples or drags a neighbour along.
:class:`PushForwardModel` predicts that with pybullet in its own DIRECT client, from
what a planner knows:

- the objects of a ``push_planner.scene.Scene``: with ground-truth meshes (``state``
  input) each mesh's connected components become convex collision parts (the sim's
  objects are unions of convex parts, so the shapes match); without meshes (segmented
  clouds) each object is the prism of its footprint's convex hull up to its height;
- masses from a nominal density, and a nominal friction coefficient (the mean of the
  heap prior), because a planner cannot know the heap's friction;
- the closed jaws as a box (``PusherGeometry``) driven along the push by a stiff
  constraint at the study's push speed (no arm, no fingers).

So the model is wrong in the ways a real forward model is: friction, the pusher's
shape and the arm's compliance differ from the simulated cell.
:meth:`PushForwardModel.predict` returns each object's rigid transform over the push,
which :func:`moved_meshes` applies to the scene's meshes. Plain pybullet and numpy,
no rclpy. The policies that use it are in ``push_lookahead.policies``.
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from push_core.frames import matrix_from_pose
from push_sim import bin_world
from push_sim.objects import ObjectParams
import pybullet
from scipy.spatial.transform import Rotation
import trimesh


@dataclass(frozen=True)
class ModelParams:
    """Settings of the forward model (SI units).

    Attributes
    ----------
    friction : float
        Lateral friction of objects, bin and pusher (nominal: mean of the heap prior).
    density : float
        kg/m^3 of every object; masses clipped to ``mass_range`` (the sim's values).
    mass_range : tuple of 2 float
    push_speed : float
        m/s along the push.
    time_step : float
        Physics step, seconds.
    settle_time : float
        Simulated seconds after the push (pusher lifted away) before reading poses.
    pusher_force : float
        Largest force of the constraint driving the pusher, newtons.
    """

    friction: float = 0.6
    density: float = ObjectParams.density
    mass_range: tuple = ObjectParams.mass_range
    push_speed: float = 0.1
    time_step: float = 1.0 / 240.0
    settle_time: float = 0.4
    pusher_force: float = 200.0


def object_parts(obj) -> list:
    """Convex parts (lists of (k, 3) vertices, bin frame) of one scene object.

    A mesh's connected components (the sim's convex parts), each by its convex hull;
    without a mesh, the prism of the footprint up to the object's height.
    """
    if obj.mesh is not None:
        parts = obj.mesh.split(only_watertight=False) or [obj.mesh]
        return [np.asarray(p.convex_hull.vertices, dtype=np.float64) for p in parts
                if len(p.vertices) >= 4]
    foot = np.asarray(obj.footprint, dtype=np.float64)
    height = max(float(obj.height), 1e-3)
    return [np.vstack([np.column_stack([foot, np.zeros(len(foot))]),
                       np.column_stack([foot, np.full(len(foot), height)])])]


class PushForwardModel:
    """A private pybullet world that replays candidate pushes on one scene.

    Parameters
    ----------
    params : ModelParams, optional

    Use :meth:`load` once per scene, then :meth:`predict` per candidate. Every
    prediction runs in a world built afresh from the loaded scene, so a prediction does
    not depend on which ones came before it, nor on the process that makes it (a world
    restored with pybullet's ``restoreState`` is not: its contact caches keep the
    previous pushes' history: three balls pushed three ways predicted the last push
    with transform entries up to 0.48 apart depending on what was predicted before it,
    ``test/test_forward_model.py``). The convex parts of
    the scene are computed once per :meth:`load`. Call :meth:`close` when done.
    """

    def __init__(self, params: ModelParams | None = None) -> None:
        self.params = params or ModelParams()
        self.client = pybullet.connect(pybullet.DIRECT)
        self.bodies: list = []
        self.start_poses: NDArray | None = None
        self._parts = None
        self._fresh = False

    def close(self) -> None:
        """Disconnect the model's client (idempotent)."""
        if self.client is not None and self.client >= 0:
            pybullet.disconnect(physicsClientId=self.client)
        self.client = None

    def load(self, scene, pusher) -> None:
        """Take ``scene`` (push_planner Scene) and a ``pusher`` box; build its world.

        Raises
        ------
        ValueError
            If an object has no usable geometry.
        """
        p = self.params
        parts = []
        for obj in scene.objects:
            vertices = object_parts(obj)
            if not vertices:
                raise ValueError(f'object {obj.id} has no geometry to simulate')
            centre = np.asarray(obj.centroid, dtype=np.float64)
            volumes = np.array([trimesh.convex.convex_hull(v).volume for v in vertices])
            mass = float(np.clip(p.density * volumes.sum(), *p.mass_range))
            share = mass * volumes / max(volumes.sum(), 1e-12)
            parts.append((centre, [(v - centre).tolist() for v in vertices], share))
        self._parts = parts
        self._bin_size = tuple(float(s) for s in scene.bin.size)
        self._pusher = pusher
        self.start_poses = np.array([np.concatenate([centre, [0.0, 0.0, 0.0, 1.0]])
                                     for centre, _, _ in parts]).reshape(-1, 7)
        self._from_start = [np.linalg.inv(matrix_from_pose(pose)) for pose in self.start_poses]
        self._build()

    def _build(self) -> None:
        """The loaded scene's world, from nothing: bin, objects at rest, pusher parked."""
        p, c = self.params, self.client
        pybullet.resetSimulation(physicsClientId=c)
        pybullet.setGravity(0, 0, -9.81, physicsClientId=c)
        pybullet.setPhysicsEngineParameter(fixedTimeStep=p.time_step, numSolverIterations=50,
                                           physicsClientId=c)
        self.bin_body = bin_world.create_bin(c, bin_world.BinParams(size=self._bin_size),
                                             p.friction)
        self.bodies = []
        for centre, vertices, share in self._parts:
            shapes = [pybullet.createCollisionShape(pybullet.GEOM_MESH, vertices=v,
                                                    physicsClientId=c) for v in vertices]
            # Extra parts as fixed links of one rigid multibody (pybullet's mesh arrays
            # take files only); every frame at the centre, so the parts keep their places.
            extra = len(vertices) - 1
            body = pybullet.createMultiBody(
                float(share[0]), shapes[0], basePosition=centre.tolist(),
                linkMasses=share[1:].tolist(), linkCollisionShapeIndices=shapes[1:],
                linkVisualShapeIndices=[-1] * extra, linkPositions=[[0, 0, 0]] * extra,
                linkOrientations=[[0, 0, 0, 1]] * extra,
                linkInertialFramePositions=[[0, 0, 0]] * extra,
                linkInertialFrameOrientations=[[0, 0, 0, 1]] * extra,
                linkParentIndices=[0] * extra, linkJointTypes=[pybullet.JOINT_FIXED] * extra,
                linkJointAxis=[[0, 0, 1]] * extra, physicsClientId=c)
            for link in range(-1, extra):
                pybullet.changeDynamics(body, link, lateralFriction=p.friction,
                                        rollingFriction=1e-3, spinningFriction=1e-3,
                                        restitution=0.0, physicsClientId=c)
            self.bodies.append(body)
        pusher = self._pusher
        half = [pusher.depth / 2, pusher.width / 2, pusher.height / 2]
        box = pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half,
                                            physicsClientId=c)
        self.pusher = pybullet.createMultiBody(1.0, box, basePosition=[0, 0, 1.0],
                                               physicsClientId=c)
        pybullet.changeDynamics(self.pusher, -1, lateralFriction=p.friction,
                                physicsClientId=c)
        self.pusher_half_height = pusher.height / 2
        self.constraint = pybullet.createConstraint(
            self.pusher, -1, -1, -1, pybullet.JOINT_FIXED, [0, 0, 0], [0, 0, 0], [0, 0, 1.0],
            physicsClientId=c)
        # One step, then the objects at rest: the contacts exist before the push starts.
        pybullet.stepSimulation(physicsClientId=c)
        for body in self.bodies:
            pybullet.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        self._fresh = True

    def _place_pusher(self, xyz, quat: list) -> list:
        """Drive the pusher's tip toward ``xyz`` at orientation ``quat``; returns its centre."""
        centre = [float(xyz[0]), float(xyz[1]), float(xyz[2]) + self.pusher_half_height]
        pybullet.changeConstraint(self.constraint, centre, quat, maxForce=self.params.pusher_force,
                                  physicsClientId=self.client)
        return centre

    def set_friction(self, friction: float) -> None:
        """Lateral friction of every object part, the bin and the pusher."""
        c = self.client
        for body in self.bodies + [self.bin_body, self.pusher]:
            for link in range(-1, pybullet.getNumJoints(body, physicsClientId=c)):
                pybullet.changeDynamics(body, link, lateralFriction=float(friction),
                                        physicsClientId=c)

    def predict(self, start, end, friction: float | None = None) -> NDArray[np.float64]:
        """Rigid transforms (n, 4, 4) of every object from now to after the push.

        ``start``, ``end``: (3,) pusher tip positions in the bin frame (the planner's
        PushPlan); ``friction`` overrides ``params.friction`` for this prediction. The
        world is built afresh from the loaded scene first (unless it is unused since
        :meth:`load`), so calls are independent and deterministic.
        """
        if self._parts is None:
            raise RuntimeError('PushForwardModel.predict called before load')
        if not self._fresh:
            self._build()
        self._fresh = False
        c, p = self.client, self.params
        self.set_friction(p.friction if friction is None else friction)
        start, end = np.asarray(start, dtype=np.float64), np.asarray(end, dtype=np.float64)
        travel = end[:2] - start[:2]
        # One orientation for the whole push (computed per step it cost 12 % of a plan).
        quat = Rotation.from_euler('z', float(np.arctan2(travel[1], travel[0]))).as_quat().tolist()
        centre = self._place_pusher(start, quat)
        pybullet.resetBasePositionAndOrientation(self.pusher, centre, quat, physicsClientId=c)
        pybullet.resetBaseVelocity(self.pusher, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        steps = max(1, int(np.ceil(np.linalg.norm(travel) / (p.push_speed * p.time_step))))
        for tip in start + (end - start) * (np.arange(1, steps + 1) / steps)[:, None]:
            self._place_pusher(tip, quat)
            pybullet.stepSimulation(physicsClientId=c)
        centre = self._place_pusher(end + np.array([0.0, 0.0, 0.2]), quat)
        pybullet.resetBasePositionAndOrientation(self.pusher, centre, quat, physicsClientId=c)
        for _ in range(int(round(p.settle_time / p.time_step))):
            pybullet.stepSimulation(physicsClientId=c)
        out = np.empty((len(self.bodies), 4, 4))
        for i, body in enumerate(self.bodies):
            pos, orn = pybullet.getBasePositionAndOrientation(body, physicsClientId=c)
            out[i] = matrix_from_pose(np.concatenate([pos, orn])) @ self._from_start[i]
        return out


def prism_hulls(scene) -> list:
    """Per object of ``scene``, the convex hull of its footprint prism (None for an object
    with a mesh): what :func:`moved_meshes` moves, computed once for many predictions."""
    return [None if obj.mesh is not None else trimesh.convex.convex_hull(object_parts(obj)[0])
            for obj in scene.objects]


def moved_meshes(scene, transforms: NDArray, hulls: list | None = None) -> list:
    """The scene's meshes (or footprint prisms) moved by ``transforms`` (n, 4, 4).

    ``hulls``: :func:`prism_hulls` of ``scene`` (None: computed here). A hull is copied
    with its cache, so the moved prism is the same, bit for bit, as one made afresh (the
    lookahead moves the same prisms for every candidate push: profiled, recomputing the
    hulls was 5 % of a ``value:sim_lookahead`` clutter-removal round).
    """
    hulls = prism_hulls(scene) if hulls is None else hulls
    out = []
    for obj, hull, t in zip(scene.objects, hulls, transforms):
        mesh = obj.mesh.copy() if obj.mesh is not None else hull.copy(include_cache=True)
        mesh.apply_transform(t)
        out.append(mesh)
    return out
