"""push_cell.decision: Algorithm 1's threshold and Section III's two-step value."""

from push_cell.decision import after_planning, before_planning, grasp_value
import pytest


def test_threshold_mode_grasps_above_and_considers_a_push_at_or_below():
    assert before_planning(0.51, 'threshold', 0.5).action == 'grasp'
    assert before_planning(0.50, 'threshold', 0.5).action == 'consider_push'
    assert before_planning(0.0, 'threshold', 0.5).action == 'consider_push'
    assert after_planning(0.2, 'threshold', True).action == 'push'
    fallback = after_planning(0.2, 'threshold', False, why_not='no collision-free push')
    assert fallback.action == 'grasp'
    assert 'no collision-free push' in fallback.reason


def test_value_mode_compares_psi_p_with_twice_the_quality_now():
    assert grasp_value(0.3) == pytest.approx(0.6)
    # 2 Q_o* >= 1: no predicted Q_o* (at most 1) can be worth the push; no planning.
    assert before_planning(0.5, 'value', 0.5).action == 'grasp'
    assert before_planning(0.49, 'value', 0.5).action == 'consider_push'
    assert after_planning(0.3, 'value', True, 0.61).action == 'push'
    assert after_planning(0.3, 'value', True, 0.60).action == 'grasp'  # Psi_p == Psi_g
    assert after_planning(0.0, 'value', True, 0.01).action == 'push'
    assert after_planning(0.3, 'value', False, None, 'refused').action == 'grasp'


def test_errors():
    with pytest.raises(ValueError, match=r'expected Q_o\* in \[0, 1\], got 1.5'):
        before_planning(1.5, 'threshold', 0.5)
    with pytest.raises(ValueError, match='expected decision mode in'):
        before_planning(0.2, 'coin', 0.5)
    with pytest.raises(ValueError, match='value mode needs the predicted'):
        after_planning(0.2, 'value', True)
    with pytest.raises(ValueError, match=r'expected predicted Q_o\* in \[0, 1\]'):
        after_planning(0.2, 'value', True, float('nan'))
    with pytest.raises(ValueError, match='expected quality_threshold in'):
        before_planning(0.2, 'threshold', -0.1)
