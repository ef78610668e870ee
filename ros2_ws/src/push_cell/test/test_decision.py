"""push_cell.decision: Algorithm 1's threshold and Section III's value rule, calibrated."""

from push_cell.decision import (after_planning, before_planning, best_push_chance,
                                IDENTITY_CALIBRATION, PUSH_CALIBRATION, push_pick_chance)
import pytest

#: A map with known answers: 0.5 -> 0.1, 0.9 -> 0.2, 1.0 -> 0.6 (linear between).
MAP = ((0.5, 0.9, 1.0), (0.1, 0.2, 0.6))


def test_threshold_mode_grasps_above_and_considers_a_push_at_or_below():
    assert before_planning(0.51, 'threshold', 0.5).action == 'grasp'
    assert before_planning(0.50, 'threshold', 0.5).action == 'consider_push'
    assert before_planning(0.0, 'threshold', 0.5).action == 'consider_push'
    assert after_planning(0.2, 'threshold', True).action == 'push'
    fallback = after_planning(0.2, 'threshold', False, why_not='no collision-free push')
    assert fallback.action == 'grasp'
    assert 'no collision-free push' in fallback.reason


def test_push_pick_chance_follows_the_map_between_and_beyond_its_knots():
    assert push_pick_chance(0.9, MAP) == pytest.approx(0.2, abs=1e-12)
    assert push_pick_chance(0.7, MAP) == pytest.approx(0.15, abs=1e-12)
    assert push_pick_chance(0.95, MAP) == pytest.approx(0.4, abs=1e-12)
    assert push_pick_chance(0.2, MAP) == pytest.approx(0.1, abs=1e-12)   # below: first knot
    assert push_pick_chance(0.0, MAP) == 0.0                             # no grasp predicted
    assert push_pick_chance(0.37, IDENTITY_CALIBRATION) == pytest.approx(0.37, abs=1e-12)
    assert best_push_chance(MAP) == pytest.approx(0.6)


def test_a_push_predicted_high_that_calibrates_low_loses_to_a_fair_grasp():
    # Predicted 0.9, calibrated 0.2: a grasp of 0.5 now is likelier to pick.
    assert after_planning(0.5, 'value', True, 0.9, calibration=MAP).action == 'grasp'
    # Uncalibrated, the same push would have won.
    assert after_planning(0.5, 'value', True, 0.9,
                          calibration=IDENTITY_CALIBRATION).action == 'push'
    # Against a worse grasp (0.15) the calibrated 0.2 wins; a tie grasps.
    assert after_planning(0.15, 'value', True, 0.9, calibration=MAP).action == 'push'
    assert after_planning(0.2, 'value', True, 0.9, calibration=MAP).action == 'grasp'
    # No grasp at all (Q_o* 0): any push with a positive prediction is made.
    assert after_planning(0.0, 'value', True, 0.01, calibration=MAP).action == 'push'
    assert after_planning(0.0, 'value', True, 0.0, calibration=MAP).action == 'grasp'
    assert after_planning(0.3, 'value', False, None, 'refused', MAP).action == 'grasp'


def test_value_mode_plans_a_push_only_below_the_best_calibrated_chance():
    assert before_planning(0.6, 'value', 0.5, MAP).action == 'grasp'
    assert before_planning(0.59, 'value', 0.5, MAP).action == 'consider_push'
    assert before_planning(0.99, 'value', 0.5, IDENTITY_CALIBRATION).action == 'consider_push'
    assert before_planning(1.0, 'value', 0.5, IDENTITY_CALIBRATION).action == 'grasp'


def test_the_fitted_default_pushes_only_when_a_grasp_is_unlikelier_than_0_26():
    # The committed map pools every push at 0.261: the cell pushes only on heaps whose
    # best grasp is below that.
    chance = best_push_chance(PUSH_CALIBRATION)
    assert chance == pytest.approx(0.261364)
    assert push_pick_chance(0.9375) == pytest.approx(chance)
    assert push_pick_chance(0.75) == pytest.approx(chance)
    assert before_planning(0.27, 'value', 0.5).action == 'grasp'
    assert before_planning(0.2614, 'value', 0.5).action == 'grasp'
    assert before_planning(0.26, 'value', 0.5).action == 'consider_push'
    assert after_planning(0.0, 'value', True, 0.9375).action == 'push'
    assert after_planning(0.27, 'value', True, 1.0).action == 'grasp'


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
    with pytest.raises(ValueError, match='expected strictly increasing qualities'):
        before_planning(0.2, 'value', 0.5, ((0.5, 0.5), (0.1, 0.2)))
    with pytest.raises(ValueError, match=r'expected calibration knots in \[0, 1\]'):
        push_pick_chance(0.5, ((0.5,), (1.2,)))
