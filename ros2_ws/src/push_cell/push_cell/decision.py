"""Grasp or push: the paper's rules (Section III and Algorithm 1), rclpy-free.

Two decision modes, both over the best robust grasp quality of the current scene,
``Q_o* = max(Q_j*, Q_s*)`` (and ``grasp_only``, the baseline without pushing: always
grasp):

- ``threshold`` (Algorithm 1): grasp when ``Q_o* > quality_threshold``, otherwise push
  (when a push is available; a heap without one is grasped anyway).
- ``value`` (Section III's rule, ``Psi_p > Psi_g``, with both sides as pick chances):
  push when the chance that the action after the push picks is higher than the chance
  that a grasp now picks. ``Psi_g`` is ``Q_o*`` itself: on observed input the grasp
  quality is a calibrated success probability (grasp_quality's isotonic maps).
  ``Psi_p`` is the planner's predicted Q_o* after the push (a policy of
  :data:`PREDICTIVE_POLICIES`) mapped through :data:`PUSH_CALIBRATION`, an isotonic map
  fitted on executed pushes and whether the next action picked: the raw prediction
  (mean 0.94) was followed by a pick after only 0.26 of 88 pushes (issue 26,
  docs/results/clutter_removal/push_calibration/calibration.json). Planning is skipped
  when ``Q_o*`` is at or above the map's highest chance: no push can then win.
"""

from dataclasses import dataclass

from grasp_quality.calibration import calibrated, check_calibration_map, IDENTITY_MAP

#: Decision modes of the cell cycle.
DECISION_MODES = ('threshold', 'value', 'grasp_only')

#: Policies whose ``PushAction.score`` is the Q_o* they predict after their push.
PREDICTIVE_POLICIES = ('sim_lookahead', 'quality_lookahead')

#: Monotone map (knots_x, knots_y) of the predicted Q_o* after a push to the chance that
#: the next action picks (``CycleParams.push_calibration_predicted`` / ``_picked``):
#: isotonic regression (:func:`grasp_quality.calibration.isotonic_map`, blocks of >= 10)
#: on the 88 executed pushes of ``value:sim_lookahead`` on the 60 hard heaps of seed 26
#: (docs/results/clutter_removal/push_calibration/calibration.json). The predictions do
#: not rank the pushes (AUC 0.50), so the map pools them into one knot: a push, whatever
#: its prediction, is followed by a pick 0.26 of the time.
PUSH_CALIBRATION = ((0.9375,), (0.261364,))

#: No calibration: the raw prediction is taken as the pick chance.
IDENTITY_CALIBRATION = IDENTITY_MAP


@dataclass(frozen=True)
class Decision:
    """What to do next and why (``action`` is 'grasp', 'push' or 'consider_push')."""

    action: str
    reason: str


def check_quality(value: float, name: str = 'Q_o*') -> float:
    """Return ``value`` as a float in [0, 1]; raise ValueError otherwise."""
    q = float(value)
    if not 0.0 <= q <= 1.0:
        raise ValueError(f'expected {name} in [0, 1], got {value!r}')
    return q


def push_pick_chance(predicted_quality: float,
                     calibration: tuple = PUSH_CALIBRATION) -> float:
    """Calibrated ``Psi_p``: the chance that the action after a push predicted to leave
    ``Q_o* = predicted_quality`` picks (``calibration`` = (knots_x, knots_y); linear
    between knots, constant beyond; a prediction of 0 stays 0)."""
    q = check_quality(predicted_quality, 'predicted Q_o*')
    return float(calibrated(q, *calibration))


def best_push_chance(calibration: tuple = PUSH_CALIBRATION) -> float:
    """The highest pick chance any push can be given by ``calibration``."""
    return float(check_calibration_map(*calibration)[1].max())


def before_planning(q_overall: float, mode: str, quality_threshold: float,
                    calibration: tuple = PUSH_CALIBRATION) -> Decision:
    """Decide from the scene's quality alone whether a push is worth planning.

    Returns ``Decision('grasp', ...)`` when no push can be better, else
    ``Decision('consider_push', ...)`` (plan one, then :func:`after_planning`).
    ``calibration`` is value mode's map of the predicted Q_o* after a push.
    """
    q = check_quality(q_overall)
    if mode == 'grasp_only':
        return Decision('grasp', f'grasp_only: Q_o* {q:.3f}, never push')
    if mode == 'threshold':
        threshold = check_quality(quality_threshold, 'quality_threshold')
        if q > threshold:
            return Decision('grasp', f'Q_o* {q:.3f} > threshold {threshold:.3f}')
        return Decision('consider_push', f'Q_o* {q:.3f} <= threshold {threshold:.3f}')
    if mode == 'value':
        best = best_push_chance(calibration)
        if q >= best:
            return Decision('grasp', f'Psi_g = Q_o* {q:.3f} >= {best:.3f}, the highest '
                            'calibrated Psi_p: no push can be likelier to lead to a pick')
        return Decision('consider_push', f'Psi_g = Q_o* {q:.3f} < {best:.3f}')
    raise ValueError(f'expected decision mode in {DECISION_MODES}, got {mode!r}')


def after_planning(q_overall: float, mode: str, push_found: bool,
                   predicted_quality: float | None = None, why_not: str = '',
                   calibration: tuple = PUSH_CALIBRATION) -> Decision:
    """Push or grasp once a push was planned (or not: ``push_found`` false, ``why_not``).

    ``predicted_quality`` is the planner's predicted Q_o* after the push (value mode),
    mapped by ``calibration`` to ``Psi_p`` (:func:`push_pick_chance`); the push is made
    when ``Psi_p > Psi_g = Q_o*``.
    """
    q = check_quality(q_overall)
    if not push_found:
        return Decision('grasp', f'no push available ({why_not or "planner refused"}); '
                        f'grasping at Q_o* {q:.3f}')
    if mode == 'threshold':
        return Decision('push', f'Q_o* {q:.3f} at or below the threshold')
    if mode != 'value':
        raise ValueError(f'expected decision mode in {DECISION_MODES}, got {mode!r}')
    if predicted_quality is None:
        raise ValueError('value mode needs the predicted Q_o* after the push')
    raw = check_quality(predicted_quality, 'predicted Q_o*')
    psi_p = push_pick_chance(raw, calibration)
    if psi_p > q:
        return Decision('push', f'Psi_p {psi_p:.3f} (predicted Q_o* {raw:.3f}) > '
                        f'Psi_g {q:.3f}')
    return Decision('grasp', f'Psi_p {psi_p:.3f} (predicted Q_o* {raw:.3f}) <= '
                    f'Psi_g {q:.3f}')
