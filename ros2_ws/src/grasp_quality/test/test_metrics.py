from grasp_quality.metrics import (mean_object_separation, push_metrics, quality_gain,
                                   separation_gain, wall_distances)
import numpy as np
import pytest

BIN = (0.40, 0.30, 0.10)


def test_wall_distance_nearest_wall_and_outside():
    d = wall_distances([[0, 0, 0.01], [0.15, 0.0, 0], [0.0, -0.14, 0], [0.3, 0, 0]], BIN)
    np.testing.assert_allclose(d, [0.15, 0.05, 0.01, 0.0], atol=1e-12)


def test_separation_by_hand():
    c = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]])
    pairs = 0.1 + 0.1 + np.sqrt(0.02)
    walls = 0.15 + 0.1 + 0.05
    assert mean_object_separation(c, BIN) == pytest.approx((pairs + walls) / (3 + 3),
                                                           abs=1e-12)


def test_degenerate_cases():
    assert mean_object_separation(np.zeros((0, 3)), BIN) == 0.0
    assert mean_object_separation([[0.1, 0.0, 0.02]], BIN) == pytest.approx(0.1)
    assert separation_gain(0.0, 0.0) == 0.0
    assert separation_gain(0.0, 0.05) == 1.0
    assert separation_gain(0.1, 0.05) == pytest.approx(-0.5)


def test_gains_and_bad_input():
    assert quality_gain(0.2, 0.9) == pytest.approx(0.7)
    with pytest.raises(ValueError, match='expected Q1 in'):
        quality_gain(0.2, 1.5)
    with pytest.raises(ValueError, match='expected D0 >= 0'):
        separation_gain(-1.0, 0.0)
    with pytest.raises(ValueError, match='expected centroids of shape'):
        mean_object_separation(np.zeros((3, 4)), BIN)
    with pytest.raises(ValueError, match='expected finite centroids'):
        mean_object_separation([[np.nan, 0, 0]], BIN)


def test_push_metrics_from_results():
    class Q:
        def __init__(self, j, s):
            self.q_jaw, self.q_suction, self.q_overall = j, s, max(j, s)

    m = push_metrics([[0.19, 0.14, 0]], [[0.0, 0.0, 0]], Q(0.0, 0.3), Q(0.95, 0.4), BIN)
    assert m.separation_gain == pytest.approx((0.15 - 0.01) / 0.15)
    assert (m.parallel_jaw_gain, m.suction_gain) == pytest.approx((0.95, 0.1))
    assert m.overall_gain == pytest.approx(0.65)
