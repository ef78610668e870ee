"""Push segments and their collision checks (Section V).

A linear push of object i along unit direction d passes through the object's centre of
mass: the closed jaws (a box ``depth`` along d, ``width`` across, ``height`` up from the
tips) start behind the object, ``approach_clearance`` from its footprint, and travel
``push_length`` along d at ``push_height``. The segment is clipped so that the box never
leaves the bin interior shrunk by the box's half extents along x and y plus
``wall_clearance`` (:func:`pusher_bounds`), which keeps the pusher off the walls by
construction.

Section V keeps only collision-free pushes: the pusher swept from start to end may touch
the target only. The swept volume of a box translated along its own axis is again a
box, covering the segment plus half the depth at each end. Two checkers:

- ``FclChecker`` (full state): python-fcl box-vs-BVH tests of the swept box against the
  non-target objects (meshes when present, else footprints extruded to their height)
  and the four walls, after a vectorised bounding-box prefilter;
- ``ImageChecker`` (segmented clouds): the swept rectangle sampled densely and looked
  up in an occupancy image of the observed footprints (grown by one pixel, so a true
  overlap is never missed), walls being the image border.

Objects no taller than ``push_height`` are passed over by the jaws and are no obstacle.
"""

from dataclasses import dataclass
import math

import fcl
import numpy as np

from push_planner.raster import FloorGrid, label_counts, object_masks
from push_planner.scene import BinGeometry, BoolArray, FloatArray, PlannerConfig, Scene

#: Wall slab thickness for the FCL model of the bin, metres.
_WALL_THICKNESS = 0.05


@dataclass(frozen=True, eq=False)
class PushSegments:
    """Candidate pushes of one object.

    Attributes
    ----------
    directions : (m, 2) float64, unit push directions
    starts, ends : (m, 2) float64, pusher centre on the floor plane, metres
    lengths : (m,) float64, pusher travel after clipping, metres
    travel : (m,) float64, displacement of the target (length minus the approach gap)
    valid : (m,) bool, start inside the bin and travel >= ``min_travel``
    """

    directions: FloatArray
    starts: FloatArray
    ends: FloatArray
    lengths: FloatArray
    travel: FloatArray
    valid: BoolArray


def pusher_bounds(bin_geometry, directions: FloatArray, config) -> FloatArray:
    """(m, 2) largest |x|, |y| of the pusher's centre for each direction: the bin's half
    extents less the box's half extents and ``config.wall_clearance``."""
    pusher = config.pusher
    return (bin_geometry.half_extents - config.wall_clearance
            - pusher_half_extents(directions, pusher.depth, pusher.width))


def pusher_half_extents(directions: FloatArray, depth: float, width: float) -> FloatArray:
    """(m, 2) half extents along x and y of the pusher box oriented along each direction."""
    ax, ay = np.abs(directions[:, 0]), np.abs(directions[:, 1])
    return np.stack([0.5 * (ax * depth + ay * width), 0.5 * (ay * depth + ax * width)],
                    axis=1)


def push_segments(footprint: FloatArray, centroid: FloatArray, directions: FloatArray,
                  bin_geometry: BinGeometry, config: PlannerConfig,
                  lengths: FloatArray = None) -> PushSegments:
    """Pushes through ``centroid`` along ``directions``, clipped to the bin (Section V).

    Parameters
    ----------
    footprint : (k, 2) float64, or (m, k, 2) one per candidate
        Target footprint, metres (padded by repeating a vertex when stacked).
    centroid : (2,) float64, or (m, 2) one per candidate
        Target centre of mass on the floor, metres.
    directions : (m, 2) float64
        Unit push directions.
    bin_geometry : BinGeometry
    config : PlannerConfig
    lengths : (m,) float64, optional
        Pusher travel per candidate before clipping; default ``config.push_length``.

    Returns
    -------
    PushSegments
    """
    directions = np.asarray(directions, dtype=np.float64).reshape(-1, 2)
    pusher = config.pusher
    footprint = np.asarray(footprint, dtype=np.float64)
    if footprint.ndim == 3:     # one (padded) footprint and centroid per candidate
        relative = footprint - np.asarray(centroid)[:, None, :]
        back = np.einsum('mkj,mj->mk', relative, -directions).max(axis=1)
    else:
        back = ((footprint - centroid) @ -directions.T).max(axis=0)
    starts = centroid - (back + 0.5 * pusher.depth + config.approach_clearance)[:, None] * (
        directions)
    bounds = pusher_bounds(bin_geometry, directions, config)
    start_inside = np.all(np.abs(starts) <= bounds + 1e-12, axis=1)
    with np.errstate(divide='ignore', invalid='ignore'):
        room = np.where(directions > 0.0, (bounds - starts) / directions,
                        np.where(directions < 0.0, (-bounds - starts) / directions, np.inf))
    wanted = np.full(len(directions), config.push_length) if lengths is None else (
        np.asarray(lengths, dtype=np.float64))
    clipped = np.clip(np.minimum(wanted, room.min(axis=1)), 0.0, None)
    travel = clipped - config.approach_clearance
    valid = start_inside & (travel >= config.min_travel - 1e-12)
    ends = starts + clipped[:, None] * directions
    return PushSegments(directions, starts, ends, clipped, travel, valid)


def sweep_polygons(starts: FloatArray, ends: FloatArray, depth: float,
                   width: float) -> FloatArray:
    """(m, 4, 2) counter-clockwise rectangles swept by the pusher box, metres."""
    axis = ends - starts
    length = np.linalg.norm(axis, axis=1, keepdims=True)
    direction = axis / np.where(length > 0.0, length, 1.0)
    normal = np.stack([-direction[:, 1], direction[:, 0]], axis=1)
    back = starts - 0.5 * depth * direction
    front = ends + 0.5 * depth * direction
    half = 0.5 * width * normal
    return np.stack([back - half, front - half, front + half, back + half], axis=1)


def start_clear_of_target(footprint: FloatArray, starts: FloatArray,
                          directions: FloatArray, depth: float) -> BoolArray:
    """True where the pusher box at the start lies behind the target's footprint.

    ``footprint`` is (k, 2) for all candidates or (m, k, 2), one (padded) per candidate.

    Separation along the push direction is a separating axis of the box and the convex
    footprint, so this is exact (and implies 3-D separation from the object above it).
    """
    front = np.einsum('ij,ij->i', starts, directions) + 0.5 * depth
    if footprint.ndim == 3:     # one (padded) footprint per candidate
        nearest = np.einsum('mkj,mj->mk', footprint, directions).min(axis=1)
    else:
        nearest = (footprint @ directions.T).min(axis=0)
    return front <= nearest + 1e-12


class ImageChecker:
    """Image-space swept-footprint check against observed occupancy (segmented clouds)."""

    def __init__(self, scene: Scene, config: PlannerConfig, grid: FloorGrid) -> None:
        self._grid = grid
        self._config = config
        footprints = [o.footprint for o in scene.objects]
        masks = object_masks(grid, footprints, margin=grid.resolution)
        masks[[o.height <= config.push_height for o in scene.objects]] = False
        self._masks = masks
        self._counts = label_counts(masks)
        self._half = scene.bin.half_extents
        # Samples closer than res / sqrt(2) plus one-pixel growth: a true overlap of the
        # swept rectangle with a footprint always lands a sample on a marked pixel.
        self._step = 0.99 * grid.resolution / math.sqrt(2.0)

    def collision_free(self, target, starts: FloatArray, ends: FloatArray) -> BoolArray:
        """(m,) True where the swept pusher meets no object but its target.

        ``target`` is one row for all candidates or an (m,) array of rows.
        """
        if len(starts) == 0:
            return np.zeros(0, dtype=bool)
        targets = np.broadcast_to(np.asarray(target, dtype=np.int64), (len(starts),))
        pusher = self._config.pusher
        axis = ends - starts
        length = np.linalg.norm(axis, axis=1)
        direction = axis / np.where(length > 0.0, length, 1.0)[:, None]
        normal = np.stack([-direction[:, 1], direction[:, 0]], axis=1)
        n_u = int(math.ceil((length.max() + pusher.depth) / self._step)) + 1
        n_v = int(math.ceil(pusher.width / self._step)) + 1
        fraction = np.linspace(0.0, 1.0, n_u)
        u = fraction[None, :] * (length + pusher.depth)[:, None] - 0.5 * pusher.depth
        v = np.linspace(-0.5 * pusher.width, 0.5 * pusher.width, n_v)
        points = (starts[:, None, None, :] + u[:, :, None, None] * direction[:, None, None, :]
                  + v[None, None, :, None] * normal[:, None, None, :])
        rows, cols, _ = self._grid.indices_from_points(points)
        inside = np.all(np.abs(points) <= self._half + 1e-9, axis=-1)
        others = self._counts[rows, cols] - self._masks[targets[:, None, None], rows, cols]
        return ~np.any((others > 0) | ~inside, axis=(1, 2))


def _prism_model(footprint: FloatArray, height: float) -> fcl.BVHModel:
    """BVH of a convex footprint extruded from the floor to ``height``."""
    k = len(footprint)
    vertices = np.vstack([np.column_stack([footprint, np.zeros(k)]),
                          np.column_stack([footprint, np.full(k, height)])])
    faces = []
    for i in range(k):
        j = (i + 1) % k
        faces += [[i, j, k + j], [i, k + j, k + i]]
    faces += [[0, i + 1, i] for i in range(1, k - 1)]
    faces += [[k, k + i, k + i + 1] for i in range(1, k - 1)]
    return _bvh(vertices, np.asarray(faces))


def _bvh(vertices: FloatArray, faces: np.ndarray) -> fcl.BVHModel:
    model = fcl.BVHModel()
    model.beginModel(len(vertices), len(faces))
    model.addSubModel(np.asarray(vertices, dtype=np.float64),
                      np.asarray(faces, dtype=np.int32))
    model.endModel()
    return model


class FclChecker:
    """python-fcl swept-box check against objects (meshes or extruded footprints) and walls."""

    def __init__(self, scene: Scene, config: PlannerConfig) -> None:
        self._config = config
        self._objects = []          # (scene row or -1 for walls, fcl object)
        lows, highs = [], []
        for row, obj in enumerate(scene.objects):
            if obj.mesh is not None:
                vertices = np.asarray(obj.mesh.vertices, dtype=np.float64)
                geometry = _bvh(vertices, np.asarray(obj.mesh.faces))
            elif obj.height > config.push_height:
                vertices = np.column_stack([obj.footprint, np.zeros(len(obj.footprint))])
                vertices = np.vstack([vertices, vertices + [0.0, 0.0, obj.height]])
                geometry = _prism_model(obj.footprint, obj.height)
            else:
                continue
            self._objects.append((row, fcl.CollisionObject(geometry, fcl.Transform())))
            lows.append(vertices.min(axis=0))
            highs.append(vertices.max(axis=0))
        length, width, height = scene.bin.size
        t = _WALL_THICKNESS
        for centre, size in (((0.5 * (length + t), 0.0), (t, width + 2 * t)),
                             ((-0.5 * (length + t), 0.0), (t, width + 2 * t)),
                             ((0.0, 0.5 * (width + t)), (length + 2 * t, t)),
                             ((0.0, -0.5 * (width + t)), (length + 2 * t, t))):
            box = fcl.Box(size[0], size[1], height)
            position = np.array([centre[0], centre[1], 0.5 * height])
            self._objects.append((-1, fcl.CollisionObject(box, fcl.Transform(position))))
            half = np.array([0.5 * size[0], 0.5 * size[1], 0.5 * height])
            lows.append(position - half)
            highs.append(position + half)
        self._rows = np.array([row for row, _ in self._objects], dtype=np.int64)
        self._low = np.array(lows)
        self._high = np.array(highs)

    def collision_free(self, target, starts: FloatArray, ends: FloatArray) -> BoolArray:
        """(m,) True where the swept pusher box meets no object but its target.

        ``target`` is one row for all candidates or an (m,) array of rows.
        """
        targets = np.broadcast_to(np.asarray(target, dtype=np.int64), (len(starts),))
        pusher = self._config.pusher
        z_low = self._config.push_height
        z_high = z_low + pusher.height
        corners = sweep_polygons(starts, ends, pusher.depth, pusher.width)
        low2, high2 = corners.min(axis=1), corners.max(axis=1)
        overlap = (np.all(low2[:, None, :] < self._high[None, :, :2], axis=2)
                   & np.all(high2[:, None, :] > self._low[None, :, :2], axis=2)
                   & (z_low < self._high[None, :, 2]) & (z_high > self._low[None, :, 2])
                   & (self._rows[None, :] != targets[:, None]))
        free = np.ones(len(starts), dtype=bool)
        request = fcl.CollisionRequest()
        for candidate in np.flatnonzero(overlap.any(axis=1)):
            box = self._swept_box(starts[candidate], ends[candidate], z_low)
            for column in np.flatnonzero(overlap[candidate]):
                result = fcl.CollisionResult()
                if fcl.collide(box, self._objects[column][1], request, result):
                    free[candidate] = False
                    break
        return free

    def _swept_box(self, start: FloatArray, end: FloatArray, z_low: float
                   ) -> fcl.CollisionObject:
        pusher = self._config.pusher
        axis = end - start
        length = float(np.hypot(axis[0], axis[1]))
        angle = math.atan2(axis[1], axis[0]) if length > 0.0 else 0.0
        c, s = math.cos(angle), math.sin(angle)
        rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        centre = np.array([0.5 * (start[0] + end[0]), 0.5 * (start[1] + end[1]),
                           z_low + 0.5 * pusher.height])
        box = fcl.Box(length + pusher.depth, pusher.width, pusher.height)
        return fcl.CollisionObject(box, fcl.Transform(rotation, centre))


def make_checker(scene: Scene, config: PlannerConfig, grid: FloorGrid):
    """The checker ``config.collision_backend`` names ('auto': fcl if any object has a mesh)."""
    backend = config.collision_backend
    if backend == 'auto':
        backend = 'fcl' if any(o.mesh is not None for o in scene.objects) else 'image'
    if backend == 'fcl':
        return FclChecker(scene, config)
    return ImageChecker(scene, config, grid)
