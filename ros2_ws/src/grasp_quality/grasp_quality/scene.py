"""The two inputs of grasp evaluation and their conversion to :class:`Body`.

1. Ground truth (simulation, the paper's setting): ``trimesh`` meshes with a pose, a
   mass and a centre of mass (:class:`MeshObject`).
2. Observed clusters (the real cell): the points a camera above the bin sees of each
   object, with the segmentation node's footprint and height (:class:`ObservedObject`),
   plus the points of the rest of the scene.

A camera looking down sees top surfaces only, so an observed object becomes a prism: its
footprint (convex hull of its points on the floor) extruded from the floor (z = 0, the
object rests on it) to its height. Jaws close on the prism's side faces, which are the
footprint edges, i.e. the object's extremal points along the jaw axis in the horizontal
plane; the suction seal is tested on the observed top surface itself through a
:class:`HeightField` of the points with PCA normals. Mass: prism volume times a density
unless given.
"""

from dataclasses import dataclass

from grasp_quality.geometry import Body, planes_from_points
import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.frames import check_transform
from push_core.validation import check_points, check_positive, check_vector
from scipy.spatial import cKDTree, ConvexHull, QhullError
import trimesh

#: Fewest points an observed object needs: PCA normals use 8 neighbours and the footprint
#: hull 3 non-collinear points [ours].
MIN_OBJECT_POINTS = 10
#: Default density of observed objects, kg/m^3 [ours: household goods, cardboard/plastic].
DEFAULT_DENSITY = 300.0


@dataclass(frozen=True, eq=False)
class MeshObject:
    """Ground-truth object.

    Attributes
    ----------
    mesh : trimesh.Trimesh
        Watertight surface in the object frame, metres.
    pose : (4, 4) float64
        Object frame in the bin frame.
    mass : float
        kg, > 0.
    center_of_mass : (3,) float64 or None
        Object frame, metres; None uses the mesh's uniform-density centroid.
    object_id : int or None
        None uses the object's index in the scene.
    """

    mesh: trimesh.Trimesh
    pose: ArrayLike = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0),
                       (0.0, 0.0, 0.0, 1.0))
    mass: float = 0.1
    center_of_mass: ArrayLike | None = None
    object_id: int | None = None


@dataclass(frozen=True, eq=False)
class ObservedObject:
    """Observed cluster, bin frame.

    Attributes
    ----------
    points : (n, 3) float64
        The object's visible points, metres.
    object_id : int
    footprint : (m, 2) float64 or None
        Convex polygon on the floor (None: hull of the points' xy).
    height : float or None
        Top above the floor, m (None: the highest point).
    normals : (n, 3) float64 or None
        Unit normals (None: PCA on neighbours, oriented up).
    mass : float or None
        kg (None: prism volume times the density).
    """

    points: ArrayLike
    object_id: int = 0
    footprint: ArrayLike | None = None
    height: float | None = None
    normals: ArrayLike | None = None
    mass: float | None = None


def estimate_normals(points: ArrayLike, k: int = 8, viewpoint: ArrayLike | None = None
                     ) -> NDArray[np.float64]:
    """Unit normals by PCA of the k nearest neighbours, oriented towards the camera.

    Parameters
    ----------
    points : (n, 3) float64, metres
    k : int
        Neighbours including the point itself (fewer if n < k).
    viewpoint : (3,) float64 or None
        Camera position; None orients every normal up (+z), the bin camera's side.

    Returns
    -------
    (n, 3) float64
    """
    return _pca_normals(check_points(points, min_count=3), k, viewpoint)[0]


def _normals_and_spacing(pts: NDArray) -> tuple[NDArray, float]:
    """Upward PCA normals and the median nearest-neighbour distance of a cluster."""
    normals, dist = _pca_normals(pts, 8, None)
    return normals, float(np.median(dist[:, 1]))


def _pca_normals(pts: NDArray, k: int, viewpoint) -> tuple[NDArray, NDArray]:
    k = min(k, len(pts))
    dist, idx = cKDTree(pts).query(pts, k=k)
    nbrs = pts[idx]
    centred = nbrs - nbrs.mean(axis=1, keepdims=True)
    cov = np.einsum('nki,nkj->nij', centred, centred)
    _, vecs = np.linalg.eigh(cov)
    normals = vecs[:, :, 0]
    to_view = (np.array([0.0, 0.0, 1.0]) if viewpoint is None
               else check_vector(viewpoint, 3, 'viewpoint') - pts)
    flip = np.einsum('ij,ij->i', normals, np.broadcast_to(to_view, pts.shape)) < 0.0
    normals[flip] *= -1.0
    return normals, dist


class HeightField:
    """The observed top surface of one cluster as a ray target.

    The points are binned on an xy grid of pitch ``radius``; a cell's height is its
    highest point and its normal that point's normal. A ray from above meets the
    surface where its height equals the height of the cell it is over; an empty cell
    is a hole. Solved by three fixed-point steps (rays are within 30 deg of vertical).

    Parameters
    ----------
    points, normals : (n, 3) float64
    radius : float
        Cell pitch, metres (at least twice the point spacing, so cells on the surface
        are never empty).
    """

    def __init__(self, points: NDArray, normals: NDArray, radius: float):
        self.points = points
        self.normals = normals
        self.radius = radius
        self.origin = points[:, :2].min(axis=0) - radius
        cells = np.floor((points[:, :2] - self.origin) / radius).astype(np.int64)
        self.shape = tuple(cells.max(axis=0) + 2)
        flat = np.ravel_multi_index(cells.T, self.shape)
        # Highest point per cell: sort by cell, then height, keep each cell's last.
        order = np.lexsort((points[:, 2], flat))
        last = np.r_[flat[order][1:] != flat[order][:-1], True]
        self.top = np.full(int(np.prod(self.shape)), -1, dtype=np.int64)
        self.top[flat[order][last]] = order[last]

    def lookup(self, xy: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """Surface height, normal and validity at (m, 2) positions."""
        cells = np.floor((xy - self.origin) / self.radius).astype(np.int64)
        inside = np.all((cells >= 0) & (cells < self.shape), axis=1)
        flat = np.where(inside, cells[:, 0] * self.shape[1] + cells[:, 1], 0)
        index = np.where(inside, self.top[flat], -1)
        valid = index >= 0
        safe = np.where(valid, index, 0)
        return self.points[safe, 2], self.normals[safe], valid

    def cast(self, origins: NDArray, directions: NDArray
             ) -> tuple[NDArray, NDArray, NDArray]:
        """Ray cast like :func:`grasp_quality.geometry.cast_rays` (rays must go down)."""
        dz = np.minimum(directions[:, 2], -1e-9)
        t = np.zeros(len(origins))
        ok = np.ones(len(origins), dtype=bool)
        for _ in range(3):
            z, normals, ok = self.lookup((origins + t[:, None] * directions)[:, :2])
            t = np.where(ok, (z - origins[:, 2]) / dz, 0.0)
        return np.where(ok, t, np.inf), np.where(ok[:, None], normals, np.nan), ok


def body_from_mesh_object(obj: MeshObject, index: int) -> Body:
    """Validate a ground-truth object and place it in the bin frame.

    Raises
    ------
    ValueError
        Not a watertight mesh, non-finite vertices, mass not > 0, bad pose.
    """
    oid = index if obj.object_id is None else int(obj.object_id)
    mesh = obj.mesh
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) < 4:
        raise ValueError(f'expected a trimesh.Trimesh for object {oid}, got {type(mesh)}')
    check_points(mesh.vertices, f'vertices of object {oid}')
    if not mesh.is_watertight:
        raise ValueError(f'expected a watertight mesh for object {oid} (mass properties '
                         'and the surface need a closed mesh), got one with open edges')
    mass = check_positive(obj.mass, f'mass of object {oid} (kg)')
    pose = check_transform(obj.pose, f'pose of object {oid}')
    com = (mesh.center_mass if obj.center_of_mass is None
           else check_vector(obj.center_of_mass, 3, f'center_of_mass of object {oid}'))
    # A rigid placement keeps the faces: move the vertices, skip trimesh's processing.
    placed = trimesh.Trimesh(np.asarray(mesh.vertices) @ pose[:3, :3].T + pose[:3, 3],
                             np.asarray(mesh.faces), process=False)
    planes, hull_vertices, hull_volume = planes_from_points(placed.vertices)
    convex = bool(abs(abs(mesh.volume) - hull_volume) <= 1e-6 * hull_volume)
    return Body(oid, placed, planes, hull_vertices, mass,
                pose[:3, :3] @ np.asarray(com, float) + pose[:3, 3], convex)


def _footprint_polygon(obj: ObservedObject, pts: NDArray, oid: int) -> NDArray:
    if obj.footprint is not None and len(np.asarray(obj.footprint)) >= 3:
        poly = np.asarray(obj.footprint, dtype=np.float64)[:, :2]
        if not np.all(np.isfinite(poly)):
            raise ValueError(f'expected a finite footprint for object {oid}, got NaN')
    else:
        poly = pts[:, :2]
    try:
        hull = ConvexHull(poly)
    except (QhullError, ValueError):
        raise ValueError(f'expected a footprint of positive area for object {oid}, got '
                         'collinear or coincident points') from None
    return poly[hull.vertices]


def body_from_observed(obj: ObservedObject, density: float = DEFAULT_DENSITY,
                       hole_tolerance: float = 0.002) -> Body:
    """Prism body of an observed cluster with its height-field top surface.

    Raises
    ------
    ValueError
        Fewer than :data:`MIN_OBJECT_POINTS` points, NaNs, a degenerate footprint, a
        height not above the floor, a mass not > 0.
    """
    oid = int(obj.object_id)
    pts = check_points(obj.points, f'points of object {oid}', min_count=MIN_OBJECT_POINTS)
    height = float(pts[:, 2].max()) if obj.height is None else float(obj.height)
    if not np.isfinite(height) or height <= 1e-3:
        raise ValueError(f'expected object {oid} height > 1 mm above the floor, got {height}')
    ring = _footprint_polygon(obj, pts, oid)
    prism = _prism_mesh(ring, height)
    if obj.mass is None:
        mass = check_positive(density, 'density (kg/m^3)') * prism.volume
    else:
        mass = check_positive(obj.mass, f'mass of object {oid} (kg)')
    normals, spacing = _normals_and_spacing(pts)
    if obj.normals is not None:
        normals = check_points(obj.normals, f'normals of object {oid}')
        if normals.shape != pts.shape:
            raise ValueError(f'expected normals of shape {pts.shape}, got {normals.shape}')
    surface = HeightField(pts, normals, max(hole_tolerance, 2.0 * spacing))
    return Body(oid, prism, _prism_planes(ring, height), np.asarray(prism.vertices), mass,
                np.asarray(prism.center_mass), True, surface)


def _prism_mesh(ring: NDArray, height: float) -> trimesh.Trimesh:
    """Closed prism over a counter-clockwise convex ring, outward winding."""
    m = len(ring)
    vertices = np.vstack([np.column_stack([ring, np.zeros(m)]),
                          np.column_stack([ring, np.full(m, height)])])
    i = np.arange(m)
    j = (i + 1) % m
    fan = np.arange(1, m - 1)
    faces = np.vstack([np.column_stack([np.zeros(m - 2, int), fan + 1, fan]),
                       np.column_stack([np.full(m - 2, m), m + fan, m + fan + 1]),
                       np.column_stack([i, j, m + j]), np.column_stack([i, m + j, m + i])])
    return trimesh.Trimesh(vertices, faces, process=False)


def _prism_planes(ring: NDArray, height: float) -> NDArray:
    """(m + 2, 4) half-spaces of a prism over a counter-clockwise convex ring."""
    edges = np.roll(ring, -1, axis=0) - ring
    normals = np.column_stack([edges[:, 1], -edges[:, 0], np.zeros(len(ring))])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = np.einsum('ij,ij->i', normals[:, :2], ring)
    sides = np.column_stack([normals, offsets])
    return np.vstack([sides, [[0.0, 0.0, 1.0, height], [0.0, 0.0, -1.0, 0.0]]])
