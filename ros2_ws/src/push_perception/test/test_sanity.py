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


def _floor_image(h=120, w=160, seed=0, sd=3e-4):
    """An organised (h, w, 3) sensor-frame view of the empty bin's floor from 0.8 m."""
    rng = np.random.default_rng(seed)
    u, v = np.meshgrid(np.linspace(-0.19, 0.19, w), np.linspace(-0.14, 0.14, h))
    return np.stack([u, -v, 0.8 + rng.normal(0, sd, u.shape)], axis=-1)


def _image_columns(img):
    return tuple(np.asarray(img[..., k], dtype=np.float32) for k in range(3))


def _noise_image(h=120, w=160, seed=1):
    """Pixel-independent noise of the issue's garbage frames, metres, a few inf."""
    rng = np.random.default_rng(seed)
    img = rng.uniform(-1.0, 1.0, (h, w, 3))
    img[..., 2] += 1.0
    img[rng.random((h, w)) < 0.05] = np.inf
    return img


def test_coherence_tells_a_depth_image_from_noise():
    assert sanity.coherence_problem(_image_columns(_floor_image())) is None
    cause, message = sanity.coherence_problem(_image_columns(_noise_image()))
    assert cause == 'incoherent'
    assert re.match(r'neighbouring pixels do not see neighbouring points \(median distance '
                    r'\d\.\d+ m between \d+ sampled pixels', message), message
    # A small image still reads as an image; unorganised or all-invalid: no verdict.
    assert sanity.coherence_problem(_image_columns(_floor_image(12, 16))) is None
    flat = tuple(c.reshape(-1) for c in _image_columns(_noise_image()))
    assert sanity.coherence_problem(flat) is None
    nan = np.full((120, 160, 3), np.nan)
    assert sanity.coherence_problem(_image_columns(nan)) is None


def test_points_below_the_opaque_floor_are_not_a_view_of_the_bin():
    sample = sanity.bin_frame_sample(_floor_view(), CELL)
    assert sanity.geometry_problem(sample, BIN, 0.01, 0.005) is None
    deep = sample.copy()
    deep[: len(deep) // 2, 2] -= 0.05     # half of them 5 cm under the floor
    cause, message = sanity.geometry_problem(deep, BIN, 0.01, 0.005)
    assert cause == 'below_floor'
    assert message.startswith('50 % of the 5000 sampled points inside the bin walls lie '
                              'more than floor_band = 0.01 m below the bin floor')
    assert sanity.geometry_problem(sample[:10], BIN, 0.01, 0.005) is None  # too few


def test_floor_evidence_of_an_empty_floor_and_of_impostors():
    img = _floor_image()
    cols = _image_columns(img)
    sample = sanity.bin_frame_sample(sanity.sample_points(cols), CELL)
    e = sanity.floor_evidence(cols, CELL, BIN, 0.01, 0.005, sample)
    assert e.points == 120 * 160
    assert e.coverage == 1.0 and e.on_floor == 1.0
    assert e.rms == pytest.approx(3e-4, rel=0.1)
    assert sanity.empty_bin_problem(e, 1000, 0.6, 0.01) is None
    # Half the floor hidden (a lid, a sheet): seen over under 60 % of the area.
    half = img.copy()
    half[:, :90] = np.nan
    cols = _image_columns(half)
    e = sanity.floor_evidence(cols, CELL, BIN, 0.01, 0.005)
    cause, message = sanity.empty_bin_problem(e, 1000, 0.6, 0.01)
    assert cause == 'not_floor' and 0.4 < e.coverage <= 0.5
    assert re.match(r'no object, but the bin floor is seen over only [45]\d % of its area',
                    message)
    # Points spread through the floor band (noise, not a floor): RMS too large.
    rng = np.random.default_rng(2)
    band = img.copy()
    band[..., 2] = 0.8 + rng.uniform(-0.01, 0.01, band.shape[:2])
    e = sanity.floor_evidence(_image_columns(band), CELL, BIN, 0.01, 0.005)
    cause, message = sanity.empty_bin_problem(e, 1000, 0.6, 0.01)
    assert cause == 'not_floor' and 'mm RMS from the calibrated floor plane' in message
    # Most points inside the walls above the floor, not on it.
    sample = sanity.bin_frame_sample(_floor_view(), CELL)
    sample[: len(sample) // 2, 2] += 0.05
    e = sanity.FloorEvidence(5000, 1.0, 3e-4, sanity.floor_evidence(
        _image_columns(img), CELL, BIN, 0.01, 0.005, sample).on_floor)
    cause, message = sanity.empty_bin_problem(e, 1000, 0.6, 0.01)
    assert cause == 'not_floor' and message.startswith('no object, but only 50 % of the')
    # Too few floor points at all: the sensor did not see the bin.
    cause, _ = sanity.empty_bin_problem(sanity.FloorEvidence(999, 1.0, 0.0), 1000, 0.6, 0.01)
    assert cause == 'out_of_view'


def _bin_render(camera):
    """An empty bin (record_synthetic's ray cast and sensor model) and each pixel's
    noise-free point in the bin frame."""
    from push_core.frames import matrix_from_quaternion
    from push_perception import record_synthetic as rs
    depth, _ = rs.render([], camera)
    xyz, _ = rs.noisy_frame(depth, camera, np.random.default_rng(0))
    pose = np.asarray(rs.SENSOR_TO_BIN)
    truth = rs.sensor_points(depth, camera) @ matrix_from_quaternion(pose[3:]).T + pose[:3]
    return xyz, truth


def _raised(shapes, camera, min_height=0.0015, min_size=0.02, pose=None, seed=0, refit=False):
    """sanity.raised_patch of a record_synthetic frame of ``shapes`` (noise seeded) seen
    from ``pose`` and judged with the nominal one."""
    from push_perception import record_synthetic as rs
    depth, _ = rs.render(shapes, camera, rs.SENSOR_TO_BIN if pose is None else pose)
    xyz, _ = rs.noisy_frame(depth, camera, np.random.default_rng(seed))
    return sanity.raised_patch(_image_columns(xyz), rs.SENSOR_TO_BIN, rs.BIN_SIZE, 0.01,
                               0.005, min_height, min_size, refit)


def _plate(x, y, sx, sy, thick):
    from push_perception import record_synthetic as rs
    return rs.Shape('box', (x, y), (sx, sy, thick), 0.3)


def test_raised_patch_finds_an_object_thinner_than_floor_margin():
    """A 4 mm plate lying flat is floor to the segmentation (floor_margin 5 mm) but a
    raised patch, against a wall too; the noisy empty floor, a 1 mm card, a plate
    too small and a camera pose off by 0.2 deg are none; off by 2 deg, the floor is one
    (the message names the pose)."""
    from push_perception import record_synthetic as rs
    camera = rs.Camera()
    for seed in range(3):
        assert _raised([], camera, seed=seed) is None        # 0.5 mm noise, dropouts
    found = _raised([_plate(0.05, -0.03, 0.06, 0.05, 0.004)], camera)
    assert found is not None and abs(found.height - 0.004) < 0.0005
    assert np.allclose(found.centre, (0.05, -0.03), atol=0.005)
    assert np.allclose(found.size, (0.072, 0.065), atol=0.006)   # the rotated plate's box
    cause, message = sanity.raised_patch_problem(found, 0.0015)
    assert cause == 'floor_raised'
    assert re.match(r'no object, but a patch of the floor about \d\.\d x \d\.\d cm around '
                    r'\(0\.0\d\d, -0\.0\d\d\) m stands 4\.\d mm above it \(\d+ pixels, '
                    r'min_thin_height = 1\.5 mm\): an object thinner than floor_margin', message)
    assert 'sensor_to_bin' in message
    assert _raised([_plate(0.165, 0.0, 0.05, 0.04, 0.004)], camera) is not None  # at a wall
    assert _raised([_plate(0.05, -0.03, 0.06, 0.05, 0.001)], camera) is None    # 1 mm
    assert _raised([_plate(0.05, -0.03, 0.015, 0.015, 0.004)], camera) is None  # 15 mm
    assert _raised([_plate(0.05, -0.03, 0.06, 0.05, 0.004)], camera, min_height=0) is None
    assert _raised([_plate(0.05, -0.03, 0.06, 0.05, 0.004)], camera, min_size=0) is None
    # The camera's pose off by 0.2 deg (0.5 mm at the far wall): clear; by 2 deg (5 mm):
    # a raised strip along one side.
    for deg, raised in ((0.2, False), (2.0, True)):
        tilted = (0.0, 0.0, 0.8, *_compose_x(np.pi + np.radians(deg)))
        assert (_raised([], camera, pose=tilted) is not None) is raised, deg
    # Refit (segmentation's refit_floor): heights from the floor's own plane, so the
    # tilt is absorbed and the plate on the tilted floor still found.
    assert _raised([], camera, pose=tilted, refit=True) is None
    found = _raised([_plate(0.05, -0.03, 0.06, 0.05, 0.004)], camera, pose=tilted, refit=True)
    assert found is not None and abs(found.height - 0.004) < 0.0005
    # Unorganised clouds: no verdict.
    depth, _ = rs.render([_plate(0.05, -0.03, 0.06, 0.05, 0.004)], camera)
    xyz, _ = rs.noisy_frame(depth, camera, np.random.default_rng(0))
    flat = tuple(c.reshape(-1) for c in _image_columns(xyz))
    assert sanity.raised_patch(flat, rs.SENSOR_TO_BIN, rs.BIN_SIZE, 0.01, 0.005, 0.0015,
                               0.02) is None


def test_raised_patch_of_dropouts_alone_is_no_patch():
    """A patch whose only member is a dropout (its 5 x 5 median raised by the pixels
    around it, none of them raised) has no point to place it: none, not an error."""
    from push_perception import record_synthetic as rs
    camera = rs.Camera()
    depth, _ = rs.render([], camera)
    p = rs.sensor_points(depth, camera)          # the camera looks down: bin z = 0.8 - depth
    img, cy, cx = p.copy(), 96, 128
    for half, z in ((3, -0.005), (2, 0.002), (1, -0.005)):   # low, a raised ring, low
        box = (slice(cy - half, cy + half + 1), slice(cx - half, cx + half + 1))
        img[box] = p[box] * (0.8 - z) / 0.8
    img[cy, cx] = np.nan
    assert sanity.raised_patch(_image_columns(img), rs.SENSOR_TO_BIN, rs.BIN_SIZE, 0.01,
                               0.005, 0.0015, 0.003) is None


def test_raised_patch_at_the_phoxi_m_resolution():
    """At 1032 x 772 (0.7 mm pixels, 1 % NaN and 1 % (0, 0, 0) dropouts on the plate
    too): the plate is one patch of its size; the empty floor none."""
    from push_perception import record_synthetic as rs
    camera = rs.Camera(1032, 772, 1100.0)
    depth, hit = rs.render([_plate(0.05, -0.03, 0.06, 0.05, 0.004)], camera)
    # The camera looks straight down from 0.8 m: the floor's depth is 0.8 at every pixel.
    for d, plate in ((depth, True), (np.where(hit == 0, 0.8, depth), False)):
        xyz, _ = rs.noisy_frame(d, camera, np.random.default_rng(0))
        found = sanity.raised_patch(_image_columns(xyz), rs.SENSOR_TO_BIN, rs.BIN_SIZE,
                                    0.01, 0.005, 0.0015, 0.02)
        if plate:
            assert found is not None and np.allclose(found.size, (0.072, 0.065), atol=0.004)
        else:
            assert found is None


def _compose_x(angle):
    """(qx, qy, qz, qw) of a rotation by ``angle`` about x."""
    return (np.sin(angle / 2), 0.0, 0.0, np.cos(angle / 2))


@pytest.mark.parametrize('width, height, f', [(256, 192, 427.0), (1032, 772, 1100.0)])
def test_floor_hole_finds_an_object_that_returns_no_light(width, height, f):
    """Invalid pixels enclosed by the floor and wide enough to hide an object: a hole;
    scattered dropouts, a smaller patch, a wall's shadow: none."""
    from push_perception import record_synthetic as rs
    xyz, p = _bin_render(rs.Camera(width, height, f))

    def hole(patch, min_size=0.02):
        img = np.where(patch[..., None], np.nan, xyz)
        return sanity.floor_hole(_image_columns(img), rs.SENSOR_TO_BIN, rs.BIN_SIZE, 0.01,
                                 0.005, min_size)

    nothing = np.zeros(p.shape[:2], dtype=bool)
    assert hole(nothing) is None                      # 1 % NaN, 1 % (0, 0, 0), edges
    dark = (np.abs(p[..., 0] - 0.05) < 0.015) & (np.abs(p[..., 1] + 0.03) < 0.015)
    found = hole(dark)
    assert found is not None and found.pixels >= dark.sum()
    assert np.allclose(found.centre, (0.05, -0.03), atol=0.004)
    assert np.allclose(found.size, (0.03, 0.03), atol=0.006)
    cause, message = sanity.floor_hole_problem(found, 0.02)
    assert cause == 'floor_hole'
    assert re.match(r'no object, but a patch of the floor about 3\.\d x 3\.\d cm around '
                    r'\(0\.0\d\d, -0\.0\d\d\) m returned no points \(\d+ pixels, '
                    r'min_floor_hole = 0.02 m\): a dark, shiny or transparent object', message)
    near_wall = (p[..., 0] > 0.155) & (p[..., 0] < 0.185) & (np.abs(p[..., 1]) < 0.02)
    assert hole(near_wall) is not None                # 1.5 cm of floor between it and the wall
    disc = np.hypot(p[..., 0] + 0.1, p[..., 1] - 0.05)
    assert hole(disc < 0.011) is not None             # 22 mm across
    assert hole(disc < 0.008) is None                 # 16 mm: narrower than min_floor_hole
    assert hole(disc < 0.008, min_size=0.01) is not None
    assert hole(dark, min_size=0.0) is None           # the rule off
    floor = p[..., 2] < 0.001
    shadow = (p[..., 0] > 0.17) & floor               # 3 cm strip along a wall
    corner = ((p[..., 0] > 0.17) | (p[..., 1] > 0.12)) & floor
    assert hole(shadow) is None and hole(corner) is None
    # A dark object that returns a few points (5 %, too few for a cluster) is a hole too.
    from push_core.frames import matrix_from_quaternion
    pose = np.asarray(rs.SENSOR_TO_BIN)
    rot = matrix_from_quaternion(pose[3:])
    speckled = np.where(dark[..., None], np.nan, xyz)
    some = dark & (np.random.default_rng(3).random(dark.shape) < 0.05)
    top = p[some] + [0.0, 0.0, 0.03]                       # on the object, 3 cm up
    speckled[some] = (top - pose[:3]) @ rot                # back to the sensor frame
    assert sanity.floor_hole(_image_columns(speckled), rs.SENSOR_TO_BIN, rs.BIN_SIZE, 0.01,
                             0.005, 0.02) is not None
    # Unorganised clouds: no verdict.
    flat = tuple(c.reshape(-1) for c in _image_columns(np.where(dark[..., None], np.nan, xyz)))
    assert sanity.floor_hole(flat, rs.SENSOR_TO_BIN, rs.BIN_SIZE, 0.01, 0.005, 0.02) is None
