"""Simulated PhoXi-like depth camera rendered with pybullet's CPU renderer.

The camera is a pinhole with intrinsics ``fx, fy, cx, cy`` (pixel centres at integer
coordinates) and pose ``sensor_to_bin`` = [x, y, z, qx, qy, qz, qw] of its optical frame
(z forward, x right, y down) in the bin frame, as the perception node's parameter of
the same name expects: ``p_bin = R p_sensor + t``. The default looks straight down
from 0.80 m above the floor centre, ``[0, 0, 0.80, 1, 0, 0, 0]``.

The default field of view, 50 x 38.6 degrees at 640 x 480, is close to a PhoXi M's;
resolution and intrinsics are configurable (a PhoXi delivers 2064 x 1544 or 1032 x 772).

Noise model (applied in :func:`add_noise`, seeded):
1. depth-proportional Gaussian noise along each pixel's ray, standard deviation
   ``noise_std_per_m * z`` (default 1 mm per metre of depth, 0.8 mm at 0.8 m);
2. dropout near depth discontinuities: a pixel whose depth differs from one of its
   4 neighbours by more than ``edge_threshold`` is invalid with probability
   ``edge_dropout`` (structured-light shadows at object edges);
3. random dropout of any pixel with probability ``random_dropout``.
Pixels with no surface closer than ``far`` (or nearer than ``near``) are invalid.
Invalid pixels are NaN in x, y and z, as the PhoXi driver's organised clouds.

Scan fusion (``scan_multiplier`` k > 1, the PhoXi's device setting
``CapturingSettings.ScanMultiplier``, which merges several scans into one frame): the
view is rendered once and k independently noised scans of it are fused per pixel by
:func:`fuse_scans` (median of the valid scans; invalid where fewer than half are valid).
Scan j of a frame whose noise key is ``key`` is seeded by ``[*key, j]``
(:func:`scan_generators`).
"""

from dataclasses import dataclass
import math
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core import constants
from push_core.frames import check_pose, matrix_from_pose
import pybullet

DEFAULT_SENSOR_TO_BIN = constants.DEFAULT_SENSOR_TO_BIN


@dataclass(frozen=True)
class CameraParams:
    """Camera intrinsics, pose and noise.

    Attributes
    ----------
    width, height : int
        Image size, pixels.
    hfov_deg : float
        Horizontal field of view used when ``fx`` is 0 (fy = fx, square pixels).
    fx, fy, cx, cy : float
        Intrinsics in pixels; 0 means derived from ``hfov_deg`` and the image centre.
    near, far : float
        Clipping distances, metres.
    sensor_to_bin : tuple of 7 float
        Pose of the optical frame in the bin frame.
    frame_id : str
        Frame of the published cloud.
    noise_std_per_m, edge_threshold, edge_dropout, random_dropout : float
        The noise model of the module docstring; all zero disables noise.
    scan_multiplier : int
        Scans fused into one frame (>= 1; 1 = a single scan, the PhoXi's default), see
        :func:`fuse_scans`.
    """

    width: int = 640
    height: int = 480
    hfov_deg: float = 50.0
    fx: float = 0.0
    fy: float = 0.0
    cx: float = 0.0
    cy: float = 0.0
    near: float = 0.3
    far: float = 1.5
    sensor_to_bin: tuple = DEFAULT_SENSOR_TO_BIN
    frame_id: str = constants.DEFAULT_SENSOR_FRAME
    noise_std_per_m: float = 0.001
    edge_threshold: float = 0.01
    edge_dropout: float = 0.5
    random_dropout: float = 0.002
    scan_multiplier: int = 1


def intrinsics(params: CameraParams) -> tuple[float, float, float, float]:
    """Return ``(fx, fy, cx, cy)`` with defaults filled in.

    Raises
    ------
    ValueError
        On a non-positive image size or field of view.
    """
    if params.width <= 0 or params.height <= 0:
        raise ValueError(f'expected a positive image size, got {params.width}x{params.height}')
    if params.fx > 0:
        fx = params.fx
    elif 0 < params.hfov_deg < 180:
        fx = 0.5 * params.width / math.tan(math.radians(params.hfov_deg) / 2)
    else:
        raise ValueError(f'expected 0 < hfov_deg < 180 or fx > 0, got {params.hfov_deg}')
    fy = params.fy if params.fy > 0 else fx
    cx = params.cx if params.cx > 0 else (params.width - 1) / 2
    cy = params.cy if params.cy > 0 else (params.height - 1) / 2
    return fx, fy, cx, cy


def projection_matrix(params: CameraParams) -> list:
    """OpenGL projection (column-major 16 floats) reproducing the pinhole intrinsics.

    pybullet's TinyRenderer samples pixel (u, v) at the pixel's corner, counting rows
    from the bottom before flipping the image: the principal-point terms below put
    the sample of pixel (u, v) on the ray through (u, v) of the intrinsics (checked
    in test_camera against the edges of a box, to a tenth of a pixel).
    """
    fx, fy, cx, cy = intrinsics(params)
    w, h, n, f = params.width, params.height, params.near, params.far
    proj = np.zeros((4, 4))
    proj[0, 0] = 2 * fx / w
    proj[0, 2] = 1 - 2 * cx / w
    proj[1, 1] = 2 * fy / h
    proj[1, 2] = (2 * cy + 2) / h - 1
    proj[2, 2] = -(f + n) / (f - n)
    proj[2, 3] = -2 * f * n / (f - n)
    proj[3, 2] = -1.0
    return proj.T.reshape(-1).tolist()


def view_matrix(sensor_to_bin: ArrayLike) -> list:
    """OpenGL view matrix (column-major) of the optical frame posed in the bin frame."""
    bin_T_optical = matrix_from_pose(check_pose(sensor_to_bin, 'sensor_to_bin'))
    # OpenGL's camera looks along -z with y up: the optical frame turned 180 deg about x.
    optical_T_gl = np.diag([1.0, -1.0, -1.0, 1.0])
    bin_T_gl = bin_T_optical @ optical_T_gl
    gl_T_bin = np.linalg.inv(bin_T_gl)
    return gl_T_bin.T.reshape(-1).tolist()


def metric_depth(depth_buffer: ArrayLike, near: float, far: float) -> NDArray[np.float64]:
    """Convert an OpenGL depth buffer in [0, 1] to z along the optical axis, metres.

    Pixels at the far plane (nothing rendered) become NaN.
    """
    buf = np.asarray(depth_buffer, dtype=np.float64)
    z = far * near / (far - (far - near) * buf)
    z[buf >= 1.0 - 1e-7] = np.nan
    return z


def points_from_depth(depth: ArrayLike, params: CameraParams) -> NDArray[np.float32]:
    """Back-project a (h, w) depth image to an organised (h, w, 3) float32 cloud.

    Points are in the optical frame (x right, y down, z forward), metres; NaN depth
    gives NaN points.
    """
    z = np.asarray(depth, dtype=np.float64)
    if z.shape != (params.height, params.width):
        raise ValueError(f'expected depth of shape {(params.height, params.width)}, '
                         f'got {z.shape}')
    fx, fy, cx, cy = intrinsics(params)
    v, u = np.mgrid[0:params.height, 0:params.width]
    xyz = np.stack([(u - cx) * z / fx, (v - cy) * z / fy, z], axis=-1)
    return xyz.astype(np.float32)


def pixels_from_points(points_bin: ArrayLike, params: CameraParams) -> NDArray[np.float64]:
    """Project (n, 3) bin-frame points to (n, 2) pixel coordinates (u right, v down).

    For drawing on the rendered images (e.g. a push arrow); pixel centres are at
    integer coordinates. Points behind the camera give NaN.
    """
    pts = np.asarray(points_bin, dtype=np.float64).reshape(-1, 3)
    optical_T_bin = np.linalg.inv(matrix_from_pose(check_pose(params.sensor_to_bin)))
    cam = pts @ optical_T_bin[:3, :3].T + optical_T_bin[:3, 3]
    fx, fy, cx, cy = intrinsics(params)
    with np.errstate(divide='ignore', invalid='ignore'):
        uv = np.stack([fx * cam[:, 0] / cam[:, 2] + cx, fy * cam[:, 1] / cam[:, 2] + cy], axis=1)
    uv[cam[:, 2] <= 0] = np.nan
    return uv


def add_noise(depth: ArrayLike, params: CameraParams,
              rng: np.random.Generator) -> NDArray[np.float64]:
    """Apply the module's noise model to a (h, w) metric depth image (NaN = invalid)."""
    z = np.array(depth, dtype=np.float64)
    if params.noise_std_per_m > 0:
        z = z + rng.normal(size=z.shape) * params.noise_std_per_m * z
    if params.edge_dropout > 0:
        pad = np.pad(np.nan_to_num(z, nan=params.far), 1, mode='edge')
        centre = pad[1:-1, 1:-1]
        jump = np.zeros(z.shape, dtype=bool)
        for dv, du in ((0, 1), (2, 1), (1, 0), (1, 2)):
            jump |= np.abs(pad[dv:dv + z.shape[0], du:du + z.shape[1]] - centre) \
                > params.edge_threshold
        z[jump & (rng.random(z.shape) < params.edge_dropout)] = np.nan
    if params.random_dropout > 0:
        z[rng.random(z.shape) < params.random_dropout] = np.nan
    return z


def check_scan_multiplier(value) -> int:
    """``value`` as an int >= 1; ValueError otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f'expected scan_multiplier an integer >= 1, got {value!r}')
    return int(value)


def fuse_scans(scans: ArrayLike) -> NDArray[np.float32]:
    """Per-pixel median of ``k`` organised scans of one view (one frame of a multi-scan).

    Parameters
    ----------
    scans : (k, h, w, 3) float
        Organised clouds of the same view, sensor frame, metres; a pixel is invalid in
        a scan when its z is not finite or it is the PhoXi's (0, 0, 0).

    Returns
    -------
    (h, w, 3) float32
        Each coordinate is the median over the scans where the pixel is valid; the
        pixel is NaN (the sim camera's invalid point) where fewer than half of the
        scans (fewer than ``ceil(k / 2)``) are valid.
    """
    frames = np.asarray(scans)
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.shape[0] < 1:
        raise ValueError(f'expected scans of shape (k >= 1, h, w, 3), got {frames.shape}')
    k = frames.shape[0]
    valid = np.isfinite(frames[..., 2]) & (
        (frames[..., 0] != 0) | (frames[..., 1] != 0) | (frames[..., 2] != 0))
    # np.nanmedian over a short axis goes through np.ma.median (0.3 s a 640 x 480 frame
    # of 3 scans, a quarter of a clutter-removal round). Here the k scans are sorted per
    # pixel by a network of minimum / maximum (odd-even transposition; invalid scans as
    # +inf sort last) and the two middle valid values are summed then halved in the
    # input's dtype, as np.ma.median does: the same bits, several times faster
    # (benchmarks/bench_clutter_overheads.py).
    rows = [np.where(valid[j][..., None], frames[j], np.inf) for j in range(k)]
    for r in range(k):
        for j in range(r % 2, k - 1, 2):
            rows[j], rows[j + 1] = (np.minimum(rows[j], rows[j + 1]),
                                    np.maximum(rows[j], rows[j + 1]))
    count = valid.sum(axis=0)[..., None]
    high = count // 2
    low = np.where(count % 2 == 1, high, np.maximum(high - 1, 0))
    out = (_pick(rows, low) + _pick(rows, np.minimum(high, k - 1))) / 2
    out[count[..., 0] < (k + 1) // 2] = np.nan
    return out.astype(np.float32)


def _pick(rows: list, index: NDArray) -> NDArray:
    """Per pixel, ``rows[index]`` (index (h, w, 1) int, rows k of (h, w, 3))."""
    if len(rows) <= 32:     # np.choose takes at most 32 choices
        return np.choose(index, rows)
    shape = (1,) + rows[0].shape
    return np.take_along_axis(np.stack(rows), np.broadcast_to(index, shape), axis=0)[0]


def scan_generators(key, k: int) -> list:
    """The noise generators of the ``k`` scans of one frame whose noise key is ``key``.

    ``k == 1``: ``[default_rng(key)]`` (a single scan, seeded as before fusion existed);
    else scan j is ``default_rng([*key, j])`` (``key`` an int or a sequence of ints).
    """
    k = check_scan_multiplier(k)
    if k == 1:
        return [np.random.default_rng(key)]
    base = list(np.atleast_1d(np.asarray(key, dtype=np.int64)).tolist())
    return [np.random.default_rng(base + [j]) for j in range(k)]


def render(client: int, params: CameraParams) -> tuple[NDArray, NDArray]:
    """Render metric depth (h, w) float64 and the body-id mask (h, w) int (-1 = none)."""
    z, body, _ = render_rgbd(client, params)
    return z, body


def render_rgbd(client: int, params: CameraParams) -> tuple[NDArray, NDArray, NDArray]:
    """As :func:`render`, plus the colour image (h, w, 3) uint8 of the same view."""
    _, _, rgba, depth_buf, seg = pybullet.getCameraImage(
        params.width, params.height, viewMatrix=view_matrix(params.sensor_to_bin),
        projectionMatrix=projection_matrix(params), renderer=pybullet.ER_TINY_RENDERER,
        flags=pybullet.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX, physicsClientId=client)
    depth_buf = np.asarray(depth_buf, dtype=np.float64).reshape(params.height, params.width)
    seg = np.asarray(seg, dtype=np.int64).reshape(params.height, params.width)
    body = np.where(seg >= 0, seg & ((1 << 24) - 1), -1)
    z = metric_depth(depth_buf, params.near, params.far)
    z[z < params.near] = np.nan
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(params.height, params.width, 4)[..., :3]
    return z, body, np.ascontiguousarray(rgb)


def render_cloud(client: int, params: CameraParams,
                 rng: np.random.Generator | Sequence[np.random.Generator] | None = None
                 ) -> tuple[NDArray[np.float32], NDArray]:
    """Render, add noise (when ``rng`` is given) and back-project.

    ``rng`` is one generator, or one per scan (``params.scan_multiplier`` of them, see
    :func:`scan_generators`): the scans are noised independently and fused with
    :func:`fuse_scans`. One generator with ``scan_multiplier`` k > 1 is split with
    ``Generator.spawn(k)``.

    Returns
    -------
    points : (h, w, 3) float32
        Organised cloud in the optical sensor frame, metres, NaN where invalid.
    body_ids : (h, w) int
        pybullet body id seen at each pixel (-1 for none), before noise.
    """
    points, body, _ = render_cloud_rgb(client, params, rng)
    return points, body


def render_cloud_rgb(client: int, params: CameraParams,
                     rng: np.random.Generator | Sequence[np.random.Generator] | None = None,
                     others: Sequence[int] = ()
                     ) -> tuple[NDArray[np.float32], NDArray, NDArray[np.uint8]]:
    """As :func:`render_cloud`, plus the colour image (h, w, 3) uint8 (no noise).

    ``others``: more pybullet clients seen by the same camera (the output area's world
    beside the bin's): each pixel shows the nearest surface of all worlds (the first
    world's on a tie) and its body id is -1 where another world's is nearer. The noise
    is drawn after the merge, the same draws as for the first world alone, so a pixel
    no other world covers has the same bits.
    """
    k = check_scan_multiplier(params.scan_multiplier)
    z, body, rgb = render_rgbd(client, params)
    for other in others:
        z_other, _, rgb_other = render_rgbd(other, params)
        nearer = np.isfinite(z_other) & ~(z <= z_other)
        z = np.where(nearer, z_other, z)
        body = np.where(nearer, -1, body)
        rgb[nearer] = rgb_other[nearer]
    if rng is None:
        return points_from_depth(z, params), body, rgb
    rngs = rng.spawn(k) if isinstance(rng, np.random.Generator) and k > 1 else (
        [rng] if isinstance(rng, np.random.Generator) else list(rng))
    if len(rngs) != k:
        raise ValueError(f'expected {k} scan generators (scan_multiplier), got {len(rngs)}')
    if k == 1:
        return points_from_depth(add_noise(z, params, rngs[0]), params), body, rgb
    scans = np.stack([points_from_depth(add_noise(z, params, g), params) for g in rngs])
    return fuse_scans(scans), body, rgb
