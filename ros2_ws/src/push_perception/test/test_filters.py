"""push_perception.filters: bin crop, floor/wall removal, floor refit, voxels."""

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
from push_perception.filters import (fit_floor_plane, height_above_plane,
                                     interior_mask, interior_mask_columns, voxel_downsample)
import pytest

BIN = (0.4, 0.3, 0.1)


def test_interior_mask_margins_and_corners():
    pts = np.array([
        [0, 0, 0.05],          # inside
        [0, 0, 0.004],         # floor (below 5 mm)
        [0, 0, 0.006],         # object base just above the floor margin
        [0.198, 0, 0.05],      # within 5 mm of the +x wall
        [0.194, 0.144, 0.05],  # corner, inside both margins
        [0.21, 0, 0.05],       # outside the bin
        [0, 0, 0.11],          # above the walls
        [np.nan, 0, 0.05],     # NaN fails every comparison
        [0, -0.149, 0.05],     # within 5 mm of the -y wall
    ])
    mask = interior_mask(pts, BIN, floor_margin=0.005, wall_margin=0.005)
    assert_array_equal(mask, [True, False, True, False, True, False, False, False, False])
    assert interior_mask(pts, BIN).sum() == 6  # no margins: only outside/above/NaN go
    cols = (pts[:, 0], pts[:, 1], pts[:, 2])
    assert_array_equal(interior_mask_columns(*cols, BIN, 0.005, 0.005), mask)
    # floor_height decides the floor; z still decides the wall top.
    height = np.full(len(pts), 0.05)
    assert_array_equal(interior_mask_columns(*cols, BIN, 0.005, 0.005, height),
                       interior_mask(pts, BIN, 0.005, 0.005, height))
    assert interior_mask_columns(*cols, BIN, 0.005, 0.005, height)[1]


def test_interior_errors():
    with pytest.raises(ValueError, match=r'expected bin_size \[L, W, H\] of 3 finite positive'):
        interior_mask(np.zeros((1, 3)), [0.4, -0.3, 0.1])
    with pytest.raises(ValueError, match=r'expected points of shape \(n, 3\), got shape \(3,\)'):
        interior_mask(np.zeros(3), BIN)
    with pytest.raises(ValueError, match='expected margins >= 0'):
        interior_mask(np.zeros((1, 3)), BIN, floor_margin=-1)


def test_floor_refit_absorbs_tilt_and_offset():
    rng = np.random.default_rng(0)
    xy = rng.uniform(-0.2, 0.2, (5000, 2))
    a, b, c = 0.01, -0.008, 0.003  # a few mm of calibration error
    floor = np.column_stack([xy, a * xy[:, 0] + b * xy[:, 1] + c + rng.normal(0, 3e-4, 5000)])
    box = np.column_stack([rng.uniform(0, 0.05, (500, 2)), np.full(500, 0.03)])
    pts = np.vstack([floor, box])
    plane = fit_floor_plane(pts, band=0.01)
    assert_allclose(plane, [a, b, c], atol=2e-4)
    h = height_above_plane(pts, plane)
    kept = interior_mask(pts, BIN, 0.003, 0.0, floor_height=h)
    assert kept[5000:].all() and kept[:5000].sum() < 5
    # Without the refit the tilted floor leaks through a 3 mm margin.
    assert interior_mask(pts, BIN, 0.003, 0.0)[:5000].sum() > 100
    assert_array_equal(fit_floor_plane(box), [0, 0, 0])  # no floor points: identity plane


def _brute_voxels(pts, size, origin):
    keys = np.floor((pts - origin) / size).astype(int)
    out = {}
    for k, p in zip(map(tuple, keys), pts):
        out.setdefault(k, []).append(p)
    return sorted(tuple(np.mean(v, axis=0).round(9)) for v in out.values())


@pytest.mark.parametrize('max_dense_cells', [20_000_000, 1])  # dense and np.unique paths
def test_voxel_downsample_matches_brute_force(max_dense_cells):
    rng = np.random.default_rng(1)
    pts = rng.uniform(-0.05, 0.05, (3000, 3))
    origin = np.array([-0.2, -0.15, 0.0])
    cents, inverse = voxel_downsample(pts, 0.01, origin, max_dense_cells=max_dense_cells)
    got = sorted(tuple(c) for c in cents.round(9))
    assert got == _brute_voxels(pts, 0.01, origin)
    # Every point lies in the voxel of its centroid.
    assert_array_equal(np.floor((pts - origin) / 0.01),
                       np.floor((cents[inverse] - origin) / 0.01))


@pytest.mark.parametrize('max_dense_cells', [20_000_000, 1])
def test_voxel_downsample_cells(max_dense_cells):
    rng = np.random.default_rng(3)
    pts = rng.uniform(-0.05, 0.05, (3000, 3)).astype(np.float32)
    origin = np.array([-0.2, -0.15, 0.0])
    cents, inverse, cells = voxel_downsample(pts, 0.01, origin, max_dense_cells=max_dense_cells,
                                             return_cells=True)
    plain, plain_inverse = voxel_downsample(pts, 0.01, origin, max_dense_cells=max_dense_cells)
    assert_array_equal(cents, plain)
    assert_array_equal(inverse, plain_inverse)
    keys = np.floor((pts - origin.astype(np.float32)) / np.float32(0.01)).astype(np.intp)
    assert_array_equal(cells[inverse], keys - keys.min(axis=0))
    assert cells.dtype == np.intp and len(np.unique(cells, axis=0)) == len(cents)
    empty = voxel_downsample(np.zeros((0, 3)), 0.01, return_cells=True)
    assert [a.shape for a in empty] == [(0, 3), (0,), (0, 3)]


def test_voxel_downsample_dtype_empty_one_and_errors():
    pts = np.random.default_rng(2).uniform(0, 0.1, (100, 3)).astype(np.float32)
    cents, inverse = voxel_downsample(pts, 0.02)
    assert cents.dtype == np.float32 and inverse.shape == (100,)
    c, i = voxel_downsample(np.zeros((0, 3)), 0.01)
    assert c.shape == (0, 3) and i.shape == (0,)
    c, i = voxel_downsample([[0.1, 0.2, 0.3]], 0.01)
    assert_allclose(c, [[0.1, 0.2, 0.3]])
    assert_array_equal(i, [0])
    with pytest.raises(ValueError, match='expected voxel_size > 0, got 0'):
        voxel_downsample(pts, 0.0)


@pytest.mark.parametrize('dtype', [np.float32, np.dtype('>f4'), np.float64])
def test_interior_mask_columns_compare_as_numpy_does(dtype):
    """Thresholds in the columns' dtype (no float64 copies) give numpy's mixed-type
    comparisons exactly, at and next to every boundary (np.float64 bin size: compared
    in float64; a Python float floor margin: in the columns' dtype)."""
    size = np.array([0.4, 0.3, 0.1])
    fm, wm = 0.005, 0.005
    bounds = [size[0] / 2 - wm, size[1] / 2 - wm, fm, size[2]]
    rng = np.random.default_rng(8)
    cols = []
    for b in bounds:  # float32 neighbours of each bound, and random points
        f = np.float32(b)
        near = [f]
        for _ in range(3):
            near += [np.nextafter(near[-1], np.float32(1)), np.nextafter(near[0], np.float32(0))]
        cols.append(np.r_[near, -np.array(near), rng.uniform(-0.3, 0.3, 200)])
    n = min(len(c) for c in cols)
    for perm in range(4):  # each column gets the boundary values of each bound
        x, y, z = (np.roll(cols[(k + perm) % 4][:n], perm).astype(dtype) for k in range(3))
        x64, y64, z64 = (c.astype(np.float64) for c in (x, y, z))
        want = ((np.abs(x64) <= size[0] / 2 - wm) & (np.abs(y64) <= size[1] / 2 - wm)
                & (z.astype(np.float32 if dtype != np.float64 else np.float64) > fm)
                & (z64 <= size[2]))
        assert_array_equal(interior_mask_columns(x, y, z, size, fm, wm), want)
