"""Heaps: N objects dropped into the bin, settled, serialised and restored exactly.

A heap is a pure function of its seed (and the parameters): the seed draws the
friction, the object specs and the drop poses; the physics is stepped
deterministically. :class:`HeapState` records the settled result (object specs,
poses, friction, seed) as JSON, and :func:`restore_heap` rebuilds it without
stepping, so an experiment can come back to exactly the same heap.
"""

from dataclasses import dataclass, field
import json

import numpy as np
from numpy.typing import NDArray
from push_core.frames import check_pose, matrix_from_pose
from push_core.validation import check_bin_size
from push_sim.bin_world import BinParams
from push_sim.objects import (object_mesh, ObjectParams, ObjectSpec, random_spec,
                              write_object_urdf)
import pybullet
from scipy.spatial import ConvexHull, QhullError
from scipy.spatial.transform import Rotation
import trimesh


@dataclass(frozen=True)
class HeapParams:
    """Dropping and settling.

    Attributes
    ----------
    n_objects : int
        Default number of objects.
    wall_margin : float
        Drop centres stay this far inside the walls, metres.
    drop_gap : float
        Vertical gap between consecutive drop heights, metres (plus the object size).
    lin_vel_tol, ang_vel_tol : float
        Settled when every object is below both (m/s, rad/s) ...
    quiet_time : float
        ... for this long, seconds.
    max_time : float
        Cap on settling time, seconds; objects still rocking then are damped.
    damp_time : float
        Extra time with strong damping for objects still moving at the cap, seconds.
    contact_distance : float
        Two objects closer than this touch (ground truth 'touches'), metres.
    """

    n_objects: int = 10
    wall_margin: float = 0.04
    drop_gap: float = 0.01
    lin_vel_tol: float = 0.01
    ang_vel_tol: float = 0.1
    quiet_time: float = 0.1
    max_time: float = 3.0
    damp_time: float = 1.0
    contact_distance: float = 0.002


@dataclass
class HeapObject:
    """One object of a heap: its id (0..n-1), geometry spec and pose in the bin frame."""

    id: int
    spec: ObjectSpec
    pose: NDArray[np.float64]


@dataclass
class HeapState:
    """Serialisable heap: enough to rebuild it exactly.

    Attributes
    ----------
    seed : int
    friction : float
        Lateral friction coefficient of objects and bin.
    bin_size : (3,) float
    objects : list of HeapObject
        Poses are [x, y, z, qx, qy, qz, qw] in the bin frame.
    settle_time : float
        Simulated seconds it took to settle (information only).
    """

    seed: int
    friction: float
    bin_size: tuple
    objects: list = field(default_factory=list)
    settle_time: float = 0.0

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {'seed': int(self.seed), 'friction': float(self.friction),
                'bin_size': [float(v) for v in self.bin_size],
                'settle_time': float(self.settle_time),
                'objects': [{'id': o.id, 'spec': o.spec.to_dict(),
                             'pose': [float(v) for v in o.pose]} for o in self.objects]}

    def to_json(self) -> str:
        """JSON text (round-trips exactly through :meth:`from_json`)."""
        return json.dumps(self.to_dict())

    @classmethod
    def from_dict(cls, data: dict) -> 'HeapState':
        """Inverse of :meth:`to_dict`; validates poses and specs."""
        objects = [HeapObject(int(o['id']), ObjectSpec.from_dict(o['spec']),
                              check_pose(o['pose'], f'pose of object {o["id"]}'))
                   for o in data['objects']]
        return cls(seed=int(data['seed']), friction=float(data['friction']),
                   bin_size=tuple(check_bin_size(data['bin_size']).tolist()),
                   objects=objects, settle_time=float(data.get('settle_time', 0.0)))

    @classmethod
    def from_json(cls, text: str) -> 'HeapState':
        """Parse :meth:`to_json` output."""
        return cls.from_dict(json.loads(text))


@dataclass
class GroundTruthObject:
    """Ground truth of one object, bin frame.

    Attributes
    ----------
    id : int
    kind : str
    mesh : trimesh.Trimesh
        The object's surface transformed into the bin frame, metres.
    pose : (7,) float
    mass : float
        kg.
    com : (3,) float
        Centre of mass, bin frame.
    footprint : (k, 2) float
        Convex hull of the mesh projected onto the floor, counter-clockwise.
    height : float
        Highest point above the floor, metres.
    touches : list of int
        Ids of objects closer than ``HeapParams.contact_distance``.
    """

    id: int
    kind: str
    mesh: trimesh.Trimesh
    pose: NDArray[np.float64]
    mass: float
    com: NDArray[np.float64]
    footprint: NDArray[np.float64]
    height: float
    touches: list = field(default_factory=list)


def spawn_object(client: int, spec: ObjectSpec, pose, friction: float,
                 params: ObjectParams, cache_dir: str) -> int:
    """Load one object at ``pose`` (bin frame) and return its body id."""
    pose = check_pose(pose)
    body = pybullet.loadURDF(write_object_urdf(spec, params, cache_dir), pose[:3].tolist(),
                             pose[3:].tolist(), physicsClientId=client)
    pybullet.changeDynamics(body, -1, lateralFriction=friction, rollingFriction=1e-3,
                            spinningFriction=1e-3, restitution=0.0, physicsClientId=client)
    return body


def drop_poses(rng: np.random.Generator, specs: list, bin_params: BinParams,
               heap_params: HeapParams) -> list:
    """Random drop poses: uniform xy inside the walls, stacked heights, random rotation."""
    length, width, height = bin_params.size
    z = height + 0.02
    poses = []
    for spec in specs:
        margin = max(heap_params.wall_margin, spec.size / 2)
        x = rng.uniform(-length / 2 + margin, length / 2 - margin)
        y = rng.uniform(-width / 2 + margin, width / 2 - margin)
        z += spec.size / 2
        quat = Rotation.from_quat(rng.normal(size=4)).as_quat()
        poses.append(np.concatenate([[x, y, z], quat]))
        z += spec.size / 2 + heap_params.drop_gap
    return poses


def moving(client: int, bodies: list, params: HeapParams) -> list:
    """Bodies whose linear or angular speed is above the settle thresholds."""
    out = []
    for body in bodies:
        lin, ang = pybullet.getBaseVelocity(body, physicsClientId=client)
        if np.linalg.norm(lin) > params.lin_vel_tol or np.linalg.norm(ang) > params.ang_vel_tol:
            out.append(body)
    return out


def settle(client: int, bodies: list, params: HeapParams, time_step: float,
           min_time: float = 0.0) -> float:
    """Step until every body is quiet for ``quiet_time``; return the simulated time.

    After ``max_time`` the bodies still moving (rocking on a curved face, for
    instance) get strong damping for up to ``damp_time``; then all velocities are
    zeroed so the heap is static when this returns.
    """
    quiet_steps = max(1, int(round(params.quiet_time / time_step)))
    quiet, steps, t = 0, 0, 0.0
    while t < params.max_time:
        pybullet.stepSimulation(physicsClientId=client)
        steps += 1
        t = steps * time_step
        # Checking every fourth step is enough and keeps settling cheap.
        if steps % 4:
            continue
        quiet = quiet + 4 if (t >= min_time and not moving(client, bodies, params)) else 0
        if quiet >= quiet_steps:
            break
    rocking = moving(client, bodies, params)
    if rocking:
        for body in rocking:
            pybullet.changeDynamics(body, -1, linearDamping=0.9, angularDamping=0.9,
                                    physicsClientId=client)
        for _ in range(int(params.damp_time / time_step)):
            pybullet.stepSimulation(physicsClientId=client)
            t += time_step
            if not moving(client, rocking, params):
                break
        for body in rocking:
            pybullet.changeDynamics(body, -1, linearDamping=0.04, angularDamping=0.04,
                                    physicsClientId=client)
    for body in bodies:
        pybullet.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=client)
    return t


def in_bin(pose, bin_size) -> bool:
    """Whether a centre of mass lies inside the bin's interior (small tolerance)."""
    length, width, height = bin_size
    x, y, z = pose[:3]
    return abs(x) <= length / 2 + 0.005 and abs(y) <= width / 2 + 0.005 and -0.005 <= z


def body_pose(client: int, body: int) -> NDArray[np.float64]:
    """(7,) pose of a body's base in the world (bin) frame."""
    pos, quat = pybullet.getBasePositionAndOrientation(body, physicsClientId=client)
    return np.array(list(pos) + list(quat), dtype=np.float64)


def footprint_polygon(points_xy: NDArray) -> NDArray[np.float64]:
    """Counter-clockwise convex hull (k, 2) of (n, 2) points; degenerate input kept."""
    pts = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    try:
        hull = ConvexHull(pts)
    except (QhullError, ValueError):
        return pts[:min(len(pts), 2)]
    return pts[hull.vertices]


def ground_truth_object(client: int, body: int, obj_id: int, spec: ObjectSpec,
                        params: ObjectParams) -> GroundTruthObject:
    """Ground truth of one spawned object (without 'touches')."""
    pose = body_pose(client, body)
    mesh = object_mesh(spec)
    mesh.apply_transform(matrix_from_pose(pose))
    mass = pybullet.getDynamicsInfo(body, -1, physicsClientId=client)[0]
    return GroundTruthObject(
        id=obj_id, kind=spec.kind, mesh=mesh, pose=pose, mass=float(mass),
        com=pose[:3].copy(), footprint=footprint_polygon(mesh.vertices[:, :2]),
        height=float(mesh.vertices[:, 2].max()))


def touching_pairs(client: int, bodies: dict, distance: float) -> dict:
    """Map id -> sorted ids of objects within ``distance`` (pybullet closest points)."""
    ids = sorted(bodies)
    touches = {i: [] for i in ids}
    for a_i, a in enumerate(ids):
        for b in ids[a_i + 1:]:
            if pybullet.getClosestPoints(bodies[a], bodies[b], distance,
                                         physicsClientId=client):
                touches[a].append(b)
                touches[b].append(a)
    return touches


def sample_specs(rng: np.random.Generator, n: int, params: ObjectParams) -> list:
    """Draw ``n`` object specs."""
    if isinstance(n, bool) or int(n) != n or n < 0:
        raise ValueError(f'expected a non-negative integer number of objects, got {n!r}')
    return [random_spec(rng, params) for _ in range(int(n))]
