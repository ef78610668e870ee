"""The simulated depth camera: geometry, frames, invalid pixels, noise."""

from dataclasses import replace

import numpy as np
from push_core.frames import matrix_from_pose, transform_points
from push_sim import camera, objects
from push_sim.camera import CameraParams
from push_sim.sim_cell import SimCell, SimConfig
import pytest

SMALL = CameraParams(width=160, height=120)


# The module's SimCell (the `cell` fixture of the repository's conftest.py).
SIM_CONFIG = SimConfig(with_robot=False, noise=False, camera=SMALL)


def to_bin(points):
    flat = points.reshape(-1, 3)
    flat = flat[np.all(np.isfinite(flat), axis=1)]
    return transform_points(matrix_from_pose(camera.DEFAULT_SENSOR_TO_BIN), flat)


def test_empty_bin_floor_is_at_zero_and_cloud_is_organised(cell):
    cell.restore(cell.load_heap(1, 0))
    points, ids = cell.render()
    assert points.shape == (120, 160, 3) and points.dtype == np.float32
    assert np.all(ids == -1)
    # The optical axis hits the floor centre 0.80 m away.
    np.testing.assert_allclose(points[59:61, 79:81].reshape(-1, 3).mean(0), [0, 0, 0.8],
                               atol=1e-3)
    pts = to_bin(points)
    inner = (np.abs(pts[:, 0]) < 0.19) & (np.abs(pts[:, 1]) < 0.14)
    np.testing.assert_allclose(pts[inner, 2], 0.0, atol=1e-3)


def surface_distance(parts, pose, pts):
    """Distance of points to the surface of a union of convex parts (plane test)."""
    best = np.full(len(pts), np.inf)
    for part in parts:
        part = part.copy()
        part.apply_transform(matrix_from_pose(pose))
        normals = part.face_normals
        offsets = np.einsum('ij,ij->i', normals, part.triangles[:, 0])
        signed = (pts @ normals.T - offsets).max(axis=1)
        best = np.minimum(best, np.abs(signed))
    return best


def test_object_points_lie_on_its_surface(cell):
    state = cell.load_heap(4, 3)
    points, ids = cell.render()
    bin_T = matrix_from_pose(camera.DEFAULT_SENSOR_TO_BIN)
    seen = np.unique(ids[ids >= 0])
    assert len(seen) == len(state.objects)
    for obj in state.objects:
        pts = transform_points(bin_T, points[ids == obj.id])
        dist = surface_distance(objects.object_parts(obj.spec), obj.pose, pts)
        # Surface sampling at 5 mm pixels on slanted faces: median well under a pixel.
        assert np.median(dist) < 0.001
        assert np.percentile(dist, 95) < 0.003


def test_invalid_pixels_are_nan():
    params = replace(SMALL, far=0.75)
    depth = np.full((120, 160), 0.9)
    depth[0, 0] = np.nan
    pts = camera.points_from_depth(depth, params)
    assert np.isnan(pts[0, 0]).all()
    buf = np.ones((2, 2))
    assert np.isnan(camera.metric_depth(buf, 0.3, 1.5)).all()
    buf = np.array([[0.0]])
    assert camera.metric_depth(buf, 0.3, 1.5)[0, 0] == pytest.approx(0.3)


def test_noise_model_statistics():
    params = replace(SMALL, noise_std_per_m=0.002, edge_dropout=1.0, random_dropout=0.0)
    depth = np.full((120, 160), 0.8)
    depth[:, 80:] = 0.7
    noisy = camera.add_noise(depth, params, np.random.default_rng(0))
    flat = noisy[:, :70]
    assert np.nanstd(flat - 0.8) == pytest.approx(0.0016, rel=0.05)
    assert np.isnan(noisy[:, 79:81]).all()
    assert not np.isnan(noisy[:, :78]).any()
    again = camera.add_noise(depth, params, np.random.default_rng(0))
    np.testing.assert_array_equal(noisy, again)
    dropped = camera.add_noise(depth, replace(params, random_dropout=0.1, edge_dropout=0.0,
                                              noise_std_per_m=0.0), np.random.default_rng(1))
    assert np.isnan(dropped).mean() == pytest.approx(0.1, abs=0.01)


def test_intrinsics_and_validation():
    fx, fy, cx, cy = camera.intrinsics(CameraParams())
    assert fx == pytest.approx(320 / np.tan(np.radians(25)))
    assert (cx, cy) == (319.5, 239.5) and fy == fx
    with pytest.raises(ValueError, match='positive image size'):
        camera.intrinsics(CameraParams(width=0))
    with pytest.raises(ValueError, match='hfov_deg'):
        camera.intrinsics(CameraParams(hfov_deg=200))
    with pytest.raises(ValueError, match='expected depth of shape'):
        camera.points_from_depth(np.zeros((3, 3)), SMALL)
    with pytest.raises(ValueError, match='sensor_to_bin'):
        camera.view_matrix([0, 0, 1])


def test_box_top_edges_are_where_the_box_is():
    import pybullet
    from push_sim import bin_world
    client = bin_world.connect()
    try:
        bin_world.reset_world(client, bin_world.BinParams())
        bin_world.create_bin(client, bin_world.BinParams(), 0.5)
        half = [0.05, 0.03, 0.02]
        col = pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half,
                                            physicsClientId=client)
        vis = pybullet.createVisualShape(pybullet.GEOM_BOX, halfExtents=half,
                                         physicsClientId=client)
        body = pybullet.createMultiBody(0, col, vis, basePosition=[0.02, 0.01, 0.02],
                                        physicsClientId=client)
        params = CameraParams(width=640, height=480)
        points, ids = camera.render_cloud(client, params)
    finally:
        pybullet.disconnect(client)
    top = to_bin(np.where((ids == body)[..., None], points, np.nan))
    pixel = 0.76 / camera.intrinsics(params)[0]
    np.testing.assert_allclose(top[:, 2], 0.04, atol=2e-4)
    lo, hi = top.min(0), top.max(0)
    # Edges sampled at pixel centres: inside the true edge by less than one pixel,
    # and by the same amount on opposite sides (no half-pixel shift).
    for got, want in ((lo[:2], [-0.03, -0.02]), (-hi[:2], [-0.07, -0.04])):
        inside = got - np.array(want)
        assert np.all(inside >= 0) and np.all(inside < pixel)
    np.testing.assert_allclose(lo[:2] + hi[:2], [0.04, 0.02], atol=0.3 * pixel)


def test_colour_image_of_the_same_view(cell):
    cell.load_heap(4, 3)
    points, ids = cell.render()
    rgb = cell.last_rgb
    assert rgb.shape == (120, 160, 3) and rgb.dtype == np.uint8
    floor = rgb[(ids == -1) & np.isfinite(points[..., 2])].astype(float).mean(0)
    for obj_id in np.unique(ids[ids >= 0]):
        # Each object has its own colour, distinct from the bin's grey.
        assert np.abs(rgb[ids == obj_id].astype(float).mean(0) - floor).max() > 10


def test_pixels_from_points_inverts_the_back_projection():
    params = CameraParams(width=160, height=120)
    depth = np.random.default_rng(0).uniform(0.7, 0.8, size=(120, 160))
    pts = camera.points_from_depth(depth, params).reshape(-1, 3).astype(np.float64)
    uv = camera.pixels_from_points(
        transform_points(matrix_from_pose(params.sensor_to_bin), pts), params)
    v, u = np.mgrid[0:120, 0:160]
    np.testing.assert_allclose(uv, np.stack([u.ravel(), v.ravel()], axis=1), atol=1e-3)
    # The floor centre is the image centre; a point above the camera is not projected.
    np.testing.assert_allclose(camera.pixels_from_points([[0, 0, 0]], params), [[79.5, 59.5]])
    assert np.isnan(camera.pixels_from_points([[0, 0, 1.0]], params)).all()


def test_fuse_scans_is_the_per_pixel_median_of_the_valid_scans():
    nan = np.nan
    # One row of 5 pixels, 3 scans; pixel 2 is (0, 0, 0) (the PhoXi's invalid point) in
    # one scan, pixel 3 is valid in one scan only, pixel 4 in none.
    z = np.array([[1.0, 2.0, 0.0, nan, nan],
                  [3.0, 5.0, 4.0, nan, nan],
                  [2.0, 9.0, 6.0, 7.0, nan]])
    scans = np.stack([z, 2 * z, 3 * z], axis=-1)[:, None].astype(np.float32)
    fused = camera.fuse_scans(scans)
    assert fused.shape == (1, 5, 3) and fused.dtype == np.float32
    # median of 3 valid; of 2 valid (the mean of both: 4 and 6 -> 5); 1 of 3 < half: NaN.
    np.testing.assert_array_equal(fused[0, :, 0], [2.0, 5.0, 5.0, nan, nan])
    np.testing.assert_array_equal(fused[0, :, 2], [6.0, 15.0, 15.0, nan, nan])
    # k = 4: exactly half valid (2 of 4) is kept, 1 of 4 is not.
    four = np.full((4, 1, 2, 3), np.nan, dtype=np.float32)
    four[:2, 0, 0] = [[1, 1, 1], [3, 3, 3]]
    four[0, 0, 1] = [1, 1, 1]
    np.testing.assert_array_equal(camera.fuse_scans(four)[0], [[2, 2, 2], [nan, nan, nan]])
    # One scan: itself, with (0, 0, 0) turned into NaN.
    np.testing.assert_array_equal(camera.fuse_scans(scans[:1])[0, :, 0],
                                  [1.0, 2.0, nan, nan, nan])
    with pytest.raises(ValueError, match=r'expected scans of shape \(k >= 1, h, w, 3\)'):
        camera.fuse_scans(scans[0])


def test_fuse_scans_gives_the_bits_of_np_nanmedian_over_the_valid_scans():
    """The sorting network of fuse_scans against its former np.nanmedian, seeded random
    scans of 1 to 6 (and 33: more than np.choose's 32) scans with invalid pixels (NaN,
    inf and (0, 0, 0)), float32 and float64."""
    import warnings
    rng = np.random.default_rng(7)
    for trial in range(60):
        k = 33 if trial == 59 else int(rng.integers(1, 7))
        dtype = np.float64 if trial % 3 == 0 else np.float32
        scans = (rng.normal(size=(k, 9, 11, 3)) * 10 ** rng.uniform(-3, 2)).astype(dtype)
        u = rng.random((k, 9, 11))
        scans[u < 0.2, 2] = np.nan
        scans[(u >= 0.2) & (u < 0.3)] = 0.0
        scans[(u >= 0.3) & (u < 0.33), 2] = np.inf
        valid = np.isfinite(scans[..., 2]) & np.any(scans != 0, axis=-1)
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', RuntimeWarning)
            want = np.nanmedian(np.where(valid[..., None], scans, np.nan), axis=0)
        want[valid.sum(axis=0) < (k + 1) // 2] = np.nan
        got = camera.fuse_scans(scans)
        want = want.astype(np.float32)
        assert np.array_equal(np.isnan(got), np.isnan(want)), trial
        assert np.array_equal(got[~np.isnan(got)].view(np.uint32),
                              want[~np.isnan(want)].view(np.uint32)), trial


def test_scan_multiplier_fuses_seeded_scans_deterministically():
    with SimCell(SimConfig(with_robot=False, camera=SMALL)) as cell:
        cell.load_heap(2, 6)
        single = [cell.render(seed=[7, j])[0] for j in range(3)]
        fused = cell.render(seed=7, scan_multiplier=3)[0]
        # Scan j of frame key 7 is the single scan seeded [7, j]: one implementation.
        np.testing.assert_array_equal(fused, camera.fuse_scans(np.stack(single)))
        np.testing.assert_array_equal(fused, cell.render(seed=7, scan_multiplier=3)[0])
        # Fusing lowers the depth noise: the fused frame is closer to the noise-free one.
        quiet = camera.render_cloud(cell.client, cell.config.camera)[0][..., 2]
        both = np.isfinite(quiet) & np.isfinite(fused[..., 2]) & np.isfinite(single[0][..., 2])
        assert (np.std(fused[..., 2][both] - quiet[both])
                < 0.8 * np.std(single[0][..., 2][both] - quiet[both]))
        # The camera's own setting, and the frame sequence: frame k of heap 2 fuses
        # scans seeded [2, k, j].
        with SimCell(SimConfig(with_robot=False, camera=replace(SMALL, scan_multiplier=3))
                     ) as three:
            three.load_heap(2, 6)
            first, ids = three.render()
            np.testing.assert_array_equal(first, camera.fuse_scans(np.stack(
                [cell.render(seed=[2, 0, j])[0] for j in range(3)])))
            assert np.all(ids[~np.isfinite(first[..., 2])] == -1)
    with pytest.raises(ValueError, match='expected scan_multiplier an integer >= 1, got 0'):
        camera.scan_generators(1, 0)
