"""One step of the cell cycle (rclpy-free): evaluate -> decide -> grasp or push -> count.

:func:`cycle_step` is the step both drivers of the cycle run: ``cell_cycle_node`` (its
:class:`CycleIO` calls ``/evaluate_grasps``, ``/plan_push``, ``/execute_grasp``,
``/execute_push`` and waits for the scene after a push) and the in-process study
``push_experiment.cell_cycle_study`` (its IO calls the same library functions the nodes
call). The decision is :mod:`push_cell.decision`'s, the bookkeeping
:class:`push_cell.cycle.CycleCounters`; the caller checks
:func:`push_cell.cycle.stop_reason` before each step.
"""

from dataclasses import dataclass, field, replace
from typing import Any, Optional, Protocol, Sequence

from grasp_quality.calibration import calibrated
import numpy as np
from push_cell import decision as dec
from push_cell.cycle import (best_grasp_index, CycleCounters, push_contact_points,
                             scene_moved)
from push_cell.params import CycleParams


class StepError(RuntimeError):
    """A step of the cycle could not be done (no answer, refused input); the message says."""


class NothingToDo(Exception):
    """The heap offers no grasp and no push: the cycle ends (a result, not an error)."""


@dataclass(frozen=True)
class Evaluation:
    """What /evaluate_grasps answered: Q_o* and the best grasps (any type), their qualities."""

    q_overall: float
    grasps: Sequence[Any] = ()
    qualities: Sequence[float] = ()


@dataclass(frozen=True)
class PlanAnswer:
    """What /plan_push answered: ``push`` (any type) and its ``score`` when ``success``."""

    success: bool
    push: Any = None
    score: float = 0.0
    message: str = ''


@dataclass(frozen=True)
class StepResult:
    """One executed action.

    Attributes
    ----------
    action : str
        'grasp' or 'push'.
    decision : push_cell.decision.Decision
        Why (``decision.action`` == ``action``).
    quality : float
        Q_o* of the scene the decision was made on, clipped to [0, 1].
    target : Any
        The grasp or the push that was executed.
    success : bool
        Grasp: the object was picked; push: it was executed.
    moved : bool or None
        Push: whether some object moved (None when it was not executed or for a grasp).
    message : str
        The executor's message.
    retried : bool
        Grasp: its object had missed on an earlier scene (rated by the retry map).
    """

    action: str
    decision: dec.Decision
    quality: float
    target: Any
    success: bool
    moved: Optional[bool]
    message: str
    retried: bool = False


@dataclass
class MissedGrasps:
    """The objects whose grasp missed: skipped on the unchanged scene, rated lower after.

    After a miss the cycle does not retry the same grasp on an unchanged scene: while
    the observed centroids stay within ``moved_tolerance`` of those at the last miss,
    grasps on a missed object (found by where it missed, ``spots``: object ids are per
    frame) are skipped (the next best on another object is taken);
    when none is left the step decides as if no grasp was found (a push, or the end).
    Once the scene changed, a missed object is still remembered by where it is
    (``places``, followed from scene to scene: each place's nearest object on the floor
    plane within ``miss_radius``; a place with none there is forgotten, as is the place
    of an object then picked): its grasps are rated by the retry map
    (``CycleParams.retry_calibration``), since a grasp on an object that already missed
    picks less often than its quality says. A grasp's object is its ``object_id``
    attribute (``push_interfaces/Grasp``, ``grasp_quality.evaluate.GraspResult``).
    """

    spots: list = field(default_factory=list)
    centroids: Any = None
    places: list = field(default_factory=list)
    matched: dict = field(default_factory=dict)

    def current(self, io: 'CycleIO', scene, tolerance: float) -> set:
        """The objects of ``scene`` to skip: each missed object's nearest object within
        ``tolerance`` of where it missed (segmentation's ids are per frame: two objects
        of about the same size swap them between frames of an unchanged scene); none
        once the scene moved."""
        if self.spots and scene_moved(self.centroids, io.centroids(scene), tolerance):
            self.spots, self.centroids = [], None
        if not self.spots:
            return set()
        ids, centres = object_centroids(io, scene)
        skip = set()
        for spot in self.spots:
            if not ids:
                break
            gap = np.linalg.norm(centres - spot, axis=1)
            nearest = int(np.argmin(gap))
            if gap[nearest] <= tolerance:
                skip.add(ids[nearest])
        return skip

    def earlier(self, io: 'CycleIO', scene, radius: float) -> set:
        """The objects of ``scene`` that missed on an earlier scene (``places`` follow
        them: moved onto each one's nearest object within ``radius``, the others dropped)."""
        self.matched = {}
        if not self.places:
            return set()
        ids, centres = object_centroids(io, scene)
        kept = []
        for place in self.places:
            if not ids:
                break
            gap = np.hypot(*(centres[:, :2] - place[:2]).T)
            nearest = int(np.argmin(gap))
            if gap[nearest] <= radius and ids[nearest] not in self.matched:
                self.matched[ids[nearest]] = len(kept)
                kept.append(centres[nearest])
        self.places = kept
        return set(self.matched)

    def record(self, io: 'CycleIO', scene, grasp, picked: bool) -> None:
        """A grasp on ``scene`` picked or missed."""
        object_id = getattr(grasp, 'object_id', None)
        index = self.matched.get(object_id)
        self.matched = {}   # it held for the scene now acted on
        if picked:
            if index is not None:
                del self.places[index]
            return
        ids, centres = object_centroids(io, scene)
        self.centroids = centres.tolist()
        if object_id in ids:
            self.spots.append(centres[ids.index(object_id)])
            if index is None:
                self.places.append(centres[ids.index(object_id)])


def object_centroids(io: 'CycleIO', scene) -> tuple[list, np.ndarray]:
    """(ids, (n, 3) centroids) of the scene's objects (bin frame)."""
    pairs = io.object_centroids(scene)
    ids = [int(k) for k, _ in pairs]
    centres = np.array([c for _, c in pairs], dtype=np.float64).reshape(-1, 3)
    return ids, centres


class CycleIO(Protocol):
    """What a step needs from the cell; every call may raise to end the cycle."""

    def evaluate(self, scene, include_zero_quality: bool = False) -> Evaluation:
        """Grasp quality of ``scene`` (raise when it was refused: the cycle cannot go on);
        ``include_zero_quality``: the grasps also hold each object and gripper's best
        executable grasp of quality 0 (EvaluateGrasps' request field of that name)."""

    def plan(self, scene, policy: str) -> PlanAnswer:
        """A push of ``policy`` on ``scene`` (success false when none is available)."""

    def grasp(self, grasp) -> tuple[bool, str]:
        """Execute a grasp; (picked, message)."""

    def push(self, push) -> tuple[bool, str]:
        """Execute a push; (executed, message)."""

    def scene_after_push(self):
        """The scene captured after the push ended."""

    def centroids(self, scene) -> list:
        """(n, 3) object centroids of a scene, bin frame."""

    def object_centroids(self, scene) -> list:
        """[(object_id, (3,) centroid)] of a scene's objects, bin frame."""

    def target_points(self, scene, object_id: int):
        """(n, 3) observed points of object ``object_id`` of ``scene`` (bin frame); all
        objects' points when no object has that id (a push with no target, id -1)."""

    def push_ends(self, push) -> tuple:
        """(start, end, object_id) of a planned push: two (3,) points, bin frame."""


def clip_quality(value: float) -> float:
    """A service's quality or score clipped to [0, 1] (the decision rules' domain)."""
    return min(max(float(value), 0.0), 1.0)


def decide(io: CycleIO, scene, evaluation: Evaluation, params: CycleParams,
           counters: CycleCounters) -> tuple[dec.Decision, float, Any]:
    """(decision, Q_o*, the push to execute or None): plan a push only when it can pay,
    and not after ``params.max_pushes_between_picks`` pushes since the last pick; send
    it only when the pusher will meet at least ``params.min_contact_points`` of its
    target's points (else grasp, counted in ``counters.pushes_without_contact``)."""
    q = clip_quality(evaluation.q_overall)
    choice = dec.before_planning(q, params.decision, params.quality_threshold,
                                 params.push_calibration)
    pushed = counters.pushes_since_pick
    if choice.action == 'consider_push' and pushed >= params.max_pushes_between_picks:
        return dec.Decision('grasp', f'{pushed} pushes since the last pick '
                            f'(max_pushes_between_picks {params.max_pushes_between_picks}); '
                            f'grasping at Q_o* {q:.3f}'), q, None
    push = None
    if choice.action == 'consider_push':
        plan = io.plan(scene, params.policy)
        predicted = None
        if plan.success and params.decision == 'value':
            predicted = clip_quality(plan.score)
        choice = dec.after_planning(q, params.decision, plan.success, predicted,
                                    plan.message, params.push_calibration)
        push = plan.push if plan.success else None
    if push is not None and choice.action == 'push' and params.min_contact_points > 0:
        start, end, target = io.push_ends(push)
        met = push_contact_points(io.target_points(scene, target), start, end,
                                  params.pusher_size)
        if met < params.min_contact_points:
            counters.record_push_without_contact()
            return dec.Decision('grasp', f'the planned push on object {target} meets {met} '
                                f'of its points (min_contact_points '
                                f'{params.min_contact_points}): not sent; grasping at Q_o* '
                                f'{q:.3f}'), q, None
    return choice, q, push


def cycle_step(io: CycleIO, scene, params: CycleParams, counters: CycleCounters,
               misses: Optional[MissedGrasps] = None) -> StepResult:
    """Evaluate ``scene``, decide, execute the grasp or the push, count it in ``counters``.

    With ``misses`` (kept by the caller across steps), grasps on objects missed on the
    unchanged scene are skipped (:class:`MissedGrasps`). Decision ``grasp_only`` asks the
    evaluation for grasps of quality 0 too (after those above 0): it grasps the best
    collision-free grasp within the tilt limit and stroke whatever its quality.

    Raises
    ------
    NothingToDo
        The decision is to grasp but the evaluation found no grasp (or only grasps
        that already missed on this scene); in ``grasp_only``, no executable grasp.
    """
    # grasp_only grasps its best collision-free grasp whatever its quality; the other
    # modes keep Q_o* 0 as "no grasp worth taking" (they push, or the cycle ends).
    evaluation = io.evaluate(scene, include_zero_quality=params.decision == 'grasp_only')
    note = ''
    if misses is not None and evaluation.grasps:
        missed = misses.current(io, scene, params.moved_tolerance)
        keep = [i for i, g in enumerate(evaluation.grasps)
                if getattr(g, 'object_id', None) not in missed]
        if len(keep) < len(evaluation.grasps):
            note = (f'; skipped {len(evaluation.grasps) - len(keep)} grasps on objects '
                    f'{sorted(missed)} that missed on this unchanged scene')
            grasps = [evaluation.grasps[i] for i in keep]
            qualities = [evaluation.qualities[i] for i in keep]
            q = max((float(v) for v in qualities), default=0.0)
            evaluation = replace(evaluation, q_overall=q, grasps=grasps,
                                 qualities=qualities)
    if misses is not None and evaluation.grasps:
        earlier = misses.earlier(io, scene, params.miss_radius)
        on = np.array([getattr(g, 'object_id', None) in earlier for g in evaluation.grasps])
        if on.any():
            quality = np.asarray(evaluation.qualities, dtype=np.float64)
            rated = quality.copy()
            rated[on] = calibrated(quality[on], *params.retry_calibration)
            if not np.array_equal(rated, quality):   # the identity map changes nothing
                note += (f'; objects {sorted(earlier)} missed on an earlier scene: their '
                         f'grasps rated by the retry map')
                evaluation = replace(evaluation, q_overall=float(rated.max()),
                                     qualities=[float(v) for v in rated])
    choice, q, push = decide(io, scene, evaluation, params, counters)
    if note:
        choice = replace(choice, reason=choice.reason + note)
    if choice.action == 'push':
        ok, message = io.push(push)
        moved = None
        if ok:
            moved = scene_moved(io.centroids(scene), io.centroids(io.scene_after_push()),
                                params.moved_tolerance)
        counters.record_push(ok, moved)
        return StepResult('push', choice, q, push, ok, moved, message)
    if not evaluation.grasps:
        raise NothingToDo(f'nothing to do: no grasp found and no push available '
                          f'({choice.reason})')
    grasp = evaluation.grasps[best_grasp_index(evaluation.qualities)]
    retried = misses is not None and getattr(grasp, 'object_id', None) in misses.matched
    ok, message = io.grasp(grasp)
    counters.record_grasp(ok)
    if misses is not None:
        misses.record(io, scene, grasp, ok)
    return StepResult('grasp', choice, q, grasp, ok, None, message, retried)
