"""push_core.frames: poses, a_T_b transforms, one convention."""

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
from push_core.frames import (check_point, check_pose, check_transform, invert_transform,
                              matrix_from_pose, matrix_from_quaternion, pose_from_matrix,
                              transform_points)
import pytest
from scipy.spatial.transform import Rotation


def test_cell_pose_maps_optical_axis_down():
    bin_T_sensor = matrix_from_pose([0, 0, 0.8, 1, 0, 0, 0])
    # 0.8 m ahead of the camera (optical z) is the floor centre; x right stays x.
    assert_allclose(transform_points(bin_T_sensor, [[0, 0, 0.8], [0.1, 0.2, 0.7]]),
                    [[0, 0, 0], [0.1, -0.2, 0.1]], atol=1e-12)


def test_matches_scipy_on_random_poses():
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.normal(size=4)
        t = rng.normal(size=3)
        pts = rng.normal(size=(50, 3))
        expected = Rotation.from_quat(q).apply(pts) + t
        a_T_b = matrix_from_pose(np.r_[t, q * 3.0])
        assert_allclose(transform_points(a_T_b, pts), expected, atol=1e-12)
        assert_allclose(matrix_from_quaternion(q), Rotation.from_quat(q).as_matrix(),
                        atol=1e-12)
        assert_allclose(transform_points(invert_transform(a_T_b), expected), pts, atol=1e-12)
        back = matrix_from_pose(pose_from_matrix(a_T_b))
        assert_allclose(back, a_T_b, atol=1e-12)


def test_float32_stays_float32_within_a_micrometre():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1, 1, (1000, 3))
    a_T_b = matrix_from_pose(np.r_[0.1, 0.2, 0.8, rng.normal(size=4)])
    out32 = transform_points(a_T_b, pts.astype(np.float32))
    assert out32.dtype == np.float32
    assert_allclose(out32, transform_points(a_T_b, pts.astype(np.float32).astype(np.float64)),
                    atol=1e-6)
    assert transform_points(a_T_b, pts.astype(np.int64)).dtype == np.float64
    assert transform_points(a_T_b, np.zeros((2, 4, 3))).shape == (2, 4, 3)
    assert transform_points(a_T_b, np.zeros(3)).shape == (3,)


def test_validators_never_modify_their_input():
    pose = np.array([1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 2.0])
    out = check_pose(pose)
    assert_array_equal(out[3:], [0, 0, 0, 1])
    assert_array_equal(pose, [1, 2, 3, 0, 0, 0, 2])
    point = np.array([1.0, 2.0, 3.0])
    assert check_point(point) is not point
    mat = np.eye(4)
    assert check_transform(mat) is not mat


def test_errors():
    with pytest.raises(ValueError, match=r'expected pose of shape \(7,\) .*got shape \(6,\)'):
        check_pose(np.zeros(6))
    with pytest.raises(ValueError, match='expected a non-zero quaternion in pose'):
        check_pose([0, 0, 0, 0, 0, 0, 0])
    with pytest.raises(ValueError, match='expected finite sensor_to_bin'):
        check_pose([0, 0, np.nan, 0, 0, 0, 1], 'sensor_to_bin')
    with pytest.raises(ValueError, match=r'expected \(\.\.\., 3\) points'):
        transform_points(np.eye(4), np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r'expected a_T_b of shape \(4, 4\)'):
        transform_points([0, 0, 0, 0, 0, 0, 1], np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r'expected quaternion of shape \(4,\)'):
        matrix_from_quaternion([1, 0, 0])
    with pytest.raises(ValueError, match='expected a finite non-zero quaternion'):
        matrix_from_quaternion([0, 0, 0, 0])
    with pytest.raises(ValueError, match=r'expected tcp of shape \(3,\)'):
        check_point([1, 2], 'tcp')
    with pytest.raises(ValueError, match='expected finite tcp'):
        check_point([1, 2, np.inf], 'tcp')
    with pytest.raises(ValueError, match=r'expected a finite \(4, 4\) pose'):
        check_transform(np.eye(3), 'pose')
    with pytest.raises(ValueError, match='expected a rigid transform as pose'):
        check_transform(np.diag([1.0, 1.0, -1.0, 1.0]), 'pose')
    with pytest.raises(ValueError, match=r'expected a \(4, 4\) matrix'):
        invert_transform(np.eye(3))
    with pytest.raises(ValueError, match=r'expected a \(4, 4\) matrix'):
        pose_from_matrix(np.eye(3))
