"""Reliability bins, ECE and Brier score against hand-computed values."""

from grasp_quality import calibration
from grasp_quality.calibration import (brier_score, calibration_summary,
                                       expected_calibration_error, reliability_bins)
import numpy as np
import pytest

# Five grasps: bins [0.0, 0.1) holds 0.05 (fail); [0.2, 0.3) 0.25 (success);
# [0.9, 1.0] holds 0.9, 0.95 (both succeed) and 1.0 (fails; 1.0 falls in the last bin).
PRED = [0.05, 0.25, 0.9, 0.95, 1.0]
OUT = [0, 1, 1, 1, 0]


def test_bins_by_hand():
    bins = reliability_bins(PRED, OUT)
    assert [b['n'] for b in bins] == [1, 0, 1, 0, 0, 0, 0, 0, 0, 3]
    assert bins[0] == {'lo': 0.0, 'hi': 0.1, 'n': 1, 'mean_predicted': 0.05,
                       'success_rate': 0.0}
    assert bins[2]['mean_predicted'] == pytest.approx(0.25)
    assert bins[2]['success_rate'] == 1.0
    assert bins[9]['mean_predicted'] == pytest.approx(0.95)
    assert bins[9]['success_rate'] == pytest.approx(2 / 3)
    assert np.isnan(bins[1]['mean_predicted']) and np.isnan(bins[1]['success_rate'])
    assert bins[9]['hi'] == 1.0


def test_ece_and_brier_by_hand():
    # ECE = 1/5 |0.05 - 0| + 1/5 |0.25 - 1| + 3/5 |0.95 - 2/3|
    #     = 0.01 + 0.15 + 0.17 = 0.33
    assert expected_calibration_error(PRED, OUT) == pytest.approx(0.33)
    # Brier = (0.05^2 + 0.75^2 + 0.1^2 + 0.05^2 + 1) / 5 = 1.5775 / 5
    assert brier_score(PRED, OUT) == pytest.approx(0.3155)
    # Two bins: [0, 0.5) holds 0.05, 0.25 (mean 0.15, rate 0.5), [0.5, 1] the rest.
    assert expected_calibration_error(PRED, OUT, 2) == pytest.approx(
        0.4 * 0.35 + 0.6 * (0.95 - 2 / 3))


def test_perfectly_calibrated_and_certain_predictions():
    assert expected_calibration_error([0.0, 1.0, 1.0], [0, 1, 1]) == 0.0
    assert brier_score([0.0, 1.0], [False, True]) == 0.0
    # A constant 0.5 for a 50 % success rate: calibrated, Brier 0.25.
    assert expected_calibration_error([0.5] * 4, [0, 1, 0, 1]) == 0.0
    assert brier_score([0.5] * 4, [0, 1, 0, 1]) == pytest.approx(0.25)


def test_summary_is_json_ready():
    s = calibration_summary(PRED, OUT)
    assert s['n'] == 5 and s['success_rate'] == pytest.approx(0.6)
    assert s['ece'] == pytest.approx(0.33) and s['brier'] == pytest.approx(0.3155)
    assert s['bins'][1]['mean_predicted'] is None and s['bins'][1]['n'] == 0
    assert len(s['bins']) == 10


@pytest.mark.parametrize('p, o, match', [
    ([0.5, 0.2], [1], 'as many outcomes'),
    ([], [], 'at least one'),
    ([1.2], [1], r'in \[0, 1\]'),
    ([np.nan], [1], r'in \[0, 1\]'),
    ([0.5], [0.5], 'outcomes 0 or 1'),
])
def test_bad_input_is_refused(p, o, match):
    with pytest.raises(ValueError, match=match):
        brier_score(p, o)


def test_bad_bin_count_is_refused():
    with pytest.raises(ValueError, match='n_bins'):
        reliability_bins(PRED, OUT, 0)


def test_isotonic_map_pools_violators_into_increasing_knots():
    # Sorted by prediction the outcomes are 0 1 0 1 1 1: blocks {0.1}, {0.2, 0.3}
    # (rate 1/2, pooled), {0.4, 0.5, 0.6}.
    x, y = calibration.isotonic_map([0.1, 0.2, 0.3, 0.4, 0.5, 0.6], [0, 1, 0, 1, 1, 1],
                                    min_block=1)
    assert x == pytest.approx((0.1, 0.25, 0.5)) and y == pytest.approx((0.0, 0.5, 1.0))


def test_isotonic_map_merges_blocks_smaller_than_min_block():
    x, y = calibration.isotonic_map([0.1, 0.2, 0.3, 0.4], [0, 1, 1, 1], min_block=2)
    assert len(x) == 2 and x == pytest.approx((0.15, 0.35)) and y == pytest.approx((0.5, 1.0))


def test_isotonic_map_pools_blocks_whose_rounded_knots_coincide():
    """Two blocks whose mean predictions differ below the knots' 6 decimals: pooled,
    so the map is one its own check accepts."""
    p = [0.3] * 10 + [0.3000004] * 10 + [0.9] * 10
    o = [0] * 10 + [1] * 5 + [0] * 5 + [1] * 10
    x, y = calibration.isotonic_map(p, o)
    calibration.check_calibration_map(x, y)
    assert x == (0.3, 0.9) and y == pytest.approx((0.25, 1.0))


def test_calibrated_interpolates_clamps_and_keeps_no_grasp_at_zero():
    out = calibration.calibrated([0.0, 0.05, 0.2, 0.35, 0.9], (0.1, 0.3, 0.5), (0.2, 0.4, 0.8))
    assert out == pytest.approx([0.0, 0.2, 0.3, 0.5, 0.8])


def test_a_fitted_map_calibrates_an_overconfident_quality():
    rng = np.random.default_rng(7)
    q = rng.random(2000)
    y = (rng.random(2000) < q ** 2).astype(float)      # success rate q^2 < q
    x_k, y_k = calibration.isotonic_map(q, y)
    assert calibration.expected_calibration_error(q, y) > 0.1
    assert calibration.expected_calibration_error(calibration.calibrated(q, x_k, y_k),
                                                  y) < 0.03


@pytest.mark.parametrize('x, y, match', [
    ((0.1, 0.2), (0.5,), 'as many'),
    ((), (), 'as many'),
    ((0.2, 0.1), (0.1, 0.2), 'strictly increasing'),
    ((0.1, 0.2), (0.3, 0.2), 'strictly increasing'),
    ((0.1, 1.2), (0.1, 0.2), r'in \[0, 1\]'),
])
def test_bad_calibration_maps_are_refused(x, y, match):
    with pytest.raises(ValueError, match=match):
        calibration.calibrated([0.5], x, y)


def test_logistic_fit_recovers_the_coefficients_in_the_features_units():
    rng = np.random.default_rng(0)
    x = np.column_stack([rng.normal(0.03, 0.01, 20000), rng.normal(5.0, 2.0, 20000)])
    z = -1.0 + 60.0 * x[:, 0] - 0.3 * x[:, 1]
    y = (rng.random(20000) < 1.0 / (1.0 + np.exp(-z))).astype(float)
    b, w = calibration.logistic_fit(x, y, l2=0.0)
    assert b == pytest.approx(-1.0, abs=0.15)
    assert w == pytest.approx([60.0, -0.3], rel=0.1)
    np.testing.assert_allclose(calibration.logistic(x[:3], b, w),
                               1.0 / (1.0 + np.exp(-(b + x[:3] @ w))))


def test_separable_data_stay_finite_with_the_penalty():
    x = np.array([[0.0], [1.0], [2.0], [3.0]])
    b, w = calibration.logistic_fit(x, [0, 0, 1, 1], l2=0.01)
    assert np.isfinite(b) and np.isfinite(w).all() and w[0] > 0.0


def test_grouped_cv_never_scores_a_group_with_a_model_that_saw_it():
    # Groups 0 and 1: success rises with x. Group 2, ten times larger, reversed: a fit
    # on all three falls with x; group 2 left out, the others' fit rises.
    x = np.array([0.0, 1.0, 0.0, 1.0] + [0.0, 1.0] * 10)[:, None]
    y = [0, 1, 0, 1] + [1, 0] * 10
    groups = [0, 0, 1, 1] + [2] * 20
    _, w_all = calibration.logistic_fit(x, y)
    assert w_all[0] < 0.0
    p = calibration.grouped_cv_logistic(x, y, groups, folds=3, rng=np.random.default_rng(0))
    assert p.shape == (24,)
    assert p[5] > p[4] and p[1] < p[0] and p[3] < p[2]


@pytest.mark.parametrize('x, y, match', [
    (np.zeros(4), [0, 1, 0, 1], r'shape \(n, k\)'),
    (np.array([[np.nan], [1.0]]), [0, 1], 'finite'),
    (np.ones((4, 1)), [0, 1, 0, 1], 'constant columns'),
    (np.arange(4.0)[:, None], [0, 2, 0, 1], 'outcomes 0 or 1'),
])
def test_bad_logistic_input_is_refused(x, y, match):
    with pytest.raises(ValueError, match=match):
        calibration.logistic_fit(x, y)


def test_grouped_cv_refuses_too_many_folds():
    with pytest.raises(ValueError, match='folds <= 3 groups'):
        calibration.grouped_cv_logistic(np.arange(6.0)[:, None], [0, 1] * 3,
                                        [0, 0, 1, 1, 2, 2], folds=4)
