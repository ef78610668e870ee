"""push_core.validation: check_* validators (shapes, finiteness, ranges, no mutation)."""

import numpy as np
from push_core import constants
from push_core.validation import (check_bin_size, check_non_negative, check_points,
                                  check_positive, check_vector)
import pytest


def test_check_points():
    assert check_points([]).shape == (0, 3)
    assert check_points([[1, 2, 3]]).dtype == np.float64
    f32 = np.zeros((4, 3), dtype=np.float32)
    assert check_points(f32).dtype == np.float64
    assert check_points(f32, keep_float32=True) is f32
    nan = np.array([[0.0, 0.0, np.nan]])
    assert check_points(nan, finite=False).shape == (1, 3)
    with pytest.raises(ValueError, match=r'expected points of shape \(n, 3\), got shape \(2, 2\)'):
        check_points(np.zeros((2, 2)))
    with pytest.raises(ValueError, match='expected finite points, got 1 NaN/inf'):
        check_points([[0, 0, np.inf]])
    with pytest.raises(ValueError, match='expected at least 2 points, got 1'):
        check_points([[0, 0, 0]], min_count=2)


def test_check_vector_and_bin_size():
    with pytest.raises(ValueError, match=r'expected v of shape \(3,\), got shape \(2,\)'):
        check_vector([1, 2], 3, 'v')
    with pytest.raises(ValueError, match=r'expected finite v, got \[1.0, nan\]'):
        check_vector([1, np.nan], 2, 'v')
    vec = np.array([1.0, 2.0])
    assert check_vector(vec, 2, 'v') is not vec
    for bad in ([0.4, 0.0, 0.1], [0.4, 0.3], [0.4, np.inf, 0.1]):
        with pytest.raises(ValueError, match='expected bin_size .* finite positive'):
            check_bin_size(bad)
    np.testing.assert_array_equal(check_bin_size(constants.DEFAULT_BIN_SIZE), [0.4, 0.3, 0.1])


def test_check_positive_and_non_negative():
    assert check_positive(0.0, 'x', allow_zero=True) == 0.0
    assert check_non_negative(0.0, 'x') == 0.0
    assert check_positive(2, 'x') == 2.0
    with pytest.raises(ValueError, match='expected x > 0, got nan'):
        check_positive(float('nan'), 'x')
    with pytest.raises(ValueError, match='expected x > 0, got 0'):
        check_positive(0, 'x')
    with pytest.raises(ValueError, match=r'expected y >= 0, got -1'):
        check_non_negative(-1, 'y')
