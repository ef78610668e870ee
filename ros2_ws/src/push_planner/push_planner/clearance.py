"""Translational clearance of a footprint among the other footprints and the walls.

Section V's maximum-clearance policy moves each object's footprint forward and
backward along a push direction until it hits another object or a wall. For convex
footprints this is exact and needs no image: the translations ``t`` for which
``A + t`` meets ``B`` form the Minkowski difference ``B - A`` (the convex hull of all
vertex differences), so the clearance along ``d`` is where the ray ``s d, s >= 0``
enters that polygon (``translation_clearance``, the reference). ``clearance_table``
computes the same for all objects at once with the separating-axis theorem, on the
pairs whose discs' bounds say they can be the nearest along some direction.

The same clearances give the project's own policy ``finger_clearance``: grasps are
lost when a neighbour or a wall is closer to an object than the gripper needs
(parallel-jaw fingers, about 10 mm pads, must fit beside the object; a suction cup
and its arm must not touch a neighbour). With ``gap_j`` the distance from footprint
j to the nearest other footprint or wall (:func:`footprint_gaps`) and ``c`` the
clearance a gripper needs (FINGER_CLEARANCE, 20 mm, one finger diameter), a push of
object i along d scores (:func:`clearance_scores`)

    score(i, d) = sum_j min(gap_j after, c) - sum_j min(gap_j before, c),

where "after" moves footprint i by the distance it can travel along d before it would
touch anything (:func:`clearance_table`), capped by the push length. Each candidate
push is shortened so that the object stops 2 mm short of contact instead of being
driven into a neighbour (:func:`clearance_candidates`; unlike boundary shear, whose
fixed-length push along the boundary often shoves the pair into a third object or a
wall). All objects and ``n_directions`` directions are candidates; the best
collision-free one wins (ties: larger travel, then candidate order). The capped sum
rewards freeing a crowded object and ignores space that no gripper needs, so the
policy does not spread objects that are already graspable.
"""

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from push_planner.candidates import (candidate_pushes, first_collision_free,
                                     plan_from_candidate, PlanContext, PlanFailure, PlanResult,
                                     unit_directions)
from push_planner.grouping import (box_gap as _box_gap, box_gaps, boxes as _boxes,
                                   footprint_distances)
from push_planner.scene import convex_hull_2d, FloatArray
import shapely

#: Clearance a gripper needs beside an object, metres (one YuMi finger diameter).
FINGER_CLEARANCE = 0.02

#: Penetration (metres) below which two polygons are taken as touching, not overlapping.
_TOUCH = 1e-9

#: Metres added to a cap or horizon before a pair is skipped by its bounding boxes'
#: distance: a polygon distance may come out a few ulps below the boxes' one.
_BOX_MARGIN = 1e-9

#: Largest (pairs x axes x directions) block clearance_table builds at once.
_MAX_ELEMENTS = 400_000

#: Metres clearance_table's bounding discs are grown (circumscribed) and shrunk
#: (inscribed) by, so its bounds hold through rounding and SAT's touching tolerance.
_DISC_MARGIN = 1e-6

#: Pairs whose disc bounds clearance_table computes at once.
_BOUND_CHUNK = 20_000


def ray_entry(polygon: FloatArray, directions: FloatArray) -> FloatArray:
    """Distance along each ray from the origin until it enters a convex polygon.

    Parameters
    ----------
    polygon : (k, 2) float64
        Counter-clockwise convex polygon.
    directions : (m, 2) float64
        Unit ray directions.

    Returns
    -------
    entry : (m,) float64
        Smallest ``s >= 0`` with ``s d`` in the polygon's interior reach, ``inf`` when
        the ray misses; 0 when the origin is inside, or on the boundary with the ray
        pointing inwards. A ray leaving a polygon whose boundary touches the origin
        is a miss (touching objects separate freely).
    """
    edges = np.concatenate([polygon[1:], polygon[:1]]) - polygon
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = np.einsum('ij,ij->i', normals, polygon)               # n . x <= b
    rates = normals @ directions.T                                   # (k, m)
    with np.errstate(divide='ignore', invalid='ignore'):
        ratio = offsets[:, None] / rates
    low = np.where(rates < 0.0, ratio, -np.inf).max(axis=0)
    high = np.where(rates > 0.0, ratio, np.inf).min(axis=0)
    # A ray parallel to an edge it lies on (or outside) slides along it: no penetration.
    parallel_out = ((np.abs(rates) <= 1e-12) & (offsets[:, None] <= _TOUCH)).any(axis=0)
    low = np.maximum(low, 0.0)
    hit = (high > low + _TOUCH) & ~parallel_out
    return np.where(hit, low, np.inf)


def wall_clearance(footprint: FloatArray, half_extents: FloatArray,
                   directions: FloatArray) -> FloatArray:
    """Distance a footprint can translate along each direction before it hits a wall.

    Parameters
    ----------
    footprint : (k, 2) float64, metres
    half_extents : (2,) float64
        Half length and width of the bin interior, metres.
    directions : (m, 2) float64, unit

    Returns
    -------
    clearance : (m,) float64, metres, >= 0
    """
    high = half_extents - footprint.max(axis=0)     # room towards +x, +y
    low = -half_extents - footprint.min(axis=0)     # room towards -x, -y (negative)
    with np.errstate(divide='ignore', invalid='ignore'):
        limits = np.where(directions > 0.0, high / directions,
                          np.where(directions < 0.0, low / directions, np.inf))
    return np.maximum(limits.min(axis=1), 0.0)


def translation_clearance(footprints: list, index: int, half_extents: FloatArray,
                          directions: FloatArray) -> FloatArray:
    """Distance footprint ``index`` can translate along each direction (Section V).

    Parameters
    ----------
    footprints : list of (k_i, 2) float64
        Convex footprints of all objects, metres.
    index : int
        The moving object.
    half_extents : (2,) float64
        Half size of the bin interior, metres.
    directions : (m, 2) float64, unit

    Returns
    -------
    clearance : (m,) float64, metres
        Until the first contact with another footprint or a wall. An object that
        already overlaps another (segmentation noise) has clearance 0 towards it.

    See Also
    --------
    clearance_table : all objects at once.
    """
    moving = footprints[index]
    clearance = wall_clearance(moving, half_extents, directions)
    for other_index, other in enumerate(footprints):
        if other_index != index:
            clearance = np.minimum(clearance, _pair_entry(moving, other, directions))
    return clearance


def clearance_table(footprints: list, half_extents: FloatArray,
                    directions: FloatArray, horizon: float = np.inf,
                    every_pair: bool = False) -> FloatArray:
    """Translational clearance of every footprint along every direction, up to
    ``horizon``.

    Same result as :func:`translation_clearance` for every object, without building
    hulls: by the separating-axis theorem, footprint A translated by ``s d`` overlaps
    B exactly when their projections overlap on every edge normal of A and B, and each
    axis bounds ``s`` to an interval. Pairs, axes and directions are padded array
    operations (in chunks of pairs to bound memory); the clearance of j against i
    along d is that of i along -d. Only pairs that can be a footprint's first contact
    along some direction are run (:func:`_pairs_that_can_bind`, bounds from
    circumscribed and inscribed discs), their projections from each axis's support
    vertices (:func:`_extents`) where both rings are strictly convex: the same table,
    to the bit, as ``every_pair`` (every pair, every vertex projected: the reference
    of its tests and benchmark).

    Parameters
    ----------
    footprints : list of n (k_i, 2) float64, metres, convex counter-clockwise
    half_extents : (2,) float64
    directions : (m, 2) float64, unit
    horizon : float, metres
        Clearances are reported as ``min(clearance, horizon)``: a pair whose bounding
        boxes lie ``horizon`` or more apart cannot meet before it, and is skipped
        (what keeps a crowded scene of fine hulls cheap when only a push's reach
        matters).
    every_pair : bool
        The direct way (O(n^2 k^2 m)), for tests and benchmarks.

    Returns
    -------
    clearance : (n, m) float64, metres
    """
    m = len(directions)
    # Counter-clockwise, as the support lookup needs (a clockwise ring is reversed).
    footprints = [f if _twice_area(f) >= 0.0 else f[::-1] for f in footprints]
    table = np.array([wall_clearance(f, half_extents, directions) for f in footprints])
    table = np.minimum(table, horizon).reshape(len(footprints), m)
    rows, cols = np.triu_indices(len(footprints), k=1)
    if np.isfinite(horizon) and len(rows):
        near = box_gaps(footprints, rows, cols) < horizon + _BOX_MARGIN
        rows, cols = rows[near], cols[near]
    if len(rows) == 0:
        return table
    vertices, normals, real = _padded_normals(footprints)
    both = np.vstack([directions, -directions])
    centres = np.array([f.mean(axis=0) for f in footprints])
    groups = [(rows, cols, None)]
    if not every_pair:
        rows, cols = _pairs_that_can_bind(footprints, vertices, centres, normals, real, table,
                                          rows, cols, directions)
        support = _support_table(footprints)
        # Rings convex only to within rounding (a flat or reflex vertex, a near-duplicate
        # one) may project highest away from the support vertex: every vertex for them.
        quick = support.strict[rows] & support.strict[cols]
        groups = [(rows[quick], cols[quick], support), (rows[~quick], cols[~quick], None)]
    # Chunks of pairs bound the memory of the (pairs, axes, directions) and (pairs,
    # axes, vertices or support candidates) arrays (axes: both rings' edges).
    k = vertices.shape[1]
    for rows, cols, support in groups:
        if len(rows) == 0:
            continue
        chunk = min(len(rows),
                    max(1, _MAX_ELEMENTS // (2 * k * max(6 if support else k, len(both)))))
        # One set of (chunk, axes, directions) buffers for every chunk: arrays made and
        # freed per chunk went back to the system and were faulted in again each time
        # (glibc trims a freed heap top), two thirds of a large table's time.
        work = _Work(chunk, 2 * k, len(both))
        for begin in range(0, len(rows), chunk):
            pick = slice(begin, begin + chunk)
            entry = _pair_entries(vertices, normals, real, centres, rows[pick], cols[pick],
                                  both, support, work)
            np.minimum.at(table, rows[pick], entry[:, :m])
            np.minimum.at(table, cols[pick], entry[:, m:])
    return table


class _Work:
    """Reused (pairs, axes, directions) buffers of :func:`_pair_entries`."""

    def __init__(self, pairs: int, axes: int, directions: int):
        shape = (pairs, axes, directions)
        self.rates, self.low, self.high = (np.empty(shape) for _ in range(3))
        self.lower, self.upper = np.empty(shape), np.empty(shape)
        self.still, self.rising = np.empty(shape, dtype=bool), np.empty(shape, dtype=bool)

    def views(self, pairs: int) -> tuple:
        arrays = (self.rates, self.low, self.high, self.lower, self.upper, self.still,
                  self.rising)
        return tuple(a[:pairs] for a in arrays)


def _pairs_that_can_bind(footprints, vertices, centres, normals, real, table, rows, cols,
                         directions) -> tuple:
    """The pairs (rows, cols) whose SAT entry can be some row's smallest: the rest are
    skipped, the table unchanged.

    Each footprint lies within its circumscribed disc about its vertex mean and holds
    its inscribed one. Along d a pair cannot meet before the circumscribed discs
    (grown by ``_DISC_MARGIN``) do: a lower bound. It meets, with an overlap SAT counts,
    no later than the inscribed discs (shrunk by ``_DISC_MARGIN``, so a graze or a
    touch of theirs is an overlap of the polygons) pass within each other: an upper
    bound; where those already overlap, the polygons do, and the bound is SAT's rule
    for them (0 towards the other, inf away). A pair is computed only where its lower
    bound is within ``_BOX_MARGIN`` of the smallest upper bound of its moving footprint
    (the walls and horizon included) along some direction, for either footprint moving.
    Bounds are computed ``_BOUND_CHUNK`` pairs at a time (memory).
    """
    outer = np.array([np.sqrt(((f - c) ** 2).sum(axis=1).max())
                      for f, c in zip(footprints, centres)])
    offsets = np.einsum('nkj,nkj->nk', normals, vertices)
    inner = np.where(real, offsets - np.einsum('nkj,nj->nk', normals, centres),
                     np.inf).min(axis=1)
    inner = np.maximum(np.where(np.isfinite(inner), inner, 0.0), 0.0)
    both = np.vstack([directions, -directions])                             # (2m, 2)
    norms = np.hypot(both[:, 0], both[:, 1])
    unit = both / norms[:, None]
    m = len(directions)
    chunks = [slice(b, b + _BOUND_CHUNK) for b in range(0, len(rows), _BOUND_CHUNK)]
    # Row i moves along d (columns :m), column j along d (its entry is i's along -d).
    bound = table.copy()
    for pick in chunks:
        r, c = rows[pick], cols[pick]
        w = centres[c] - centres[r]                                         # (p, 2)
        radius = inner[r] + inner[c] - _DISC_MARGIN
        high = _disc_entry(w, radius, unit) / norms
        sunk = np.hypot(w[:, 0], w[:, 1]) <= radius
        high = np.where(sunk[:, None], np.where(w @ both.T > 0.0, 0.0, np.inf), high)
        high = np.where((radius > 0.0)[:, None], high, np.inf)
        np.minimum.at(bound, r, high[:, :m])
        np.minimum.at(bound, c, high[:, m:])
    keep = np.zeros(len(rows), dtype=bool)
    for pick in chunks:
        r, c = rows[pick], cols[pick]
        low = _disc_entry(centres[c] - centres[r], outer[r] + outer[c] + _DISC_MARGIN,
                          unit) / norms
        keep[pick] = ((low[:, :m] <= bound[r] + _BOX_MARGIN).any(axis=1)
                      | (low[:, m:] <= bound[c] + _BOX_MARGIN).any(axis=1))
    return rows[keep], cols[keep]


def _disc_entry(w: FloatArray, radius: FloatArray, directions: FloatArray) -> FloatArray:
    """(p, m) distance a point moves along each unit direction until it comes within
    ``radius[p]`` of ``w[p]`` (two discs meeting): 0 where it is within now, inf where
    it never comes strictly within (a graze) or moves away."""
    along = w @ directions.T                                                # (p, m)
    square = (w ** 2).sum(axis=1)[:, None]
    reach = radius[:, None] ** 2 - (square - along ** 2)
    root = np.sqrt(np.maximum(reach, 0.0))
    entry = np.where((reach > 0.0) & (along + root > 0.0), np.maximum(along - root, 0.0),
                     np.inf)
    return np.where(square <= radius[:, None] ** 2, 0.0, entry)


def _twice_area(ring: FloatArray) -> float:
    """Twice the signed area of a ring (> 0 counter-clockwise), about its first vertex
    (far from the origin the plain shoelace loses the sign)."""
    local = ring - ring[0]
    x, y = local[:, 0], local[:, 1]
    return float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


#: Smallest sine of the turn at a vertex for which a ring counts as strictly convex
#: (the support lookup's condition; see _support_table).
_MIN_TURN = 1e-6


class _Support(NamedTuple):
    """:func:`_support_table`: what :func:`_extents` looks vertices up in."""

    keys: FloatArray      # normal angles from each ring's first, + 8 x its index, sorted
    vertex: NDArray       # each key's edge's start vertex
    first: FloatArray     # (n,) each ring's first normal angle
    start: NDArray        # (n + 1,) where each ring's keys start
    count: NDArray        # (n,) vertices per ring
    strict: NDArray       # (n,) bool: strictly convex (the lookup holds)


def _support_table(footprints: list) -> _Support:
    """What :func:`_extents` looks vertices up in: per footprint (counter-clockwise
    convex), its real edges' outward normal angles from its first one's, in [0, 2 pi)
    and sorted, offset by 8 x its index (one sorted array for all), each edge's start
    vertex; the first angle, where each footprint's run starts, vertex counts, and
    whether the ring is strictly convex: at least 3 edges, every turn's sine at least
    ``_MIN_TURN``, the angles increasing once round (else :func:`clearance_table`
    projects its every vertex)."""
    keys, vertex, first, start, strict = [], [], [], [0], []
    for index, footprint in enumerate(footprints):
        edges = np.roll(footprint, -1, axis=0) - footprint
        length = np.hypot(edges[:, 0], edges[:, 1])
        real = np.flatnonzero(length > 0.0)
        angle = np.arctan2(-edges[real, 0], edges[real, 1])
        turn = np.mod(angle - (angle[0] if len(real) else 0.0), 2.0 * np.pi)
        order = np.argsort(turn, kind='stable')
        keys.append(8.0 * index + turn[order])
        vertex.append(real[order])
        first.append(angle[0] if len(real) else 0.0)
        start.append(start[-1] + len(real))
        unit = edges[real] / length[real, None]
        after = np.roll(unit, -1, axis=0)
        sines = unit[:, 0] * after[:, 1] - unit[:, 1] * after[:, 0]
        strict.append(len(real) >= 3 and bool(np.all(sines >= _MIN_TURN))
                      and bool(np.all(np.diff(turn) > 0.0)))
    vertex = np.concatenate(vertex).astype(np.intp)
    if len(vertex) == 0:   # only points: every lookup takes vertex 0 (see _extents)
        vertex = np.zeros(1, dtype=np.intp)
    return _Support(np.concatenate(keys), vertex, np.array(first), np.array(start),
                    np.array([len(f) for f in footprints]), np.array(strict, dtype=bool))


def _extents(vertices: FloatArray, support: _Support, polygon: FloatArray,
             axes: FloatArray) -> tuple:
    """(p, a) largest and smallest projection of footprint ``polygon[p]`` on each axis
    ``axes[p, a]``: the support vertex found by its normal angles (a convex polygon's
    largest projection on u is at the vertex between the edges whose normals bracket
    u), the larger of it and its two neighbours' (ties within rounding), so the same
    values as projecting every vertex in O(log k) instead of O(k)."""
    keys, vertex, first, start, count = support[:5]
    q = np.broadcast_to(polygon[:, None], axes.shape[:2])

    def largest(u):
        turn = np.mod(np.arctan2(u[..., 1], u[..., 0]) - first[q], 2.0 * np.pi)
        at = np.searchsorted(keys, 8.0 * q + turn, side='left')
        at = np.where(at >= start[q + 1], start[q], at)
        s = np.where(start[q + 1] > start[q], vertex[np.minimum(at, len(vertex) - 1)], 0)
        n = count[q]
        near = np.stack([s, (s + 1) % n, (s - 1) % n], axis=-1)                # (p, a, 3)
        points = vertices[q[..., None], near]                                 # (p, a, 3, 2)
        return np.einsum('paij,paj->pai', points, u).max(axis=-1)

    return largest(axes), -largest(-axes)


def _pair_entries(vertices, normals, real, centres, rows, cols, both, support=None,
                  work: '_Work | None' = None) -> FloatArray:
    """(p, 2m) clearance of footprint rows[p] against cols[p] along ``both`` (SAT);
    projections by :func:`_extents` (``support``: its table), else by every vertex;
    the (p, a, 2m) arrays in ``work``'s buffers (None: made here)."""
    axes = np.concatenate([normals[rows], normals[cols]], axis=1)           # (p, a, 2)
    valid = np.concatenate([real[rows], real[cols]], axis=1)                # (p, a)
    if support is None:
        project_a = np.einsum('pkj,paj->pak', vertices[rows], axes)
        project_b = np.einsum('pkj,paj->pak', vertices[cols], axes)
        high_a, low_a = project_a.max(axis=2), project_a.min(axis=2)
        high_b, low_b = project_b.max(axis=2), project_b.min(axis=2)
    else:
        high_a, low_a = _extents(vertices, support, rows, axes)
        high_b, low_b = _extents(vertices, support, cols, axes)
    low_gap = low_b - high_a                                                # <= s rate
    high_gap = high_b - low_a                                               # >= s rate
    p = len(rows)
    work = _Work(p, axes.shape[1], len(both)) if work is None else work
    rates, bound_low, bound_high, lower, upper, still, rising = work.views(p)
    np.matmul(axes, both.T, out=rates)                                      # (p, a, 2m)
    with np.errstate(divide='ignore', invalid='ignore'):
        np.divide(low_gap[..., None], rates, out=bound_low)
        np.divide(high_gap[..., None], rates, out=bound_high)
    np.less_equal(np.abs(rates, out=lower), 1e-12, out=still)
    np.greater(rates, 0.0, out=rising)
    # A motion parallel to an axis keeps the projections as they are: it penetrates
    # only if they already overlap strictly on that axis.
    overlap = (low_gap < -_TOUCH) & (high_gap > _TOUCH)                     # (p, a)
    strict = overlap[..., None]
    np.copyto(lower, bound_high)
    np.copyto(lower, bound_low, where=rising)
    np.copyto(upper, bound_low)
    np.copyto(upper, bound_high, where=rising)
    np.copyto(lower, np.where(strict, -np.inf, np.inf), where=still)
    np.copyto(upper, np.where(strict, np.inf, -np.inf), where=still)
    invalid = ~valid[..., None]
    np.copyto(lower, -np.inf, where=invalid)
    np.copyto(upper, np.inf, where=invalid)
    lower = lower.max(axis=1)
    upper = upper.min(axis=1)
    start = np.maximum(lower, 0.0)
    entry = np.where(upper > start + _TOUCH, start, np.inf)
    overlapping = np.all(overlap | ~valid, axis=1)
    if overlapping.any():
        # Already overlapping (segmentation noise): blocked towards the other only.
        towards = (centres[cols] - centres[rows]) @ both.T > 0.0            # i towards j
        entry = np.where(overlapping[:, None], np.where(towards, 0.0, np.inf), entry)
    return entry


def _padded_normals(footprints: list) -> tuple:
    """(n, k, 2) vertices padded by repeating the last, (n, k, 2) unit outward edge
    normals and (n, k) mask of the real edges, for counter-clockwise polygons."""
    size = max(len(f) for f in footprints)
    vertices = np.array([np.vstack([f, np.repeat(f[-1:], size - len(f), axis=0)])
                         for f in footprints])
    normals = np.zeros_like(vertices)
    real = np.zeros(vertices.shape[:2], dtype=bool)
    for index, footprint in enumerate(footprints):
        edges = np.roll(footprint, -1, axis=0) - footprint
        outward = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
        length = np.linalg.norm(outward, axis=1)
        keep = length > 0.0
        normals[index, :len(footprint)][keep] = outward[keep] / length[keep, None]
        real[index, :len(footprint)] = keep
    return vertices, normals, real


def _pair_entry(moving: FloatArray, other: FloatArray, directions: FloatArray) -> FloatArray:
    """Clearance of ``moving`` against ``other`` alone along each direction."""
    difference = convex_hull_2d((other[:, None, :] - moving[None, :, :]).reshape(-1, 2))
    if _contains_origin(difference):
        towards = directions @ (other.mean(axis=0) - moving.mean(axis=0)) > 0.0
        return np.where(towards, 0.0, np.inf)
    return ray_entry(difference, directions)


def _contains_origin(polygon: FloatArray) -> bool:
    """True when the origin is strictly inside a counter-clockwise convex polygon."""
    edges = np.concatenate([polygon[1:], polygon[:1]]) - polygon
    cross = edges[:, 0] * (0.0 - polygon[:, 1]) - edges[:, 1] * (0.0 - polygon[:, 0])
    return bool(np.all(cross > _TOUCH))


def footprint_gaps(footprints: list, half_extents) -> FloatArray:
    """(n,) distance of each footprint to the nearest other footprint or wall, metres."""
    n = len(footprints)
    walls = np.array([np.min(np.asarray(half_extents)[None, :] - np.abs(f)) for f in footprints])
    if n < 2:
        return np.maximum(walls, 0.0)
    pair = footprint_distances(footprints) + np.diag(np.full(n, np.inf))
    return np.maximum(np.minimum(pair.min(axis=1), walls), 0.0)


def clearance_scores(footprints: list, half_extents, directions, travel,
                     cap: float = FINGER_CLEARANCE) -> FloatArray:
    """Capped finger-clearance gain of moving footprint i by ``travel[i, k] * d_k``.

    The pairwise distances are computed once; a moved footprint i only changes row
    and column i, so each candidate costs the n distances from the moved footprint
    (vectorised per object over the directions) and each other object's gap is the
    smaller of its new distance to i and its nearest neighbour other than i (the
    smallest and second smallest entry of its row). A distance of at least ``cap``
    changes no capped gap, so only pairs whose bounding boxes lie nearer than
    ``cap`` (plus a nanometre: a polygon distance may come out a few ulps below the
    boxes') are computed, each with the lower index first as the reference calls it
    (GEOS's distance is not symmetric to the last bit). At most O(n^2 m) distances
    instead of :func:`clearance_scores_reference`'s O(n^3 m); the same scores on every
    scene tested.

    Parameters
    ----------
    footprints : list of n (k_i, 2) float64, metres
    half_extents : (2,) float64
    directions : (m, 2) float64, unit
    travel : (n, m) float64, metres
    cap : float, metres

    Returns
    -------
    (n, m) float64, metres summed over objects
    """
    n = len(footprints)
    directions = np.asarray(directions, dtype=np.float64).reshape(-1, 2)
    travel = np.asarray(travel, dtype=np.float64).reshape(n, len(directions))
    half = np.asarray(half_extents, dtype=np.float64)
    walls = np.array([np.min(half[None, :] - np.abs(f)) for f in footprints])
    # A distance of at least cap changes no capped gap: such pairs keep their boxes'.
    pair = footprint_distances(footprints, cap + _BOX_MARGIN) + np.diag(np.full(n, np.inf))
    before = np.minimum(np.maximum(np.minimum(pair.min(axis=1, initial=np.inf), walls),
                                   0.0), cap).sum()
    # Each row's nearest and second nearest neighbour: the nearest other than i.
    rows = np.arange(n)
    order = np.argsort(pair, axis=1, kind='stable')
    nearest = order[:, 0] if n else np.zeros(0, dtype=np.intp)
    first = pair[rows, nearest] if n else np.zeros(0)
    second = pair[rows, order[:, 1]] if n >= 2 else np.full(n, np.inf)
    polygons = np.array([shapely.Polygon(f) for f in footprints], dtype=object)
    lo, hi = _boxes(footprints)
    scores = np.zeros((n, len(directions)))
    for i in range(n):  # one object at a time, all its directions at once
        shift = travel[i][:, None] * directions                        # (m, 2)
        moved = footprints[i][None, :, :] + shift[:, None, :]           # (m, k, 2)
        moved_walls = np.min(half[None, None, :] - np.abs(moved), axis=(1, 2))
        # A distance >= cap changes no capped gap, and the bounding boxes' distance
        # bounds it from below: only pairs whose boxes are nearer than cap are exact.
        near = _box_gap((lo[i] + shift)[:, None], (hi[i] + shift)[:, None], lo[None],
                        hi[None]) < cap + _BOX_MARGIN                   # (m, n)
        near[:, i] = False
        to_i = np.full(near.shape, np.inf)
        k, j = np.nonzero(near)
        if len(k):
            # GEOS's distance is not symmetric to the last bit: lower index first, as
            # footprint_distances (and so the reference) calls it.
            mover, other = shapely.polygons(moved[k]), polygons[j]
            to_i[k, j] = shapely.distance(np.where(j > i, mover, other),
                                          np.where(j > i, other, mover))
        rest = np.where(nearest == i, second, first)                    # (n,)
        gaps = np.minimum(np.minimum(to_i, rest[None, :]), walls[None, :])
        gaps[:, i] = np.minimum(to_i.min(axis=1), moved_walls)
        scores[i] = np.minimum(np.maximum(gaps, 0.0), cap).sum(axis=1) - before
    return scores


def clearance_scores_reference(footprints: list, half_extents, directions, travel,
                               cap: float = FINGER_CLEARANCE) -> FloatArray:
    """:func:`clearance_scores` the direct way: every gap of every moved scene
    recomputed (O(n^3 m) distances); the reference of its tests and benchmark."""
    before = np.minimum(footprint_gaps(footprints, half_extents), cap).sum()
    scores = np.zeros(np.shape(travel))
    for i in range(len(footprints)):
        for k, d in enumerate(directions):
            moved = list(footprints)
            moved[i] = footprints[i] + travel[i, k] * np.asarray(d)
            scores[i, k] = np.minimum(footprint_gaps(moved, half_extents), cap).sum() - before
    return scores


def clearance_candidates(context: PlanContext) -> tuple:
    """Every object x direction push stopped 2 mm short of contact (finger_clearance's).

    Returns
    -------
    candidates : push_planner.candidates.Candidates
        Row-major over (object, direction), ``config.n_directions`` directions.
    scores : (n * m,) float64
        :func:`clearance_scores` of each candidate.
    travel : (n, m) float64
        The target's travel, metres.
    room : (n, m) float64
        :func:`clearance_table`: how far each object can move along each direction,
        up to the push's reach plus the 2 mm (the horizon).
    """
    cfg = context.config
    directions = unit_directions(cfg.n_directions)
    half = context.scene.bin.half_extents
    reach = cfg.push_length - cfg.approach_clearance
    # Stop 2 mm short of contact so the target never shoves a neighbour; farther
    # clearances than the reach change no travel.
    room = clearance_table(context.footprints, half, directions, horizon=reach + 0.002)
    travel = np.clip(np.minimum(room - 0.002, reach), 0.0, None)
    scores = clearance_scores(context.footprints, half, directions, travel).ravel()
    n, m = travel.shape
    lengths = cfg.approach_clearance + np.maximum(travel.ravel(), cfg.min_travel)
    candidates = candidate_pushes(context, np.repeat(np.arange(n), m),
                                  np.tile(directions, (n, 1)), lengths)
    return candidates, scores, travel, room


def finger_clearance(context: PlanContext, rng: np.random.Generator) -> PlanResult:
    """Push the object whose bounded move frees the most finger clearance (ours).

    See the module docstring; score = the clearance gain, metres summed over objects.
    """
    candidates, flat, travel, _ = clearance_candidates(context)
    order = np.lexsort((np.arange(len(flat)), -np.round(travel.ravel(), 6),
                        -np.round(flat, 9)))
    found = first_collision_free(context, candidates, order)
    if isinstance(found, str):
        return PlanFailure(f'finger_clearance: {found}', 'finger_clearance')
    return plan_from_candidate(context, candidates, found, 'finger_clearance', flat[found])
