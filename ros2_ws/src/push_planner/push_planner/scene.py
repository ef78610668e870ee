"""Scene model of the push planner: objects, bin, pushing tool and planner settings.

Section V of Danielczuk et al. (CASE 2018) plans linear pushes on a bin state made of
objects (centre of mass, footprint on the bin floor, optionally the full mesh), the
bin walls and the closed parallel jaws used as a pusher. This module holds those
quantities as small frozen dataclasses and the ``check_*`` validators every public
entry point of the package uses. No rclpy here.

All lengths are metres, in the bin frame: origin at the centre of the bin floor, z up,
x along the bin length (docs/CONVENTIONS.md).
"""

from dataclasses import dataclass, field
from typing import Any, Optional

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.constants import DEFAULT_BIN_SIZE
from push_core.validation import check_non_negative, check_positive, check_vector

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

#: Footprints with a smaller area (m^2) are degenerate (a point or a segment).
MIN_FOOTPRINT_AREA = 1e-8

#: Collision backends: 'fcl' (full state), 'image' (segmented clouds), 'auto'.
COLLISION_BACKENDS = ('auto', 'fcl', 'image')


def convex_hull_2d(points: ArrayLike) -> FloatArray:
    """Counter-clockwise convex hull of planar points.

    Parameters
    ----------
    points : (k, 2) float
        Points on the bin floor, metres.

    Returns
    -------
    hull : (h, 2) float64
        Hull vertices, counter-clockwise, without repetition of the first vertex.
    """
    array = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    hull = cv2.convexHull(array.astype(np.float32), clockwise=False, returnPoints=True)
    hull = hull.reshape(-1, 2).astype(np.float64)
    # cv2 is counter-clockwise in image coordinates (y down); enforce CCW for y up.
    if polygon_area(hull) < 0.0:
        hull = hull[::-1]
    return np.ascontiguousarray(hull)


def polygon_area(polygon: FloatArray) -> float:
    """Signed area (m^2) of a (k, 2) polygon; positive when counter-clockwise."""
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * float(np.dot(x[:-1], y[1:]) - np.dot(y[:-1], x[1:])
                       + x[-1] * y[0] - y[-1] * x[0])


def simplify_convex(polygon: FloatArray, tolerance: float) -> FloatArray:
    """Fewer vertices of a convex polygon, each dropped vertex within ``tolerance``.

    Douglas-Peucker on the closed polygon (cv2.approxPolyDP): the result is a subset
    of the vertices, so it is convex and lies inside ``polygon``, at most ``tolerance``
    metres from its boundary. Footprints of segmented clouds have 50 to 150 hull
    vertices; the pairwise Minkowski differences of the clearance computation grow
    with their product.
    """
    if tolerance <= 0.0 or len(polygon) <= 4:
        return polygon
    kept = cv2.approxPolyDP(polygon.astype(np.float32).reshape(-1, 1, 2), tolerance, True)
    kept = kept.reshape(-1, 2).astype(np.float64)
    return convex_hull_2d(kept) if len(kept) >= 3 else polygon


def check_footprint(footprint: ArrayLike, name: str = 'footprint') -> FloatArray:
    """Return the counter-clockwise convex hull of a footprint, validated.

    Parameters
    ----------
    footprint : (k, 2) float, k >= 3
        Vertices of the object's footprint on the bin floor, metres. Any order; the
        convex hull is taken (ObjectCluster footprints are convex hulls already).

    Returns
    -------
    hull : (h, 2) float64

    Raises
    ------
    ValueError
        If the shape is wrong, a vertex is not finite, or the area is below
        ``MIN_FOOTPRINT_AREA`` (degenerate footprint).
    """
    array = np.asarray(footprint, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 2 or array.shape[0] < 3:
        raise ValueError(
            f'expected {name} of shape (k, 2) with k >= 3, got shape {array.shape}')
    if not np.all(np.isfinite(array)):
        raise ValueError(f'expected finite {name} vertices, got {array.tolist()}')
    hull = convex_hull_2d(array)
    area = polygon_area(hull) if len(hull) >= 3 else 0.0
    if area < MIN_FOOTPRINT_AREA:
        raise ValueError(
            f'expected {name} with area >= {MIN_FOOTPRINT_AREA} m^2 (non-degenerate), '
            f'got area {area:.3g} m^2')
    return hull


@dataclass(frozen=True, eq=False)
class SceneObject:
    """One object in the bin.

    Attributes
    ----------
    id : int
        Object id (ObjectCluster.id); unique in a scene.
    centroid : (3,) float64
        Centre of mass (ground truth) or mean of the observed points, metres.
    footprint : (k, 2) float64
        Convex polygon of the object projected on the floor, counter-clockwise.
    height : float
        Highest point above the floor, metres.
    mesh : trimesh.Trimesh or None
        Full geometry in the bin frame (ground-truth state); used by the FCL checker.
    pose : (4, 4) or (7,) float64 or None
        Object pose in the bin frame (matrix or [x, y, z, qx, qy, qz, qw]),
        informational: the mesh is already posed.
    points : (n, 3) float64 or None
        Observed points in the bin frame (segmented clouds).
    """

    id: int
    centroid: FloatArray
    footprint: FloatArray
    height: float
    mesh: Any = None
    pose: Optional[FloatArray] = None
    points: Optional[FloatArray] = None

    def __post_init__(self) -> None:
        label = f'object {self.id}'
        object.__setattr__(self, 'id', int(self.id))
        object.__setattr__(
            self, 'centroid', check_vector(self.centroid, 3, f'{label} centroid'))
        object.__setattr__(
            self, 'footprint', check_footprint(self.footprint, f'{label} footprint'))
        object.__setattr__(self, 'height', check_non_negative(self.height, f'{label} height'))
        if self.pose is not None:
            pose = np.asarray(self.pose, dtype=np.float64)
            if pose.shape not in ((4, 4), (7,)) or not np.all(np.isfinite(pose)):
                raise ValueError(f'expected {label} pose as finite (4, 4) or (7,) '
                                 f'[x, y, z, qx, qy, qz, qw], got {pose.shape}')
            object.__setattr__(self, 'pose', pose)
        if self.points is not None:
            points = np.asarray(self.points, dtype=np.float64)
            if points.ndim != 2 or points.shape[1] != 3:
                raise ValueError(f'expected {label} points of shape (n, 3), got {points.shape}')
            object.__setattr__(self, 'points', points)

    @property
    def xy(self) -> FloatArray:
        """(2,) float64 centroid on the bin floor, metres."""
        return self.centroid[:2]


def object_from_mesh(object_id: int, mesh: Any, pose: Optional[ArrayLike] = None
                     ) -> SceneObject:
    """Build a ground-truth SceneObject from a trimesh mesh posed in the bin frame.

    The centroid is the mesh's centre of mass (volume centroid for watertight meshes,
    else the area-weighted centroid), the footprint the convex hull of the vertices
    projected on the floor and the height the largest vertex z.
    """
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    centroid = mesh.center_mass if mesh.is_watertight else mesh.centroid
    return SceneObject(id=object_id, centroid=np.asarray(centroid, dtype=np.float64),
                       footprint=vertices[:, :2], height=float(vertices[:, 2].max()),
                       mesh=mesh, pose=pose)


@dataclass(frozen=True)
class BinGeometry:
    """Inner size of the bin: length along x, width along y, wall height (metres).

    The interior is x in [-L/2, L/2], y in [-W/2, W/2], z in [0, H]; default the
    cell's bin [0.40, 0.30, 0.10] m (docs/CONVENTIONS.md).
    """

    size: tuple = DEFAULT_BIN_SIZE

    def __post_init__(self) -> None:
        size = np.asarray(self.size, dtype=np.float64)
        if size.shape != (3,) or not np.all(np.isfinite(size)) or np.any(size <= 0.0):
            raise ValueError(f'expected bin_size as 3 positive lengths [L, W, H], '
                             f'got {np.asarray(self.size).tolist()}')
        object.__setattr__(self, 'size', tuple(float(s) for s in size))

    @property
    def half_extents(self) -> FloatArray:
        """(2,) float64 half length and half width of the interior, metres."""
        return 0.5 * np.array(self.size[:2])


@dataclass(frozen=True)
class PusherGeometry:
    """The closed YuMi jaws used as a pushing tool: a box (metres).

    Attributes
    ----------
    depth : float
        Extent along the push direction (docs/CONVENTIONS.md: 0.02 m).
    width : float
        Extent across the push direction (0.02 m).
    height : float
        Extent upward from the jaw tips (0.05 m).
    """

    depth: float = 0.02
    width: float = 0.02
    height: float = 0.05

    def __post_init__(self) -> None:
        for name in ('depth', 'width', 'height'):
            object.__setattr__(self, name, check_positive(getattr(self, name),
                                                          f'pusher {name}'))


@dataclass(frozen=True)
class PlannerConfig:
    """Planner settings (Section V), lengths in metres.

    Attributes
    ----------
    push_length : float
        Distance the pusher travels from start to end before clipping to the bin.
    push_height : float
        Height of the jaw tips above the floor during the push; objects lower than
        this are passed over and are not obstacles for the pusher.
    free_space_weight : float
        Weight lambda of the L2 penalty in the free-space objective
        ``J(p) = d_min(p) - lambda * ||p - c_i||`` (dimensionless, >= 0).
    n_directions : int
        Number of uniformly spaced push directions (max_clearance, free_space).
    seed : int
        Seed of the generator used when ``plan_push`` gets no ``rng``.
    resolution : float
        Pixel size of the occupancy image of the image-space collision check.
    free_space_resolution : float
        Pixel size of the free-space images (coarser: the objective is smooth).
    approach_clearance : float
        Gap between the pusher's front face and the target at the start point.
    wall_clearance : float
        Gap kept between the pusher box and the walls: pushes (start and end) are
        clipped to the bin interior shrunk by the box's half extents plus this. Default
        0: the box may reach the wall plane, and yumi_motion's default workspace
        (``CellLayout``) is exactly that bound (the tool centre 10 mm, the jaws' half
        width, inside the walls), so the driver executes every push the planner plans.
        On a cell with a safety margin m, set this to m and the driver's workspace to
        the bin's half size less 0.01 + m (one margin, written in both).
    min_travel : float
        Smallest useful displacement of the target; shorter (clipped) pushes are
        rejected.
    cluster_distance : float
        Largest centroid distance inside one cluster (cluster_diffusion).
    max_cluster_size : int
        Largest cluster (Section V: groups of one to three objects).
    clearance_eps : float
        Floor on the backward clearance in the max_clearance ratio.
    footprint_tolerance : float
        Vertex simplification of footprints for the clearance computation only
        (max_clearance scores); collision checks always use the full footprints.
    random_tries : int
        Candidates drawn by quasi_random before it reports failure.
    collision_backend : str
        'fcl' (python-fcl, meshes or extruded footprints), 'image' (rasterised
        footprints) or 'auto' (fcl when any object has a mesh, else image).
    lookahead_workers : int
        Processes a policy that simulates its candidates may use (sim_lookahead: this
        one and ``lookahead_workers - 1`` helpers); 1 = this process alone. The push
        chosen does not depend on it.
    lookahead_budget : float
        Seconds a lookahead policy may spend predicting its candidates (inf: no
        limit, the studies'; same seed, same push). Candidates not predicted in time
        are left out, and the plan's ``note`` says how many were predicted.
    pusher : PusherGeometry
    """

    push_length: float = 0.10
    push_height: float = 0.015
    free_space_weight: float = 0.2
    n_directions: int = 16
    seed: int = 0
    resolution: float = 0.002
    free_space_resolution: float = 0.004
    approach_clearance: float = 0.005
    wall_clearance: float = 0.0
    min_travel: float = 0.01
    cluster_distance: float = 0.10
    max_cluster_size: int = 3
    clearance_eps: float = 0.001
    footprint_tolerance: float = 0.001
    random_tries: int = 64
    collision_backend: str = 'auto'
    lookahead_workers: int = 1
    lookahead_budget: float = float('inf')
    pusher: PusherGeometry = field(default_factory=PusherGeometry)

    def __post_init__(self) -> None:
        for name in ('push_length', 'resolution', 'free_space_resolution', 'cluster_distance',
                     'clearance_eps'):
            object.__setattr__(self, name, check_positive(getattr(self, name), name))
        for name in ('push_height', 'free_space_weight', 'approach_clearance', 'min_travel',
                     'footprint_tolerance', 'wall_clearance'):
            object.__setattr__(self, name, check_non_negative(getattr(self, name), name))
        budget = float(self.lookahead_budget)
        if not budget > 0.0:   # inf allowed (no limit); NaN, 0 and below refused
            raise ValueError(f'expected lookahead_budget > 0 s (inf: no limit), got '
                             f'{self.lookahead_budget!r}')
        object.__setattr__(self, 'lookahead_budget', budget)
        for name, low in (('n_directions', 1), ('max_cluster_size', 1), ('random_tries', 1),
                          ('lookahead_workers', 1)):
            value = getattr(self, name)
            if int(value) != value or int(value) < low:
                raise ValueError(f'expected integer {name} >= {low}, got {value}')
            object.__setattr__(self, name, int(value))
        object.__setattr__(self, 'seed', int(self.seed))
        if self.collision_backend not in COLLISION_BACKENDS:
            raise ValueError(f'expected collision_backend one of {list(COLLISION_BACKENDS)}, '
                             f'got {self.collision_backend!r}')
        if not isinstance(self.pusher, PusherGeometry):
            raise ValueError(f'expected pusher as PusherGeometry, got {type(self.pusher)}')


@dataclass(frozen=True, eq=False)
class Scene:
    """Objects in a bin, validated together.

    Attributes
    ----------
    objects : tuple of SceneObject
        At least one object; ids unique.
    bin : BinGeometry
    frame_id : str
        Frame of all coordinates (the bin frame).
    bin_tolerance : float
        How far (metres) a footprint may reach past a wall before the scene is
        rejected (segmented footprints are a little noisy at the walls).
    """

    objects: tuple
    bin: BinGeometry = field(default_factory=BinGeometry)
    frame_id: str = 'bin'
    bin_tolerance: float = 0.01

    def __post_init__(self) -> None:
        object.__setattr__(self, 'objects', tuple(self.objects))
        check_scene_objects(self.objects, self.bin, self.bin_tolerance)

    @property
    def ids(self) -> list:
        """Object ids in scene order."""
        return [o.id for o in self.objects]

    @property
    def centroids_xy(self) -> FloatArray:
        """(n, 2) float64 centroids on the floor, metres."""
        return np.array([o.centroid[:2] for o in self.objects], dtype=np.float64)


def check_scene_objects(objects: tuple, bin_geometry: BinGeometry,
                        tolerance: float = 0.01) -> None:
    """Validate a set of objects against each other and the bin.

    Raises
    ------
    ValueError
        If there are no objects, an entry is not a SceneObject, ids repeat, a
        centroid lies outside the bin interior in x or y (or below the floor by more
        than ``tolerance``), or a footprint reaches more than ``tolerance`` past a wall.
    """
    if len(objects) == 0:
        raise ValueError('expected at least one object in the scene, got 0')
    half = bin_geometry.half_extents
    seen = set()
    for obj in objects:
        if not isinstance(obj, SceneObject):
            raise ValueError(f'expected SceneObject entries, got {type(obj).__name__}')
        if obj.id in seen:
            raise ValueError(f'expected unique object ids, got id {obj.id} twice')
        seen.add(obj.id)
        # No upper bound on z: tall objects may stand out of the bin.
        if np.any(np.abs(obj.centroid[:2]) > half) or obj.centroid[2] < -tolerance:
            raise ValueError(
                f'expected object {obj.id} centroid inside the bin interior '
                f'|x| <= {half[0]:.3f}, |y| <= {half[1]:.3f}, z >= 0, got '
                f'{np.round(obj.centroid, 4).tolist()} (object outside the bin)')
        reach = np.abs(obj.footprint).max(axis=0) - half
        if np.any(reach > tolerance):
            raise ValueError(
                f'expected object {obj.id} footprint inside the bin (tolerance '
                f'{tolerance} m), got it {reach.max():.3f} m past a wall '
                '(object outside the bin)')
