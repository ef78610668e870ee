"""push_perception.sanity: units, byte order and bin-floor checks."""

import re

import numpy as np
from push_perception import cloud, sanity
import pytest

CELL = (0.0, 0.0, 0.8, 1.0, 0.0, 0.0, 0.0)
BIN = (0.40, 0.30, 0.10)


def _floor_view(n=5000, seed=0):
    """Sensor-frame points of an empty bin's floor seen from 0.8 m (optical frame)."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-1, 1, (n, 2)) * [0.19, 0.14]
    # 180 deg about x: sensor (x, y, z) = (x_bin, -y_bin, 0.8 - z_bin)
    return np.column_stack([xy[:, 0], -xy[:, 1], 0.8 + rng.normal(0, 3e-4, n)])


def _columns(points):
    return tuple(np.asarray(points[:, k], dtype=np.float32) for k in range(3))


def test_metres_pass_millimetres_are_named():
    pts = _floor_view()
    assert sanity.scale_problem(pts, CELL, False) is None
    cause, message = sanity.scale_problem(pts * 1000, CELL, False)
    assert cause == 'units'
    assert re.match(r'cloud points are about 10[0-3]\d times farther from the sensor than '
                    r'the bin \(median 8\d\d\.\d, sensor_to_bin distance 0.8 m\)', message)
    assert 'the cloud is evidently in millimetres; expected metres' in message


def test_invalid_points_are_ignored_and_all_invalid_is_no_verdict():
    pts = _floor_view()
    pts[::3] = 0.0
    pts[1::3] = np.nan  # two thirds invalid, the rest metric
    assert sanity.scale_problem(pts, CELL, False) is None
    assert sanity.scale_problem(np.zeros((100, 3)), CELL, False) is None
    assert sanity.scale_problem(np.full((100, 3), np.nan), CELL, False) is None


def test_wrong_byte_order_is_told_from_garbage():
    pts = _floor_view().astype(np.float32)
    with np.errstate(invalid='ignore'):
        swapped = pts.byteswap().astype(np.float64)  # what a wrong is_bigendian reads
    cause, message = sanity.scale_problem(swapped, CELL, True)
    assert cause == 'byte_order'
    assert message.endswith('is_bigendian = True is probably wrong')
    garbage = np.full((200, 3), 1e30)
    cause, message = sanity.scale_problem(garbage, CELL, False)
    assert cause == 'values' and message.startswith('cloud coordinates are implausible (0 %')


def test_sample_points_bounds_the_sample():
    cols = tuple(np.arange(1032 * 772, dtype=np.float32).reshape(772, 1032) + k
                 for k in range(3))
    s = sanity.sample_points(cols)
    assert s.shape[1] == 3 and 1000 < s.shape[0] <= sanity.SAMPLE
    assert np.all(s[:, 1] - s[:, 0] == 1)  # x, y, z of the same points
    flat = sanity.sample_points(tuple(c.reshape(-1) for c in cols), size=100)
    assert flat.shape == (101, 3)  # every 7937th of 800k points


def test_floor_point_count():
    pts = _floor_view(5000)
    assert sanity.floor_point_count(_columns(pts), CELL, BIN, 0.01, 0.005) == 5000
    raised = pts.copy()
    raised[:, 2] -= 0.05  # 5 cm above the floor: not floor
    assert sanity.floor_point_count(_columns(raised), CELL, BIN, 0.01, 0.005) == 0
    outside = pts.copy()
    outside[:, 0] += 0.5  # beside the bin
    assert sanity.floor_point_count(_columns(outside), CELL, BIN, 0.01, 0.005) == 0
    zeros = np.zeros((10, 3))
    assert sanity.floor_point_count(_columns(zeros), (0, 0, 0, 0, 0, 0, 1), BIN, 0.01,
                                    0.005) == 0  # (0, 0, 0) is no return, never floor
    mixed = np.vstack([pts[:1000], raised[:500]])
    assert sanity.floor_point_count(_columns(mixed), CELL, BIN, 0.01, 0.005, chunk=64) == 1000


@pytest.mark.parametrize('big', [False, True])
def test_sample_of_a_real_layout(big):
    pts = _floor_view(3000).reshape(30, 100, 3)
    raw = cloud.pack_xyz(pts, is_bigendian=big)
    s = sanity.sample_points(cloud.xyz_columns(raw))
    assert sanity.scale_problem(s, CELL, big) is None
