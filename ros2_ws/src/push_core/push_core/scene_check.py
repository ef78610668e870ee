"""One validation of a segmented scene for every node that takes one (no rclpy).

A ``SegmentedScene`` reaches ``planner_node`` and ``grasp_quality_node`` from the
segmentation node or straight from a client. Both nodes turn it into a
:class:`SceneData` (plain arrays, in their ``conversions.py``) and call
:func:`check_scene` before any core computation, so the two refuse the same scenes with
the same messages, and no malformed value reaches OpenCV, qhull or FCL (issue 13).

Checks, in this order, each raising ``ValueError('expected ... got ...')``:

1. limits: object count <= ``max_objects``, points <= ``max_points`` (all objects),
   footprint vertices <= ``max_footprint_vertices`` per object;
2. per object: finite centroid and height, height >= 0; footprint of at least 3
   finite vertices, at least 3 distinct, not self-intersecting, area >=
   :data:`MIN_FOOTPRINT_AREA`; the centroid's xy inside the footprint's convex hull,
   :data:`CENTROID_TOLERANCE` allowed (the centroid is the mean of points whose
   projections span the hull, so it is inside up to float32 rounding);
3. against each other and the bin: unique ids; centroid xy inside the bin interior
   and z >= -``bin_tolerance``; footprint at most ``bin_tolerance`` past a wall;
   decoded points (where a node decodes them) finite and at most ``bin_tolerance``
   past a wall;
4. decoded points on their own object: within :data:`POINTS_TOLERANCE` of the
   footprint's bounding box in x and y, and of ``[-bin_tolerance, height]`` in z
   (segmentation's footprint is the hull of the points and its height their top; a
   height of 0 means "the highest point" and bounds nothing).

The messages of 2 and 3 are those ``push_planner.scene`` has always given (its tests
and users match them). :func:`check_scene_age` is the freshness rule of a latest scene.
"""

from dataclasses import dataclass
import math
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Footprints with a smaller area (m^2) are degenerate (a point or a segment); the
#: same value as ``push_planner.scene.MIN_FOOTPRINT_AREA``.
MIN_FOOTPRINT_AREA = 1e-8
#: How far (m) a centroid may lie outside its own footprint's convex hull.
CENTROID_TOLERANCE = 0.002
#: How far (m) a decoded point may lie outside its object's footprint bounding box
#: or above its height (segmentation sends both exactly; a client's hand-made or
#: ground-truth footprint may be a few millimetres off the points).
POINTS_TOLERANCE = 0.01
#: How far (s) a latest scene's stamp may lie ahead of the node's clock (clock skew
#: between the camera's computer and this one) and still count as age 0.
MAX_CLOCK_SKEW = 0.5
#: Vertices of a non-convex footprint checked for self-intersection pairwise (O(k^2));
#: convex rings (what segmentation sends) are checked in O(k) whatever their size.
MAX_NONCONVEX_VERTICES = 512


@dataclass(frozen=True)
class SceneLimits:
    """Per-request bounds on the work a scene can cause.

    Attributes
    ----------
    max_objects : int
        Objects per scene (node parameter ``max_objects``).
    max_points : int
        Points of all objects together (``max_points``), counted from the clusters'
        PointCloud2 width x height, before decoding.
    max_footprint_vertices : int
        Vertices per footprint (segmentation hulls have 10 to 200; the planner's exact
        clearances cost (k_i + k_j)^2 per pair: two 10,000-vertex rings took 12.5 s and
        3.2 GB in max_clearance_paper).
    bin_tolerance : float
        Metres a footprint (or a decoded point) may reach past a wall, and a centroid
        below the floor (segmented footprints are a little noisy at the walls).
    """

    max_objects: int = 50
    max_points: int = 1_000_000
    max_footprint_vertices: int = 1000
    bin_tolerance: float = 0.01


@dataclass(frozen=True, eq=False)
class ObjectData:
    """One ObjectCluster as arrays (bin frame, metres).

    Attributes
    ----------
    id : int
    centroid : (3,) float64
    footprint : (k, 2) float64
        Ring of the footprint polygon, any orientation, not repeating the first vertex
        (a repeated closing vertex is accepted).
    height : float
    num_points : int
        Points the cluster carries (its cloud's width x height).
    points : (n, 3) float64 or None
        The decoded valid points, when the node decodes them (grasp_quality does, the
        planner does not).
    """

    id: int
    centroid: NDArray[np.float64]
    footprint: NDArray[np.float64]
    height: float
    num_points: int = 0
    points: Optional[NDArray[np.float64]] = None


@dataclass(frozen=True, eq=False)
class SceneData:
    """A SegmentedScene as arrays: ``objects`` in message order, ``frame_id``, stamp."""

    objects: tuple
    frame_id: str = 'bin'
    stamp_ns: int = 0


def check_scene(scene: SceneData, bin_size: ArrayLike,
                limits: SceneLimits = SceneLimits()) -> None:
    """Refuse a scene a node must not compute on; see the module docstring.

    Parameters
    ----------
    scene : SceneData
        At least one object (an empty scene is each node's own business).
    bin_size : (3,) float, [L, W, H] metres
    limits : SceneLimits

    Raises
    ------
    ValueError
        Naming the first problem found and the object it belongs to.
    """
    objects = tuple(scene.objects)
    check_limits(objects, limits)
    half = 0.5 * np.asarray(bin_size, dtype=np.float64)[:2]
    seen = set()
    for obj in objects:
        hull = check_object(obj)
        if obj.id in seen:
            raise ValueError(f'expected unique object ids, got id {obj.id} twice')
        seen.add(obj.id)
        check_inside_bin(obj, half, limits.bin_tolerance)
        check_centroid_in_footprint(obj, hull)
        check_points_on_object(obj, limits.bin_tolerance)


def check_limits(objects: Sequence[ObjectData], limits: SceneLimits) -> None:
    """Raise ValueError when the scene asks for more work than ``limits`` allow."""
    if len(objects) > limits.max_objects:
        raise ValueError(f'expected at most max_objects = {limits.max_objects} objects in '
                         f'the scene, got {len(objects)}')
    total = sum(int(o.num_points) for o in objects)
    if total > limits.max_points:
        raise ValueError(f'expected at most max_points = {limits.max_points} points in all '
                         f'objects together, got {total}')
    for obj in objects:
        count = len(obj.footprint)
        if count > limits.max_footprint_vertices:
            raise ValueError(f'expected object {obj.id} footprint of at most '
                             f'{limits.max_footprint_vertices} vertices, got {count}')


def check_object(obj: ObjectData) -> NDArray[np.float64]:
    """Finite centroid and height >= 0, a valid footprint; returns the footprint's hull."""
    label = f'object {obj.id}'
    centroid = np.asarray(obj.centroid, dtype=np.float64)
    if centroid.shape != (3,) or not np.all(np.isfinite(centroid)):
        raise ValueError(f'expected finite {label} centroid, got {centroid.tolist()}')
    height = float(obj.height)
    if not math.isfinite(height) or height < 0.0:
        raise ValueError(f'expected finite {label} height >= 0, got {obj.height!r}')
    return check_footprint_ring(obj.footprint, f'{label} footprint')


def check_centroid_in_footprint(obj: ObjectData, hull: NDArray) -> None:
    """The centroid's xy within :data:`CENTROID_TOLERANCE` of the footprint's hull."""
    centroid = np.asarray(obj.centroid, dtype=np.float64)
    distance = distance_outside_convex(hull, centroid[:2])
    if distance > CENTROID_TOLERANCE:
        raise ValueError(
            f'expected object {obj.id} centroid inside its own footprint (tolerance '
            f'{CENTROID_TOLERANCE} m), got it {distance:.4f} m outside '
            f'(centroid {np.round(centroid, 4).tolist()})')


def check_inside_bin(obj: ObjectData, half: NDArray, tolerance: float) -> None:
    """Centroid inside the interior; footprint and points within ``tolerance`` of it."""
    centroid = np.asarray(obj.centroid, dtype=np.float64)
    # No upper bound on z: tall objects may stand out of the bin.
    if np.any(np.abs(centroid[:2]) > half) or centroid[2] < -tolerance:
        raise ValueError(
            f'expected object {obj.id} centroid inside the bin interior '
            f'|x| <= {half[0]:.3f}, |y| <= {half[1]:.3f}, z >= 0, got '
            f'{np.round(centroid, 4).tolist()} (object outside the bin)')
    reach = np.abs(np.asarray(obj.footprint, dtype=np.float64)).max(axis=0) - half
    if np.any(reach > tolerance):
        raise ValueError(
            f'expected object {obj.id} footprint inside the bin (tolerance '
            f'{tolerance} m), got it {reach.max():.3f} m past a wall '
            '(object outside the bin)')
    if obj.points is not None and len(obj.points):
        points = np.asarray(obj.points)
        if not np.all(np.isfinite(points)):
            raise ValueError(f'expected finite points of object {obj.id}, got NaN/inf')
        reach = np.abs(points[:, :2]).max(axis=0) - half
        if np.any(reach > tolerance):
            raise ValueError(
                f'expected object {obj.id} points inside the bin (tolerance {tolerance} '
                f'm), got one {reach.max():.3f} m past a wall (object outside the bin)')


def check_points_on_object(obj: ObjectData, floor_tolerance: float) -> None:
    """Decoded points (if any) within :data:`POINTS_TOLERANCE` of the footprint's
    bounding box and below the height, none more than ``floor_tolerance`` below the
    floor: a cluster's points and its outline describe the same object (grasps are
    labelled with the object whose points they were planned on)."""
    if obj.points is None or not len(obj.points):
        return
    points = np.asarray(obj.points)
    ring = np.asarray(obj.footprint, dtype=np.float64)
    x, y, z = points[:, 0], points[:, 1], points[:, 2]  # 1-D reductions: fast
    outside = max(ring[:, 0].min() - x.min(), ring[:, 1].min() - y.min(),
                  x.max() - ring[:, 0].max(), y.max() - ring[:, 1].max())
    if outside > POINTS_TOLERANCE:
        raise ValueError(
            f'expected object {obj.id} points within its footprint (tolerance '
            f'{POINTS_TOLERANCE} m), got one {outside:.3f} m outside the bounding box of '
            'its footprint (points and footprint of different objects?)')
    top, bottom = float(z.max()), float(z.min())
    height = float(obj.height)
    if height > 0.0 and top > height + POINTS_TOLERANCE:
        raise ValueError(
            f'expected object {obj.id} points at most its height {height:.3f} m '
            f'(tolerance {POINTS_TOLERANCE} m), got one at z = {top:.3f} m')
    if bottom < -floor_tolerance:
        raise ValueError(
            f'expected object {obj.id} points above the floor (tolerance '
            f'{floor_tolerance} m), got one at z = {bottom:.3f} m')


def check_footprint_ring(footprint: ArrayLike, name: str = 'footprint'
                         ) -> NDArray[np.float64]:
    """Validate a footprint ring and return its convex hull (counter-clockwise).

    Raises
    ------
    ValueError
        Wrong shape or fewer than 3 vertices, non-finite vertices, fewer than 3
        distinct vertices, a self-intersecting ring, or a hull area below
        :data:`MIN_FOOTPRINT_AREA`.
    """
    ring = np.asarray(footprint, dtype=np.float64)
    if ring.ndim != 2 or ring.shape[1] != 2 or ring.shape[0] < 3:
        raise ValueError(f'expected {name} of shape (k, 2) with k >= 3, got shape '
                         f'{ring.shape}')
    if not np.all(np.isfinite(ring)):
        raise ValueError(f'expected finite {name} vertices, got '
                         f'{int(np.sum(~np.isfinite(ring)))} NaN/inf coordinates')
    ring = _drop_repeats(ring)
    if len(np.unique(ring, axis=0)) < 3:
        raise ValueError(f'expected {name} with at least 3 distinct vertices, got '
                         f'{len(np.unique(ring, axis=0))}')
    convex = is_convex_ring(ring)
    hull = _ccw(ring) if convex else convex_hull(ring)
    area = polygon_area(hull) if len(hull) >= 3 else 0.0
    if area < MIN_FOOTPRINT_AREA:
        raise ValueError(f'expected {name} with area >= {MIN_FOOTPRINT_AREA} m^2 '
                         f'(non-degenerate), got area {area:.3g} m^2')
    if not convex:
        if len(ring) > MAX_NONCONVEX_VERTICES:
            raise ValueError(f'expected a convex {name} or a non-convex one of at most '
                             f'{MAX_NONCONVEX_VERTICES} vertices, got a non-convex ring '
                             f'of {len(ring)}')
        crossing = first_self_intersection(ring)
        if crossing is not None:
            raise ValueError(f'expected a simple {name} polygon, got a self-intersecting '
                             f'ring (edges {crossing[0]} and {crossing[1]} cross)')
    return hull


def _ccw(ring: NDArray) -> NDArray:
    return ring if polygon_area(ring) > 0.0 else ring[::-1].copy()


def _drop_repeats(ring: NDArray) -> NDArray:
    """The ring without consecutive duplicate vertices (nor a closing duplicate)."""
    keep = np.any(ring != np.roll(ring, 1, axis=0), axis=1)
    if not keep.any():
        return ring[:1]
    return ring[keep]


def _cross(o: NDArray, a: NDArray, b: NDArray) -> NDArray:
    return ((a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1])
            - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0]))


def is_convex_ring(ring: NDArray) -> bool:
    """True when the ring (no repeated vertices) is a simple convex polygon.

    All turns to one side (collinear vertices allowed, a reversal not) and a total
    turning of exactly one revolution: a star polygon turns one way too, but twice.
    """
    prev, nxt = np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0)
    turns = _cross(prev, ring, nxt)
    e_in, e_out = ring - prev, nxt - ring
    dots = np.einsum('ij,ij->i', e_in, e_out)
    scale = np.abs(turns).max() if len(turns) else 0.0
    straight = np.abs(turns) <= 1e-12 * max(scale, 1e-300)
    if np.any(straight & (dots < 0.0)):
        return False
    bent = turns[~straight]
    if len(bent) < 3 or not (np.all(bent > 0) or np.all(bent < 0)):
        return False
    angles = np.arctan2(turns, dots)
    return bool(abs(abs(angles.sum()) - 2.0 * np.pi) < 1e-6)


def first_self_intersection(ring: NDArray) -> Optional[tuple]:
    """Indices ``(i, j)`` of two edges of the closed ring that touch or cross, or None.

    Edge i runs from vertex i to vertex i + 1 (mod k); edges sharing a vertex only
    count when they overlap (the ring doubles back). O(k^2) memory and time.
    """
    k = len(ring)
    a, b = ring, np.roll(ring, -1, axis=0)
    i, j = np.triu_indices(k, 1)
    adjacent = (j == i + 1) | ((i == 0) & (j == k - 1))
    p1, p2, q1, q2 = a[i], b[i], a[j], b[j]
    d1, d2 = _cross(q1, q2, p1), _cross(q1, q2, p2)
    d3, d4 = _cross(p1, p2, q1), _cross(p1, p2, q2)
    proper = (d1 * d2 < 0) & (d3 * d4 < 0)

    def on_segment(o, s, e, d):
        inside = ((np.minimum(s[:, 0], e[:, 0]) <= o[:, 0]) & (o[:, 0] <= np.maximum(
            s[:, 0], e[:, 0])) & (np.minimum(s[:, 1], e[:, 1]) <= o[:, 1])
            & (o[:, 1] <= np.maximum(s[:, 1], e[:, 1])))
        return (d == 0) & inside

    touch = (on_segment(p1, q1, q2, d1) | on_segment(p2, q1, q2, d2)
             | on_segment(q1, p1, p2, d3) | on_segment(q2, p1, p2, d4))
    # Adjacent edges share one vertex: they intersect improperly only when collinear
    # and pointing back over each other.
    u, v = p2 - p1, q2 - q1
    back = (np.abs(_cross(np.zeros_like(u), u, v)) == 0) & (np.einsum('ij,ij->i', u, v) < 0)
    hit = np.where(adjacent, back, proper | touch)
    if not hit.any():
        return None
    first = int(np.argmax(hit))
    return int(i[first]), int(j[first])


def convex_hull(points: NDArray) -> NDArray[np.float64]:
    """Counter-clockwise convex hull (k, 2) of planar points (Andrew's monotone chain)."""
    pts = np.unique(np.asarray(points, dtype=np.float64), axis=0)  # sorted by x, then y
    if len(pts) < 3:
        return pts

    def chain(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], p) <= 0.0:
                out.pop()
            out.append(p)
        return out[:-1]

    hull = chain(pts) + chain(pts[::-1])
    return np.array(hull, dtype=np.float64)


def polygon_area(polygon: NDArray) -> float:
    """Signed area (m^2) of a (k, 2) polygon; positive when counter-clockwise."""
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def distance_outside_convex(hull: NDArray, point: NDArray) -> float:
    """Distance (m) of ``point`` (2,) outside a counter-clockwise convex polygon; 0 inside."""
    a, b = hull, np.roll(hull, -1, axis=0)
    edge = b - a
    length = np.linalg.norm(edge, axis=1)
    outside = -_cross(a, b, np.broadcast_to(point, a.shape)) / np.maximum(length, 1e-300)
    if np.all(outside <= 0.0):
        return 0.0
    t = np.clip(np.einsum('ij,ij->i', point - a, edge) / np.maximum(length ** 2, 1e-300),
                0.0, 1.0)
    nearest = a + t[:, None] * edge
    return float(np.linalg.norm(nearest - point, axis=1).min())


def cloud_stamp_problem(stamp_ns: int, now_ns: int) -> str:
    """Why a cloud stamped ``stamp_ns`` cannot be segmented at ``now_ns`` (the node's
    clock), or ''. A zero stamp has no age; one more than :data:`MAX_CLOCK_SKEW` ahead
    would pass every later age check (a frame taken during a motion could count as one
    after it)."""
    if int(stamp_ns) == 0:
        return 'cloud stamped 0 (its age is unknown; the camera driver stamps each frame)'
    ahead = (int(stamp_ns) - int(now_ns)) * 1e-9
    if ahead > MAX_CLOCK_SKEW:
        return (f'cloud stamped {ahead:.3f} s in the future (more than {MAX_CLOCK_SKEW} s: '
                'clocks of the camera and this node disagree?)')
    return ''


def check_scene_age(stamp_ns: int, now_ns: int, max_age: float) -> float:
    """Age (s) of a latest scene, refused when it cannot be used.

    Age = ``now_ns`` (the node's clock) - ``stamp_ns`` (the scene's header stamp, which
    is the stamp of the cloud it was computed from). A stamp up to
    :data:`MAX_CLOCK_SKEW` ahead of the clock counts as age 0.

    Raises
    ------
    ValueError
        A zero stamp (age unknown), a stamp more than ``MAX_CLOCK_SKEW`` in the future,
        or an age above ``max_age``.
    """
    if int(stamp_ns) == 0:
        raise ValueError('expected a stamped latest scene, got header.stamp 0 (its age is '
                         'unknown); send the scene in the request or stamp it with the '
                         "cloud's stamp")
    age = (int(now_ns) - int(stamp_ns)) * 1e-9
    if age < -MAX_CLOCK_SKEW:
        raise ValueError(f'expected a latest scene stamped no later than now, got one '
                         f'stamped {-age:.3f} s in the future (clocks of the camera and '
                         'this node disagree?)')
    if age > max_age:
        raise ValueError(f'expected a latest scene at most max_scene_age = {max_age:g} s '
                         f'old, got one {age:.3f} s old (no new /perception/objects '
                         'since); send the scene in the request or restore perception')
    return max(age, 0.0)
