"""Bookkeeping of the cell cycle: counters, stop rules, grasp choice, will a push touch
its target (:func:`push_contact_points`), did it move anything (:func:`scene_moved`)?
And what the cycle reports on /diagnostics (:func:`cycle_health`).

rclpy-free; the node (:mod:`push_cell.cell_cycle_node`) calls these between its service
and action calls.
"""

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike
from push_core.health import ERROR, HealthMonitor, HealthReport, OK, STALE, WARN
from push_core.validation import check_points
from scipy.spatial import cKDTree


@dataclass
class CycleCounters:
    """What the cycle has done since it was started."""

    actions: int = 0
    picks: int = 0
    grasp_failures: int = 0
    pushes: int = 0
    pushes_without_motion: int = 0
    pushes_without_contact: int = 0
    failures: int = 0
    consecutive_failures: int = 0
    pushes_since_pick: int = 0
    ejected: int = 0

    def record_grasp(self, picked: bool) -> None:
        """A grasp was executed (``picked``: the object left the bin with the gripper)."""
        self.actions += 1
        if picked:
            self.picks += 1
            self.consecutive_failures = 0
            self.pushes_since_pick = 0
        else:
            self.grasp_failures += 1
            self._fail()

    def record_push(self, executed: bool, moved: bool | None = None) -> None:
        """A push was sent; ``moved`` (if known): some object moved (see :func:`scene_moved`).

        A push does not pick, so it never resets the consecutive failures; a push that
        was refused or failed adds to them and to the failures. An executed push that
        moved nothing adds to the consecutive failures only: the scene is unchanged, so
        the same push would be planned again, and the cycle must not repeat it for ever.
        """
        self.actions += 1
        if not executed:
            self._fail()
            return
        self.pushes += 1
        self.pushes_since_pick += 1
        if moved is False:
            self.pushes_without_motion += 1
            self.consecutive_failures += 1

    def record_push_without_contact(self) -> None:
        """A planned push whose swept pusher met none of its target's points was not sent
        (not an action: the cycle grasps instead, or ends with nothing to do)."""
        self.pushes_without_contact += 1

    def record_ejected(self, count: int) -> None:
        """``count`` objects left the bin during the last action without the gripper
        (thrown over a wall): a failed action however it was counted before (a pick of
        another object stays a pick; these objects are never picks)."""
        if int(count) < 0:
            raise ValueError(f'expected a count of ejected objects >= 0, got {count}')
        if count:
            self.ejected += int(count)
            self._fail()

    def _fail(self) -> None:
        self.failures += 1
        self.consecutive_failures += 1

    @property
    def picks_per_action(self) -> float:
        """Picks / all actions (pushes included); 0 before the first action."""
        return self.picks / self.actions if self.actions else 0.0


def stop_reason(counters: CycleCounters, n_objects: int, max_actions: int,
                max_consecutive_failures: int) -> str | None:
    """Why the cycle must stop now, or None to go on.

    ``n_objects``: objects in the latest scene (0 only when the bin was *seen* empty).
    """
    if n_objects == 0:
        return 'bin clear'
    if counters.actions >= max_actions:
        return f'{counters.actions} actions (max_actions {max_actions})'
    if counters.consecutive_failures >= max_consecutive_failures:
        return (f'{counters.consecutive_failures} consecutive failures '
                f'(max_consecutive_failures {max_consecutive_failures})')
    return None


def best_grasp_index(qualities: ArrayLike) -> int:
    """Index of the highest quality (the first of equals); ValueError when empty."""
    q = np.asarray(qualities, dtype=np.float64).reshape(-1)
    if q.size == 0:
        raise ValueError('expected at least one grasp, got none')
    if not np.all(np.isfinite(q)):
        raise ValueError(f'expected finite grasp qualities, got {q.tolist()}')
    return int(np.argmax(q))


def scene_moved(before: ArrayLike, after: ArrayLike, tolerance: float = 0.005) -> bool:
    """Did any object move by more than ``tolerance`` metres between two scenes?

    Parameters
    ----------
    before, after : (n, 3), (m, 3) float, metres, bin frame
        Object centroids of the scene before and after the push. Objects are matched to
        their nearest centroid in the other scene; a different count means something
        moved (objects merged, split or left the view).
    tolerance : float, metres
        Larger than the frame-to-frame jitter of segmented centroids.
    """
    a = check_points(before, 'centroids before')
    b = check_points(after, 'centroids after')
    if a.shape[0] != b.shape[0]:
        return True
    if a.shape[0] == 0:
        return False
    forward = cKDTree(b).query(a)[0]
    backward = cKDTree(a).query(b)[0]
    return bool(max(forward.max(), backward.max()) > tolerance)


def push_contact_points(points: ArrayLike, start: ArrayLike, end: ArrayLike,
                        pusher_size: ArrayLike) -> int:
    """How many of an object's observed points the pusher meets on its way start -> end.

    The pusher is the planner's box (``pusher_size`` = depth along the push, width
    across, height up from the tips; planner_node's ``pusher_size``) swept at the
    push's height: a point is met when, on the floor plane, it lies within the swept
    rectangle (from ``depth / 2`` behind ``start`` to ``depth / 2`` past ``end``,
    ``width / 2`` either side) and it is higher than the jaw tips (``start[2]``).
    Points above the pusher's top count too: a camera above the bin sees an object's
    top, and the object under it is what the jaws hit.

    Parameters
    ----------
    points : (n, 3) float, metres, bin frame
        The target's observed points (an ObjectCluster's ``points``).
    start, end : (3,) float, metres, bin frame
        The push (PushAction ``start``, ``end``; same z).
    pusher_size : (3,) float, metres

    Raises
    ------
    ValueError
        Points not (n, 3) finite, a start or end not finite 3-vectors, a non-positive
        pusher size.
    """
    p = check_points(points, 'target points')
    a = np.asarray(start, dtype=np.float64).reshape(-1)
    b = np.asarray(end, dtype=np.float64).reshape(-1)
    size = np.asarray(pusher_size, dtype=np.float64).reshape(-1)
    if a.shape != (3,) or b.shape != (3,) or not np.all(np.isfinite(np.r_[a, b])):
        raise ValueError(f'expected finite 3-vectors start and end, got {a.tolist()} and '
                         f'{b.tolist()}')
    if size.shape != (3,) or not np.all(np.isfinite(size)) or np.any(size <= 0.0):
        raise ValueError(f'expected pusher_size [depth, width, height] > 0, got '
                         f'{size.tolist()}')
    axis = b[:2] - a[:2]
    length = float(np.hypot(axis[0], axis[1]))
    direction = axis / length if length > 0.0 else np.array([1.0, 0.0])
    rel = p[:, :2] - a[:2]
    along = rel @ direction
    across = rel @ np.array([-direction[1], direction[0]])
    inside = ((along >= -0.5 * size[0]) & (along <= length + 0.5 * size[0])
              & (np.abs(across) <= 0.5 * size[1]) & (p[:, 2] > a[2]))
    return int(np.count_nonzero(inside))


#: Seconds the running cycle may wait for a scene before /diagnostics says STALE (at
#: most ``scene_timeout``, after which the cycle stops).
SCENE_STALE_AFTER = 5.0


def cycle_monitor() -> HealthMonitor:
    """The cycle's monitor: scenes are its input (rate, age, count); actions are what
    it processes, a failed action a refusal (WARN until an action succeeds). Never
    STALE by itself: :func:`cycle_health` decides that from the cycle's wait."""
    return HealthMonitor('scene', float('inf'), recent=None, stale_from='arrival')


def cycle_health(report: HealthReport, state: str, waiting: Optional[float],
                 stale_after: float, degraded: Sequence[str] = (),
                 fault: Optional[str] = None) -> HealthReport:
    """The cycle's /diagnostics status from its monitor's ``report``.

    First match: ERROR while the cycle is stopped by a ``fault`` (a node lost, a driver
    whose world was reset; until the next start); STALE while ``state`` is 'running' and
    the cycle has waited ``waiting`` seconds (> ``stale_after``) for a scene; WARN while
    something is ``degraded`` (waiting on a node, frames rejected, retrying: each
    message); WARN after a failed action (``last refusal`` = its message) until one
    succeeds; otherwise OK. An idle or stopped cycle, or one executing a motion, needs
    no scene and is not STALE.
    """
    values = tuple((k, f'{stale_after:g}' if k == 'stale after (s)' else v)
                   for k, v in report.values) + (
        ('state', state), ('degraded', '; '.join(degraded) or 'none'))
    if fault and state == 'stopped':
        return HealthReport(ERROR, f'cycle stopped: {fault}', values)
    if state == 'running' and waiting is not None and waiting > stale_after:
        also = f'; degraded: {"; ".join(degraded)}' if degraded else ''
        return HealthReport(STALE, f'no scene for {waiting:.1f} s while the cycle waits for '
                                   f'one (stale after {stale_after:g} s){also}', values)
    if degraded:
        return HealthReport(WARN, f'degraded: {"; ".join(degraded)}', values)
    if report.level == WARN:
        return HealthReport(WARN, f'last action failed: {dict(values)["last refusal"]}',
                            values)
    if report.level == OK:
        return HealthReport(OK, f'cycle {state}', values)
    return HealthReport(report.level, report.message, values)
