"""What every push policy builds on: the plan types, the per-call context, candidates.

A policy is a function ``policy(context, rng) -> PushPlan | PlanFailure``
(``PlanResult``) found through the registry (``push_planner.registry``). It builds
candidate pushes as arrays with :func:`candidate_pushes` (segments through a target's
centre of mass for (object, direction) pairs), ranks them by its criterion
(:func:`rank_order` for a score, best first), and keeps the first valid,
collision-free one with :func:`first_collision_free`, which checks best first in
growing batches so the rest are never checked; :func:`plan_from_candidate` turns it
into a PushPlan. :class:`PlanContext` caches what several policies of one call share
(floor images, the collision checker, free-space points).
"""

from dataclasses import dataclass, field
import math
from typing import Optional, Union

import numpy as np
from push_planner.collision import make_checker, push_segments, start_clear_of_target
from push_planner.free_space import free_space_point, FreeSpacePoint
from push_planner.raster import FloorGrid, object_masks
from push_planner.scene import FloatArray, PlannerConfig, Scene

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
    note : str
        What the caller should know about how it was chosen ('' if nothing; e.g. a
        lookahead that ran out of its time budget).
    """

    start: FloatArray
    end: FloatArray
    object_id: int
    policy: str
    score: float
    note: str = ''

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

    def free_space(self, row: int, penalty: str = 'linear') -> FreeSpacePoint:
        """Free-space point of object ``row`` (Section V), cached.

        ``penalty='linear'`` (the five policies of ``policies.py``): weight
        ``free_space_weight``. ``'squared'`` (the paper-literal policies): the squared
        L2 penalty with weight ``free_space_weight / push_length`` (1/m), which equals
        the linear penalty at one push length from the centroid.
        """
        key = (row, penalty)
        if key not in self._free:
            if self._masks is None:
                self._masks = object_masks(self.free_grid, self.footprints)
            weight = self.config.free_space_weight
            if penalty == 'squared':
                weight = weight / self.config.push_length
            self._free[key] = free_space_point(
                self.free_grid, self._masks, row, self.footprints[row], self.centroids[row],
                weight, penalty)
        return self._free[key]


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
        clear, swept = _push_clear(context, candidates.rows[batch], candidates.starts[batch],
                                   candidates.ends[batch], candidates.directions[batch])
        free = clear & swept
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


def plan_problem(scene: Scene, config: PlannerConfig, plan: PushPlan) -> Optional[str]:
    """Why ``plan`` is not a push :func:`first_collision_free` would accept (its start
    inside its target's footprint, the pusher's sweep meeting another object or a
    wall), or None. For pushes of policies that do not check their own."""
    context = PlanContext(scene, config)
    rows = [k for k, o in enumerate(scene.objects) if o.id == plan.object_id]
    if not rows:
        return f'its target {plan.object_id} is not in the scene'
    row = np.array(rows[:1])
    start, end = np.asarray(plan.start, float)[None, :2], np.asarray(plan.end, float)[None, :2]
    travel = end - start
    length = float(np.linalg.norm(travel))
    if not length > 0.0:
        return 'it does not move'
    clear, swept = _push_clear(context, row, start, end, travel / length)
    if not clear[0]:
        return f'its start lies inside its target {plan.object_id}'
    if not swept[0]:
        return 'the pusher meets another object or a wall on its way'
    return None


def _push_clear(context: PlanContext, rows: np.ndarray, starts: FloatArray, ends: FloatArray,
                directions: FloatArray) -> tuple:
    """(m,) bool each: the pusher at the start is behind its target's footprint, and its
    sweep start -> end meets no other object and no wall."""
    clear = start_clear_of_target(context.padded_footprints[rows], starts, directions,
                                  context.config.pusher.depth)
    return clear, context.checker.collision_free(rows, starts, ends)


def plan_from_candidate(context: PlanContext, candidates: Candidates, index: int,
                        policy: str, score: float) -> PushPlan:
    """The PushPlan of candidate ``index`` at ``push_height``."""
    height = context.config.push_height
    return PushPlan(start=np.append(candidates.starts[index], height),
                    end=np.append(candidates.ends[index], height),
                    object_id=context.scene.objects[candidates.rows[index]].id,
                    policy=policy, score=float(score))


def rank_order(scores: FloatArray) -> np.ndarray:
    """Candidate order, best score first, ties by candidate index (deterministic)."""
    return np.lexsort((np.arange(len(scores)), -np.round(scores, 12)))
