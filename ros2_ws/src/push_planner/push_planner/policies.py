"""The five linear push policies of Section V and the ``plan_push`` dispatcher.

Every policy maps a scene to one linear push through a target's centre of mass, or to
a failure with the reason. All candidate pushes of a policy are generated as arrays,
ranked by the policy's criterion, and collision-checked best first (``collision.py``)
so the first collision-free candidate is returned and the rest are never checked.

Objects no taller than ``push_height`` are never targets (the jaws would pass over
them) nor obstacles.

Single-object scenes: ``quasi_random``, ``free_space`` (the only object is "the
closest") and ``max_clearance`` plan normally; ``boundary_shear`` and
``cluster_diffusion`` need two objects and return a PlanFailure saying so.

New policies: write ``def my_policy(context, rng) -> PushPlan | PlanFailure`` and
decorate it with ``@register_policy('my_policy')`` (or add it to ``POLICIES``). The
building blocks are ``candidate_pushes`` (segments for (object, direction) pairs),
``first_collision_free`` (best-first collision filtering) and ``plan_from_candidate``.
"""

from dataclasses import dataclass, field
import math
from typing import Callable, Optional, Union

import numpy as np

from push_planner.clearance import clearance_table
from push_planner.collision import make_checker, push_segments, start_clear_of_target
from push_planner.free_space import free_space_point, FreeSpacePoint
from push_planner.grouping import closest_pair, cluster_objects
from push_planner.raster import FloorGrid, object_masks
from push_planner.scene import FloatArray, PlannerConfig, Scene, simplify_convex

#: Candidates in the first collision batch (batches double, up to _MAX_BATCH); the
#: first free one in rank order wins.
_BATCH = 8
_MAX_BATCH = 256


@dataclass(frozen=True, eq=False)
class PushPlan:
    """A planned linear push, bin frame.

    Attributes
    ----------
    start, end : (3,) float64
        Closed-jaw tip position at the start and end, metres; ``z = push_height``.
    object_id : int
        Target object id.
    policy : str
    score : float
        The policy's own score of this push (higher is better).
    """

    start: FloatArray
    end: FloatArray
    object_id: int
    policy: str
    score: float

    @property
    def direction(self) -> FloatArray:
        """(2,) unit push direction on the floor."""
        delta = self.end[:2] - self.start[:2]
        return delta / np.linalg.norm(delta)


@dataclass(frozen=True)
class PlanFailure:
    """No push: ``reason`` says why (no collision-free candidate, too few objects...)."""

    reason: str
    policy: str = ''


PlanResult = Union[PushPlan, PlanFailure]


@dataclass(eq=False)
class PlanContext:
    """Per-call caches shared by the policies: images, checker, free-space points."""

    scene: Scene
    config: PlannerConfig
    grid: FloorGrid = field(init=False)
    free_grid: FloorGrid = field(init=False)
    footprints: list = field(init=False)
    padded_footprints: FloatArray = field(init=False)
    pushable: np.ndarray = field(init=False)
    centroids: FloatArray = field(init=False)
    _masks: Optional[np.ndarray] = field(default=None, init=False)
    _checker: object = field(default=None, init=False)
    _free: dict = field(default_factory=dict, init=False)

    def __post_init__(self) -> None:
        self.grid = FloorGrid.from_bin(self.scene.bin, self.config.resolution)
        self.free_grid = FloorGrid.from_bin(self.scene.bin, self.config.free_space_resolution)
        self.footprints = [o.footprint for o in self.scene.objects]
        self.centroids = self.scene.centroids_xy
        # The jaws pass over objects no taller than the push height: not targets.
        self.pushable = np.array([o.height > self.config.push_height
                                  for o in self.scene.objects])
        size = max(len(f) for f in self.footprints)
        self.padded_footprints = np.array([np.vstack([f, np.repeat(f[-1:], size - len(f), 0)])
                                           for f in self.footprints])

    @property
    def checker(self):
        """The collision checker for this scene (built on first use)."""
        if self._checker is None:
            self._checker = make_checker(self.scene, self.config, self.grid)
        return self._checker

    def free_space(self, row: int) -> FreeSpacePoint:
        """Free-space point of object ``row`` (Section V), cached."""
        if row not in self._free:
            if self._masks is None:
                self._masks = object_masks(self.free_grid, self.footprints)
            self._free[row] = free_space_point(
                self.free_grid, self._masks, row, self.footprints[row], self.centroids[row],
                self.config.free_space_weight)
        return self._free[row]


@dataclass(frozen=True, eq=False)
class Candidates:
    """Candidate pushes: target rows, unit directions, segments, target travel, validity.

    Arrays of length m (``(m, 2)`` for directions, starts, ends); see PushSegments.
    """

    rows: np.ndarray
    directions: FloatArray
    starts: FloatArray
    ends: FloatArray
    travel: FloatArray
    valid: np.ndarray


def unit_directions(count: int) -> FloatArray:
    """(count, 2) unit vectors at angles 2 pi k / count."""
    angles = 2.0 * math.pi * np.arange(count) / count
    return np.column_stack([np.cos(angles), np.sin(angles)])


def candidate_pushes(context: PlanContext, rows: np.ndarray, directions: FloatArray,
                     lengths: Optional[FloatArray] = None) -> Candidates:
    """Push segments for (row, direction) pairs, all at once (building block of policies).

    Parameters
    ----------
    context : PlanContext
    rows : (m,) int
        Target rows (index into ``context.scene.objects``).
    directions : (m, 2) float64
        Unit push directions.
    lengths : (m,) float64, optional
        Pusher travel before clipping; default ``config.push_length``.
    """
    rows = np.asarray(rows, dtype=np.int64)
    directions = np.asarray(directions, dtype=np.float64).reshape(-1, 2)
    segments = push_segments(context.padded_footprints[rows], context.centroids[rows],
                             directions, context.scene.bin, context.config, lengths)
    return Candidates(rows, directions, segments.starts, segments.ends, segments.travel,
                      segments.valid & context.pushable[rows])


def first_collision_free(context: PlanContext, candidates: Candidates,
                         order: np.ndarray) -> Union[int, str]:
    """Index of the first valid, collision-free candidate in ``order``, else the reason.

    Candidates are checked best first in growing batches, so a policy pays for
    collision checks only down to its first feasible push.
    """
    order = np.asarray(order, dtype=np.int64)
    ranked = order[candidates.valid[order]]
    begin, size = 0, _BATCH
    while begin < len(ranked):
        # Growing batches: the best few first, then more per call once they collide.
        batch = ranked[begin:begin + size]
        begin, size = begin + size, min(2 * size, _MAX_BATCH)
        rows = candidates.rows[batch]
        free = start_clear_of_target(context.padded_footprints[rows], candidates.starts[batch],
                                     candidates.directions[batch],
                                     context.config.pusher.depth)
        free &= context.checker.collision_free(rows, candidates.starts[batch],
                                               candidates.ends[batch])
        if free.any():
            return int(batch[np.argmax(free)])
    low = int((~context.pushable[candidates.rows[order]]).sum())
    outside = int(len(order) - len(ranked)) - low
    return (f'no collision-free push among {len(order)} candidates '
            f'({outside} start outside the bin or travel less than min_travel '
            f'{context.config.min_travel} m, '
            + (f'{low} target an object no taller than push_height '
               f'{context.config.push_height} m, ' if low else '')
            + f'{len(ranked)} collide with another object or a wall)')


def plan_from_candidate(context: PlanContext, candidates: Candidates, index: int,
                        policy: str, score: float) -> PushPlan:
    """The PushPlan of candidate ``index`` at ``push_height``."""
    height = context.config.push_height
    return PushPlan(start=np.append(candidates.starts[index], height),
                    end=np.append(candidates.ends[index], height),
                    object_id=context.scene.objects[candidates.rows[index]].id,
                    policy=policy, score=float(score))


def _rank(scores: FloatArray) -> np.ndarray:
    """Candidate order, best score first, ties by candidate index (deterministic)."""
    return np.lexsort((np.arange(len(scores)), -np.round(scores, 12)))


POLICIES: dict = {}


def register_policy(name: str) -> Callable:
    """Decorator adding ``function(context, rng) -> PushPlan | PlanFailure`` to POLICIES."""
    def decorate(function: Callable) -> Callable:
        POLICIES[name] = function
        return function
    return decorate


@register_policy('quasi_random')
def quasi_random(context: PlanContext, rng: np.random.Generator) -> PlanResult:
    """Section V quasi-random: a random object pushed in a random direction.

    The push passes through the object's centre of mass, has length ``push_length``
    clipped to the bin; draws that start outside the bin or collide are redrawn, up to
    ``random_tries`` draws (all drawn at once so a seed fixes the push). Score 0.
    """
    tries = context.config.random_tries
    rows = rng.integers(len(context.footprints), size=tries)
    angles = rng.uniform(0.0, 2.0 * math.pi, size=tries)
    candidates = candidate_pushes(context, rows, np.column_stack([np.cos(angles), np.sin(angles)]))
    found = first_collision_free(context, candidates, np.arange(tries))
    if isinstance(found, str):
        return PlanFailure(f'quasi_random: {found}', 'quasi_random')
    return plan_from_candidate(context, candidates, found, 'quasi_random', 0.0)


@register_policy('boundary_shear')
def boundary_shear(context: PlanContext, rng: np.random.Generator) -> PlanResult:
    """Section V boundary shear: separate the two closest objects along their boundary.

    Four candidates: both directions along the perpendicular of the line joining the
    two centres, through each centre. The collision-free one most aligned with the
    direction of free space of its target (unit vector to the target's free-space
    point) wins; score = that cosine.
    """
    if len(context.footprints) < 2:
        return PlanFailure('boundary_shear needs at least two objects, got 1',
                           'boundary_shear')
    first, second = closest_pair(context.footprints, context.centroids)
    line = context.centroids[second] - context.centroids[first]
    if np.linalg.norm(line) < 1e-9:
        return PlanFailure(f'boundary_shear: objects {context.scene.ids[first]} and '
                           f'{context.scene.ids[second]} have the same centroid',
                           'boundary_shear')
    perpendicular = np.array([-line[1], line[0]]) / np.linalg.norm(line)
    rows = np.array([first, first, second, second])
    directions = np.array([perpendicular, -perpendicular, perpendicular, -perpendicular])
    scores = np.array([d @ context.free_space(r).direction for r, d in zip(rows, directions)])
    candidates = candidate_pushes(context, rows, directions)
    found = first_collision_free(context, candidates, _rank(scores))
    if isinstance(found, str):
        return PlanFailure(f'boundary_shear: {found}', 'boundary_shear')
    return plan_from_candidate(context, candidates, found, 'boundary_shear', scores[found])


@register_policy('free_space')
def free_space(context: PlanContext, rng: np.random.Generator) -> PlanResult:
    """Section V free space: push one of the two closest objects towards its free space.

    For each of the two closest objects (the only object in a one-object scene), the
    collision-free direction among ``n_directions`` uniform ones plus the exact one
    closest to the line to its free-space point; the push ends when the object is
    nearest that point (at most ``push_length``). Of the two, the push leaving its
    object closer to its free-space point wins; score = minus that distance (metres).
    """
    if len(context.footprints) == 1:
        pair = (0,)
    else:
        pair = closest_pair(context.footprints, context.centroids)
    best, reasons = None, []
    for row in pair:
        target = context.free_space(row)
        directions = unit_directions(context.config.n_directions)
        if target.distance > 0.0 and np.any(target.direction):
            directions = np.vstack([target.direction, directions])
        toward = (target.point - context.centroids[row]) @ directions.T
        lengths = np.minimum(context.config.push_length, context.config.approach_clearance
                             + np.maximum(toward, context.config.min_travel))
        candidates = candidate_pushes(context, np.full(len(directions), row), directions, lengths)
        found = first_collision_free(context, candidates, _rank(directions @ target.direction))
        if isinstance(found, str):
            reasons.append(f'object {context.scene.ids[row]}: {found}')
            continue
        moved = context.centroids[row] + candidates.travel[found] * directions[found]
        miss = float(np.linalg.norm(moved - target.point))
        if best is None or miss < best[0]:
            best = (miss, plan_from_candidate(context, candidates, found, 'free_space', -miss))
    if best is None:
        return PlanFailure('free_space: ' + '; '.join(reasons), 'free_space')
    return best[1]


@register_policy('max_clearance')
def max_clearance(context: PlanContext, rng: np.random.Generator) -> PlanResult:
    """Section V maximum clearance: push where there is room ahead and none behind.

    For every object and ``n_directions`` uniform directions, the footprint is moved
    forward and backward until it hits another object or a wall (``clearance`` module,
    exact for the footprints simplified within ``footprint_tolerance``); the
    collision-free push maximising forward / max(backward,
    ``clearance_eps``) wins; score = that ratio.
    """
    directions = unit_directions(context.config.n_directions)
    half = context.scene.bin.half_extents
    n = len(context.footprints)
    coarse = [simplify_convex(f, context.config.footprint_tolerance)
              for f in context.footprints]
    table = clearance_table(coarse, half, np.vstack([directions, -directions]))
    forwards, backwards = table[:, :len(directions)], table[:, len(directions):]
    ratios = (forwards / np.maximum(backwards, context.config.clearance_eps)).ravel()
    forwards = forwards.ravel()
    rows = np.repeat(np.arange(n), len(directions))
    all_directions = [directions] * n
    candidates = candidate_pushes(context, rows, np.vstack(all_directions))
    order = np.lexsort((np.arange(len(ratios)), -np.round(forwards, 9), -np.round(ratios, 9)))
    found = first_collision_free(context, candidates, order)
    if isinstance(found, str):
        return PlanFailure(f'max_clearance: {found}', 'max_clearance')
    return plan_from_candidate(context, candidates, found, 'max_clearance', ratios[found])


@register_policy('cluster_diffusion')
def cluster_diffusion(context: PlanContext, rng: np.random.Generator) -> PlanResult:
    """Section V cluster diffusion: push objects of small clusters apart.

    Objects are grouped by centroid position into clusters of one to
    ``max_cluster_size`` (complete linkage, ``cluster_distance``); each object of a
    cluster of two or more is a candidate pushed directly away from its cluster's
    centre, scored by the cosine between that direction and the object's direction
    of most free space (towards its free-space point). The best collision-free one
    wins; score = that cosine.
    """
    if len(context.footprints) < 2:
        return PlanFailure('cluster_diffusion needs at least two objects, got 1',
                           'cluster_diffusion')
    clusters = cluster_objects(context.centroids, context.config.cluster_distance,
                               context.config.max_cluster_size)
    rows, directions = [], []
    for cluster in clusters:
        if len(cluster) < 2:
            continue
        centre = context.centroids[cluster].mean(axis=0)
        for row in cluster:
            away = context.centroids[row] - centre
            if np.linalg.norm(away) > 1e-9:
                rows.append(row)
                directions.append(away / np.linalg.norm(away))
    if not rows:
        return PlanFailure('cluster_diffusion: no cluster of two or more objects within '
                           f'cluster_distance {context.config.cluster_distance} m',
                           'cluster_diffusion')
    rows, directions = np.array(rows), np.array(directions)
    scores = np.array([d @ context.free_space(r).direction for r, d in zip(rows, directions)])
    candidates = candidate_pushes(context, rows, directions)
    found = first_collision_free(context, candidates, _rank(scores))
    if isinstance(found, str):
        return PlanFailure(f'cluster_diffusion: {found}', 'cluster_diffusion')
    return plan_from_candidate(context, candidates, found, 'cluster_diffusion', scores[found])


def check_policy_name(policy: str) -> str:
    """Return ``policy`` if it names a registered policy, else raise ValueError."""
    if not isinstance(policy, str) or policy not in POLICIES:
        raise ValueError(f'expected policy one of {sorted(POLICIES)}, got {policy!r}')
    return policy


def plan_push(scene: Scene, policy: str, config: Optional[PlannerConfig] = None,
              rng: Optional[np.random.Generator] = None) -> PlanResult:
    """Plan one linear push with a Section V policy (in-process API).

    Parameters
    ----------
    scene : Scene
        Objects (ground-truth meshes or segmented footprints) in the bin frame.
    policy : str
        A key of ``POLICIES``: quasi_random, boundary_shear, free_space,
        max_clearance, cluster_diffusion.
    config : PlannerConfig, optional
        Defaults to ``PlannerConfig()``.
    rng : numpy.random.Generator, optional
        Used by quasi_random; defaults to ``default_rng(config.seed)``.

    Returns
    -------
    PushPlan or PlanFailure
        A collision-free push inside the bin, or the reason there is none.

    Raises
    ------
    ValueError
        Unknown policy, or ``scene``/``config`` of the wrong type. Invalid objects
        (NaN centroids, degenerate footprints, outside the bin, repeated ids) are
        already rejected by ``SceneObject`` and ``Scene``.
    """
    check_policy_name(policy)
    if not isinstance(scene, Scene):
        raise ValueError(f'expected scene as Scene, got {type(scene).__name__}')
    config = PlannerConfig() if config is None else config
    if not isinstance(config, PlannerConfig):
        raise ValueError(f'expected config as PlannerConfig, got {type(config).__name__}')
    rng = np.random.default_rng(config.seed) if rng is None else rng
    return POLICIES[policy](PlanContext(scene, config), rng)
