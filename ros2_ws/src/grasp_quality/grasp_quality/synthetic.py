"""Synthetic scenes for tests, benchmarks and the simulator: heaps and what a camera sees.

:func:`observe_mesh_scene` renders the points a depth camera straight above the bin
would return (orthographic rays on a regular grid, first hit per ray), splits them by
object and fills in footprint and centroid as the segmentation node does, so one scene
can be evaluated from its meshes and from its observation.
"""

from grasp_quality.geometry import cast_rays_convex, planes_from_mesh
from grasp_quality.scene import MeshObject, ObservedObject
import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.constants import DEFAULT_BIN_SIZE
from push_core.validation import check_bin_size
from scipy.spatial import ConvexHull
import trimesh


def observe_mesh_scene(objects: list, bin_size: ArrayLike = DEFAULT_BIN_SIZE,
                       spacing: float = 0.002) -> tuple[list, NDArray[np.float64]]:
    """Top-down view of a mesh scene.

    Parameters
    ----------
    objects : list of MeshObject or (mesh, pose[, mass[, com]])
        Convex meshes (rays are cast on their hulls).
    spacing : float
        Grid pitch of the camera rays, metres.

    Returns
    -------
    observed : list of ObservedObject
        One per object that has at least 3 visible points (its mass is copied).
    rest : (k, 3) float64
        Always empty here (no clutter outside the objects).
    """
    size = check_bin_size(bin_size)
    items = [o if isinstance(o, MeshObject) else MeshObject(*o) for o in objects]
    xs = np.arange(-size[0] / 2 + spacing / 2, size[0] / 2, spacing)
    ys = np.arange(-size[1] / 2 + spacing / 2, size[1] / 2, spacing)
    gx, gy = np.meshgrid(xs, ys, indexing='ij')
    origins = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, 1.0)])
    down = np.broadcast_to([0.0, 0.0, -1.0], origins.shape)
    best_t = np.full(len(origins), np.inf)
    owner = np.full(len(origins), -1)
    for index, item in enumerate(items):
        mesh = item.mesh.copy()
        mesh.apply_transform(np.asarray(item.pose, float))
        planes, verts = planes_from_mesh(mesh)
        lo, hi = verts.min(axis=0), verts.max(axis=0)
        near = np.flatnonzero((origins[:, 0] >= lo[0]) & (origins[:, 0] <= hi[0])
                              & (origins[:, 1] >= lo[1]) & (origins[:, 1] <= hi[1]))
        t, _, hit = cast_rays_convex(planes, origins[near], down[near])
        closer = hit & (t < best_t[near])
        best_t[near[closer]] = t[closer]
        owner[near[closer]] = index
    points = origins + np.where(owner >= 0, best_t, 0.0)[:, None] * down
    observed = []
    for index, item in enumerate(items):
        pts = points[owner == index]
        if len(pts) < 3:
            continue
        oid = index if item.object_id is None else int(item.object_id)
        ring = pts[ConvexHull(pts[:, :2]).vertices, :2]
        observed.append(ObservedObject(pts, oid, footprint=ring,
                                       height=float(pts[:, 2].max()), mass=item.mass))
    return observed, np.zeros((0, 3))


def box_object(size, position, mass: float = 0.05, object_id: int | None = None
               ) -> MeshObject:
    """A box of ``size`` (scalar or (3,), metres) centred at ``position`` (bin frame)."""
    size = (float(size),) * 3 if np.isscalar(size) else tuple(float(s) for s in size)
    return MeshObject(trimesh.creation.box(size),
                      trimesh.transformations.translation_matrix(position), mass, None,
                      object_id)


def random_heap(rng: np.random.Generator, count: int = 10,
                bin_size: ArrayLike = DEFAULT_BIN_SIZE, margin: float = 0.005,
                max_tries: int = 2000) -> list[MeshObject]:
    """``count`` convex objects resting on the floor without overlap.

    Boxes (20 to 60 mm sides), cylinders (radius 10 to 30 mm) and convex blobs (hull of
    20 points in a 20 to 50 mm ellipsoid), random yaw, density 300 kg/m^3, placed by
    rejection sampling of non-overlapping footprint discs.
    """
    size = check_bin_size(bin_size)
    placed, discs = [], []
    for _ in range(max_tries):
        if len(placed) == count:
            break
        mesh = _random_shape(rng)
        radius = float(np.linalg.norm(mesh.bounding_box.extents[:2])) / 2
        room = size[:2] / 2 - radius - margin
        if np.any(room <= 0):
            continue
        xy = rng.uniform(-room, room)
        if any(np.linalg.norm(xy - c) < radius + r + margin for c, r in discs):
            continue
        yaw = trimesh.transformations.rotation_matrix(rng.uniform(0, 2 * np.pi), [0, 0, 1])
        pose = trimesh.transformations.translation_matrix(
            [xy[0], xy[1], -mesh.bounds[0, 2]]) @ yaw
        placed.append(MeshObject(mesh, pose, 300.0 * mesh.volume, None, len(placed)))
        discs.append((xy, radius))
    return placed


def _random_shape(rng: np.random.Generator) -> trimesh.Trimesh:
    kind = rng.integers(3)
    if kind == 0:
        return trimesh.creation.box(rng.uniform(0.02, 0.06, 3))
    if kind == 1:
        return trimesh.creation.cylinder(rng.uniform(0.01, 0.03), rng.uniform(0.02, 0.06),
                                         sections=24)
    pts = rng.normal(size=(20, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    return trimesh.convex.convex_hull(pts * rng.uniform(0.01, 0.025, 3))


def height_grid(height, half: float = 0.015, spacing: float = 0.001) -> NDArray[np.float64]:
    """(n, 3) points of the surface z = ``height(x, y)`` on a square grid of half-size
    ``half`` and pitch ``spacing`` (metres), centred on the origin."""
    x = np.arange(-half, half + 1e-9, spacing)
    xx, yy = np.meshgrid(x, x)
    return np.column_stack([xx.ravel(), yy.ravel(), height(xx.ravel(), yy.ravel())])


def lying_cylinder_top(radius: float):
    """``height(x, y)`` of the top of a cylinder of ``radius`` lying on the floor along y."""
    return lambda x, y: radius + np.sqrt(np.maximum(radius ** 2 - x ** 2, 0.0))
