"""Grasp or push: the paper's rules (Section III and Algorithm 1), rclpy-free.

Two decision modes, both over the best robust grasp quality of the current scene,
``Q_o* = max(Q_j*, Q_s*)`` (and ``grasp_only``, the baseline without pushing: always
grasp):

- ``threshold`` (Algorithm 1): grasp when ``Q_o* > quality_threshold``, otherwise push
  (when a push is available; a heap without one is grasped anyway).
- ``value`` (Section III, the two-step reward): push when the expected reward over two
  steps is higher for a push than for a grasp, ``Psi_p > Psi_g``, with
  ``Psi_p ~ Q(u*_g,1, x_p,1)`` the predicted Q_o* after the push and
  ``Psi_g ~ R(u_g,0) + Q(u*_g,1, x_g,1)``. A grasp now is expected to earn ``Q_o*``;
  the heap after it is approximated by the heap now (after a miss it barely changed,
  after a pick the next best grasp is unknown), so ``Psi_g ~ 2 Q_o*``. A push can
  therefore only pay when ``Q_o* < 1/2``, and the prediction ``Psi_p`` must come from
  a policy whose push score *is* a predicted Q_o* (:data:`PREDICTIVE_POLICIES`).
"""

from dataclasses import dataclass

#: Decision modes of the cell cycle.
DECISION_MODES = ('threshold', 'value', 'grasp_only')

#: Policies whose ``PushAction.score`` is the Q_o* they predict after their push.
PREDICTIVE_POLICIES = ('sim_lookahead', 'quality_lookahead')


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


def grasp_value(q_overall: float) -> float:
    """``Psi_g ~ 2 Q_o*``: expected picks over two steps when grasping now (Section III)."""
    return 2.0 * check_quality(q_overall)


def before_planning(q_overall: float, mode: str, quality_threshold: float) -> Decision:
    """Decide from the scene's quality alone whether a push is worth planning.

    Returns ``Decision('grasp', ...)`` when no push can be better, else
    ``Decision('consider_push', ...)`` (plan one, then :func:`after_planning`).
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
        if grasp_value(q) >= 1.0:
            return Decision('grasp', f'Psi_g = 2 Q_o* = {grasp_value(q):.3f} >= 1: '
                            'no push can predict more')
        return Decision('consider_push', f'Psi_g = 2 Q_o* = {grasp_value(q):.3f} < 1')
    raise ValueError(f'expected decision mode in {DECISION_MODES}, got {mode!r}')


def after_planning(q_overall: float, mode: str, push_found: bool,
                   predicted_quality: float | None = None, why_not: str = '') -> Decision:
    """Push or grasp once a push was planned (or not: ``push_found`` false, ``why_not``).

    ``predicted_quality`` is the planner's predicted Q_o* after the push (value mode).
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
    psi_p = check_quality(predicted_quality, 'predicted Q_o*')
    psi_g = grasp_value(q)
    if psi_p > psi_g:
        return Decision('push', f'Psi_p {psi_p:.3f} > Psi_g {psi_g:.3f}')
    return Decision('grasp', f'Psi_p {psi_p:.3f} <= Psi_g {psi_g:.3f}')
