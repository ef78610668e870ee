"""Clutter-removal scenes (VGN's protocol, Breyer et al. 2020, in our bin) and object sets.

A round starts from one scene, the same for every mode (:class:`RoundScene`: objects,
settled poses, friction; :func:`load_round` rebuilds it exactly, without stepping):

- ``pile``: the objects, randomly rotated, dropped in a cluster from above the bin
  (centres within :data:`PILE_RADIUS` of a random point, stacked heights) and settled in
  pybullet; objects that bounce out of the bin are removed before the round;
- ``packed``: the objects upright (their own frame's z up) with a random yaw, placed on
  the floor without contact (footprint circles :data:`PACKED_GAP` apart, rejection
  sampled; an object that does not fit after :data:`PACKED_TRIES` draws is left out, as
  VGN does), then settled.

Objects come from the project's set (``push_sim.heap.sample_specs``: random_urdfs 000..799
and generated shapes) or from a user's folder laid out as VGN's object sets are
(:func:`load_object_set`: ``DIR/*.urdf``, each with its mass, friction and mesh files
beside it), drawn with replacement.

:func:`ejected_objects` says which objects left the bin volume (thrown out by an action).
"""

from dataclasses import dataclass
import glob
import os
import xml.etree.ElementTree as ElementTree

import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_sim import bin_world, heap

SCENE_KINDS = ('pile', 'packed')
#: Pile: drop centres within this radius of the pile's centre, metres (VGN drops its
#: pile from a 0.1 m box: a cluster, not a layer over the whole bin).
PILE_RADIUS = 0.05
#: Packed: least gap between two footprint circles, and draws per object, before it is
#: left out.
PACKED_GAP, PACKED_TRIES = 0.005, 1000
#: Objects not yet placed wait here (far outside the bin, one per metre; never stepped).
PARKING = (10.0, 0.0, 1.0)


@dataclass(frozen=True)
class UrdfObject:
    """An object of a user's set: its URDF file (mass, friction and meshes as given)."""

    path: str
    scale: float = 1.0

    def to_dict(self) -> dict:
        """JSON-ready dictionary (what ``HeapState.to_dict`` needs of a spec)."""
        return {'kind': 'urdf_file', 'path': self.path, 'scale': self.scale}


@dataclass
class RoundScene:
    """The objects a round starts with.

    Attributes
    ----------
    scene : str
        The scene's name (``pile_5``, ``hard_heaps``, ...).
    round_id : int
    seed : int
        The round's seed (its scene draw, camera frames, planner, grasp errors).
    friction : float
        Lateral friction of the bin (and of the project's objects).
    objects : list of (ObjectSpec or UrdfObject, (7,) pose)
        Settled poses, bin frame; object ``i`` of the list is heap object ``i``.
    """

    scene: str
    round_id: int
    seed: int
    friction: float
    objects: list


def check_object_urdf(path: str) -> str:
    """Return ``path`` if it is a URDF whose links have a mass and existing meshes.

    Raises
    ------
    ValueError
        Not parseable, no ``<link>``, no ``<mass value=...>``, or a mesh ``filename``
        that does not exist relative to the URDF's folder.
    """
    try:
        root = ElementTree.parse(path).getroot()
    except (ElementTree.ParseError, OSError) as err:
        raise ValueError(f'expected a readable URDF, got {path}: {err}') from None
    if root.tag != 'robot' or root.find('link') is None:
        raise ValueError(f'expected a URDF <robot> with a <link>, got {path}')
    if root.find('.//inertial/mass') is None:
        raise ValueError(f'expected a mass (<inertial><mass value=...>) in {path}')
    meshes = [m.get('filename', '') for m in root.iter('mesh')]
    if not meshes:
        raise ValueError(f'expected mesh geometry (<mesh filename=...>) in {path}')
    folder = os.path.dirname(os.path.abspath(path))
    for name in meshes:
        if not os.path.isfile(os.path.join(folder, name)):
            raise ValueError(f'expected the mesh {name!r} of {path} beside it, '
                             f'got no such file')
    return path


def load_object_set(folder: str) -> list:
    """The URDF files of a VGN-layout object folder, sorted by name, each checked.

    Raises
    ------
    ValueError
        ``folder`` is not a directory, holds no ``*.urdf``, or a URDF fails
        :func:`check_object_urdf`.
    """
    if not os.path.isdir(folder):
        raise ValueError(f'expected --objects to be a folder of URDF files, got {folder!r} '
                         f'(not a directory)')
    paths = sorted(glob.glob(os.path.join(folder, '*.urdf')))
    if not paths:
        raise ValueError(f'expected URDF files (*.urdf) in {folder!r}, got none')
    return [UrdfObject(check_object_urdf(p)) for p in paths]


def parse_scene_name(name: str, objects_per_round: int) -> tuple:
    """(kind, objects per round) of a scene name: ``pile``, ``packed`` (with
    ``objects_per_round``) or ``pile_<n>``, ``packed_<n>``.

    Raises
    ------
    ValueError
        An unknown kind or a count below 1.
    """
    kind, _, count = str(name).partition('_')
    if kind not in SCENE_KINDS or (count and not count.isdigit()):
        raise ValueError(f"expected a scene 'pile', 'packed', 'pile_<n>', 'packed_<n>' or "
                         f"'hard_heaps', got {name!r}")
    n = int(count) if count else int(objects_per_round)
    if n < 1:
        raise ValueError(f'expected at least 1 object per round, got {n} ({name!r})')
    return kind, n


def pile_positions(rng: np.random.Generator, sizes: ArrayLike, bin_size: ArrayLike,
                   radius: float = PILE_RADIUS) -> NDArray[np.float64]:
    """Drop positions of a pile: (n, 3) float64, metres, bin frame.

    The pile's centre is uniform in the bin shrunk by ``radius`` and the largest object;
    each object's xy is uniform in the disc of ``radius`` around it; heights are
    stacked from 2 cm above the walls, each object ``size`` tall plus 1 cm.
    """
    sizes = np.asarray(sizes, dtype=np.float64).reshape(-1)
    length, width, height = (float(v) for v in bin_size)
    margin = radius + (0.5 * float(sizes.max()) if sizes.size else 0.0)
    half = np.maximum(np.array([length, width]) / 2 - margin, 0.0)
    centre = rng.uniform(-half, half)
    r = radius * np.sqrt(rng.uniform(0.0, 1.0, sizes.size))
    angle = rng.uniform(0.0, 2 * np.pi, sizes.size)
    xy = centre + np.c_[r * np.cos(angle), r * np.sin(angle)]
    z = height + 0.02 + np.cumsum(sizes + 0.01) - 0.5 * sizes - 0.01
    return np.c_[xy, z]


def packed_positions(rng: np.random.Generator, radii: ArrayLike, bin_size: ArrayLike,
                     gap: float = PACKED_GAP, tries: int = PACKED_TRIES) -> NDArray:
    """Floor positions of upright objects without contact: (n, 2) float64, NaN rows for
    objects that did not fit.

    Object ``i`` is a circle of ``radii[i]`` (metres); its centre is drawn uniformly
    where the circle lies inside the bin, up to ``tries`` times, until it is at least
    ``gap`` from every placed circle.
    """
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    half = np.array([float(bin_size[0]), float(bin_size[1])]) / 2
    out = np.full((radii.size, 2), np.nan)
    for i, r in enumerate(radii):
        lim = half - r - gap
        if np.any(lim < 0.0):
            continue
        draws = rng.uniform(-lim, lim, (int(tries), 2))
        placed = ~np.isnan(out[:, 0])
        if placed.any():
            d = np.linalg.norm(draws[:, None, :] - out[None, placed], axis=-1)
            ok = np.all(d >= r + radii[placed][None] + gap, axis=1)
        else:
            ok = np.ones(len(draws), dtype=bool)
        if ok.any():
            out[i] = draws[int(np.argmax(ok))]
    return out


def ejected_objects(before: ArrayLike, poses: dict, picked, bin_size: ArrayLike) -> list:
    """Objects that left the bin during an action without the gripper.

    Parameters
    ----------
    before : sequence of int
        Object ids in the bin before the action.
    poses : dict int -> (7,) float
        Poses (bin frame) of the objects the sim still holds after it; an id of
        ``before`` missing here was removed by the sim (it left the bin).
    picked : int or None
        The object the grasp picked (it left with the gripper), if any.
    bin_size : (3,) float, metres

    Returns
    -------
    list of int
        Sorted ids: missing and not picked, or whose centre of mass is outside the bin
        volume (``push_sim.heap.in_bin``).
    """
    out = []
    for i in sorted(int(v) for v in before):
        if picked is not None and i == int(picked):
            continue
        if i not in poses or not heap.in_bin(np.asarray(poses[i], dtype=np.float64),
                                             bin_size):
            out.append(i)
    return out


def spawn(cell, source, pose, friction: float) -> int:
    """Load one object (ObjectSpec or UrdfObject) at ``pose`` in the cell's world."""
    import pybullet
    pose = np.asarray(pose, dtype=np.float64)
    if isinstance(source, UrdfObject):
        # A user's object keeps its URDF's mass and friction.
        return pybullet.loadURDF(source.path, pose[:3].tolist(), pose[3:].tolist(),
                                 globalScaling=float(source.scale),
                                 physicsClientId=cell.client)
    return heap.spawn_object(cell.client, source, pose, friction, cell.config.objects,
                             cell.config.cache_dir)


def load_round(cell, scene: RoundScene) -> None:
    """The round's objects at their settled poses in an empty bin (no stepping)."""
    cell.clear(scene.seed, scene.friction)
    for i, (source, pose) in enumerate(scene.objects):
        cell.add_body(i, spawn(cell, source, pose, scene.friction), source)


def draw_sources(rng: np.random.Generator, n: int, cell, object_set: list | None) -> list:
    """``n`` objects: from ``object_set`` (with replacement) or the project's set."""
    if object_set:
        return [object_set[int(i)] for i in rng.integers(0, len(object_set), n)]
    return heap.sample_specs(rng, n, cell.config.objects)


def generate_round(cell, scene: str, round_id: int, seed: int, kind: str, n: int,
                   object_set: list | None = None) -> RoundScene:
    """Draw, place and settle a ``kind`` scene of ``n`` objects (see the module docstring).

    The cell is left holding it. Raises ValueError for an unknown kind or an object the
    sim cannot build.
    """
    import pybullet
    from scipy.spatial.transform import Rotation
    if kind not in SCENE_KINDS:
        raise ValueError(f'expected a scene kind in {SCENE_KINDS}, got {kind!r}')
    rng = np.random.default_rng([int(seed), 0])
    friction = bin_world.sample_friction(rng, cell.config.bin)
    sources = draw_sources(rng, n, cell, object_set)
    cell.clear(seed, friction)
    bodies, lows, extents = [], [], []
    for i, source in enumerate(sources):
        park = np.r_[PARKING[0] + i, PARKING[1:], 0.0, 0.0, 0.0, 1.0]
        bodies.append(spawn(cell, source, park, friction))
        box = pybullet.getAABB(bodies[-1], physicsClientId=cell.client)
        lo, hi = np.asarray(box[0]), np.asarray(box[1])
        lows.append(lo - park[:3])
        extents.append(hi - lo)
    lows, extents = np.array(lows).reshape(-1, 3), np.array(extents).reshape(-1, 3)
    if kind == 'pile':
        positions = pile_positions(rng, extents.max(axis=1), cell.config.bin.size)
        quats = Rotation.random(len(sources), random_state=rng).as_quat().reshape(-1, 4)
    else:
        xy = packed_positions(rng, 0.5 * np.hypot(extents[:, 0], extents[:, 1]),
                              cell.config.bin.size)
        positions = np.c_[xy, 0.001 - lows[:, 2]]
        yaw = rng.uniform(0.0, 2 * np.pi, len(sources))
        quats = np.c_[np.zeros((len(sources), 2)), np.sin(yaw / 2), np.cos(yaw / 2)]
    kept = []
    for i, body in enumerate(bodies):
        if np.isnan(positions[i, 0]):
            pybullet.removeBody(body, physicsClientId=cell.client)
            continue
        pybullet.resetBasePositionAndOrientation(body, positions[i].tolist(),
                                                 quats[i].tolist(),
                                                 physicsClientId=cell.client)
        kept.append((sources[i], body))
    for i, (source, body) in enumerate(kept):
        cell.add_body(i, body, source)
    heap.settle(cell.client, list(cell.bodies.values()), cell.config.heap,
                cell.config.bin.time_step)
    cell.remove_escaped()
    objects = [(cell.specs[i], heap.body_pose(cell.client, cell.bodies[i]))
               for i in sorted(cell.bodies)]
    return RoundScene(scene, int(round_id), int(seed), float(friction), objects)


def round_from_heap(scene: str, round_id: int, seed: int, state) -> RoundScene:
    """A round starting from a saved heap (``push_sim.heap.HeapState``, e.g. an
    Algorithm-1 leftover heap)."""
    objects = [(o.spec, np.asarray(o.pose, dtype=np.float64))
               for o in sorted(state.objects, key=lambda o: o.id)]
    return RoundScene(scene, int(round_id), int(seed), float(state.friction), objects)
