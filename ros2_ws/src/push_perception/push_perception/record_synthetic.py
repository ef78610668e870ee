"""Synthetic bin recordings with known ground truth (rosbag2 MCAP + JSON, no rclpy).

A scene is a few boxes (with yaw) and upright cylinders resting on the floor of
the bin, some touching, some separated. It is rendered as an organised
PhoXi-like frame by ray casting a pinhole camera (optical frame: z forward,
x right, y down) placed by ``sensor_to_bin``; every ray is intersected with the
floor (the table plane z = 0, also outside the bin), the four inner wall faces
and every object, all rays at once.

Sensor model (documented defaults): Gaussian depth noise along the ray,
``sigma = 0.5 mm``; 1 % of pixels NaN and 1 % (0, 0, 0) at random; pixels at
depth discontinuities over 1 cm are NaN with probability 0.5 (structured-light
shadows). The ``phoxi`` layout carries the PhoXi driver's extra fields
(x, y, z, rgb, normal_x, normal_y, normal_z, confidence; point_step 32); the
``xyz`` layout is x, y, z plus 4 bytes padding (point_step 16).

Ground truth per frame and object (docs/CONVENTIONS.md): ``centroid`` is the mean
of the noise-free surface points of the object seen at valid pixels (what a
perfect segmentation would average), ``height`` the object's true top,
``touches`` the objects whose footprints are in contact.

Usage::

    record_synthetic_scenes --out tests/data            # the committed recordings
    record_synthetic_scenes --out /tmp/rec --scene clutter_6 --frames 5 --seed 3
"""

import argparse
from dataclasses import dataclass
import json
from pathlib import Path
import shutil

import numpy as np
from numpy.typing import NDArray
from push_core.constants import DEFAULT_BIN_SIZE, DEFAULT_SENSOR_TO_BIN
from push_core.frames import check_pose, matrix_from_quaternion
from push_perception.bag import CloudBagWriter
from push_perception.cloud import pack_fields
from shapely.geometry import Point as ShapelyPoint, Polygon as ShapelyPolygon

BIN_SIZE = DEFAULT_BIN_SIZE
SENSOR_TO_BIN = DEFAULT_SENSOR_TO_BIN
FRAME_ID = 'phoxi_camera'
TOPIC = '/camera/points'

# name: (number of separated objects, number of touching pairs, layout)
SCENES = {
    'separated_3': (3, 0, 'phoxi'),
    'touching_pair': (1, 1, 'xyz'),
    'clutter_6': (2, 2, 'xyz'),
}


@dataclass(frozen=True)
class Camera:
    """Pinhole intrinsics in pixels."""

    width: int = 256
    height: int = 192
    f: float = 427.0

    @property
    def cx(self) -> float:
        return (self.width - 1) / 2

    @property
    def cy(self) -> float:
        return (self.height - 1) / 2


@dataclass(frozen=True)
class Shape:
    """A box (size x, y, z; yaw) or an upright cylinder (radius, height) on z = 0."""

    kind: str
    center: tuple[float, float]
    size: tuple[float, float, float]  # box: sx, sy, sz; cylinder: 2r, 2r, h
    yaw: float = 0.0

    def footprint(self) -> ShapelyPolygon:
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        if self.kind == 'cylinder':
            return ShapelyPoint(self.center).buffer(self.size[0] / 2, quad_segs=32)
        hx, hy = self.size[0] / 2, self.size[1] / 2
        corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        rot = np.array([[c, -s], [s, c]])
        return ShapelyPolygon(corners @ rot.T + self.center)


def random_shape(rng: np.random.Generator, center: tuple[float, float],
                 kind: str | None = None, yaw: float | None = None) -> Shape:
    """A box or cylinder of 3 to 7 cm footprint and 2 to 6 cm height."""
    kind = kind or str(rng.choice(['box', 'cylinder']))
    h = float(rng.uniform(0.02, 0.06))
    if kind == 'cylinder':
        d = float(rng.uniform(0.03, 0.06))
        return Shape('cylinder', center, (d, d, h))
    sx, sy = (float(v) for v in rng.uniform(0.03, 0.07, 2))
    yaw = float(rng.uniform(-np.pi, np.pi)) if yaw is None else yaw
    return Shape('box', center, (sx, sy, h), yaw)


def random_scene(rng: np.random.Generator, n_separated: int, n_pairs: int,
                 bin_size=BIN_SIZE, gap: float = 0.03, wall_gap: float = 0.02,
                 tries: int = 2000) -> list[Shape]:
    """Place ``n_pairs`` touching box pairs and ``n_separated`` single objects.

    Objects not meant to touch keep at least ``gap`` between footprints and
    ``wall_gap`` from the walls.
    """
    inner = ShapelyPolygon.from_bounds(-bin_size[0] / 2 + wall_gap, -bin_size[1] / 2 + wall_gap,
                                       bin_size[0] / 2 - wall_gap, bin_size[1] / 2 - wall_gap)
    shapes: list[Shape] = []
    groups: list[list[Shape]] = []
    for want_pair in [True] * n_pairs + [False] * n_separated:
        for _ in range(tries):
            c = tuple(float(v) for v in rng.uniform(-0.5, 0.5, 2) * bin_size[:2])
            group = [random_shape(rng, c, 'box' if want_pair else None)]
            if want_pair:
                a = group[0]
                b = random_shape(rng, c, 'box', yaw=a.yaw)
                reach = (a.size[0] + b.size[0]) / 2
                bc = (c[0] + reach * np.cos(a.yaw), c[1] + reach * np.sin(a.yaw))
                group.append(Shape('box', (float(bc[0]), float(bc[1])), b.size, a.yaw))
            if all(inner.contains(s.footprint()) for s in group) and all(
                    s.footprint().distance(o.footprint()) >= gap
                    for s in group for o in shapes):
                shapes += group
                groups.append(group)
                break
        else:
            raise RuntimeError('could not place the objects; fewer or a bigger bin')
    return shapes


def touching(shapes: list[Shape], tol: float = 1e-6) -> list[list[int]]:
    """For each shape, the indices of the shapes whose footprints touch it."""
    feet = [s.footprint() for s in shapes]
    return [[j for j in range(len(shapes)) if j != i and feet[i].distance(feet[j]) <= tol]
            for i in range(len(shapes))]


def _ray_box(o: NDArray, d: NDArray, s: Shape) -> NDArray:
    """Ray parameter of the first hit with a yawed box, inf where missed."""
    c, sn = np.cos(-s.yaw), np.sin(-s.yaw)
    rot = np.array([[c, -sn, 0], [sn, c, 0], [0, 0, 1]])
    centre = np.array([s.center[0], s.center[1], s.size[2] / 2])
    ol = rot @ (o - centre)
    dl = d @ rot.T
    half = np.array(s.size) / 2
    with np.errstate(divide='ignore', invalid='ignore'):
        t1, t2 = (-half - ol) / dl, (half - ol) / dl
    tmin = np.nanmax(np.minimum(t1, t2), axis=1)
    tmax = np.nanmin(np.maximum(t1, t2), axis=1)
    return np.where((tmax >= tmin) & (tmin > 0), tmin, np.inf)


def _ray_cylinder(o: NDArray, d: NDArray, s: Shape) -> NDArray:
    """Ray parameter of the first hit with an upright cylinder, inf where missed."""
    r, h = s.size[0] / 2, s.size[2]
    ox, oy = o[0] - s.center[0], o[1] - s.center[1]
    a = d[:, 0] ** 2 + d[:, 1] ** 2
    b = 2 * (ox * d[:, 0] + oy * d[:, 1])
    disc = b * b - 4 * a * (ox * ox + oy * oy - r * r)
    with np.errstate(divide='ignore', invalid='ignore'):
        t_side = (-b - np.sqrt(disc)) / (2 * a)
        z_side = o[2] + t_side * d[:, 2]
        side_ok = (disc >= 0) & (t_side > 0) & (z_side >= 0) & (z_side <= h)
        t_top = (h - o[2]) / d[:, 2]
    xt, yt = ox + t_top * d[:, 0], oy + t_top * d[:, 1]
    top_ok = (t_top > 0) & (xt * xt + yt * yt <= r * r)
    return np.minimum(np.where(side_ok, t_side, np.inf), np.where(top_ok, t_top, np.inf))


def _ray_bin(o: NDArray, d: NDArray, bin_size) -> NDArray:
    """Ray parameter of the first hit with the table plane or an inner wall face."""
    length, width, height = bin_size
    with np.errstate(divide='ignore', invalid='ignore'):
        t = np.where(d[:, 2] < 0, -o[2] / d[:, 2], np.inf)
        for axis, half in ((0, length / 2), (1, width / 2)):
            for sign in (-1.0, 1.0):
                tw = (sign * half - o[axis]) / d[:, axis]
                p = o + tw[:, None] * d
                other = 1 - axis
                ok = ((tw > 0) & (np.abs(p[:, other]) <= bin_size[other] / 2)
                      & (p[:, 2] >= 0) & (p[:, 2] <= height))
                t = np.minimum(t, np.where(ok, tw, np.inf))
    return t


def render(shapes: list[Shape], camera: Camera, sensor_to_bin=SENSOR_TO_BIN,
           bin_size=BIN_SIZE) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """Noise-free ray cast.

    Returns
    -------
    depth : (h, w) float64, metres along the optical axis (inf where nothing is hit)
    hit : (h, w) intp, index of the shape hit, -1 for bin or table
    """
    pose = check_pose(sensor_to_bin)
    rot = matrix_from_quaternion(pose[3:])
    v, u = np.mgrid[0:camera.height, 0:camera.width]
    rays_s = np.stack([(u - camera.cx) / camera.f, (v - camera.cy) / camera.f,
                       np.ones_like(u, dtype=np.float64)], axis=-1).reshape(-1, 3)
    d = rays_s @ rot.T  # unnormalised: t is then the depth along the optical axis
    o = pose[:3]
    best = _ray_bin(o, d, bin_size)
    hit = np.full(best.shape, -1, dtype=np.intp)
    for i, s in enumerate(shapes):  # a few objects, each vectorised over all rays
        t = _ray_box(o, d, s) if s.kind == 'box' else _ray_cylinder(o, d, s)
        closer = t < best
        best[closer], hit[closer] = t[closer], i
    shape = (camera.height, camera.width)
    return best.reshape(shape), hit.reshape(shape)


def sensor_points(depth: NDArray, camera: Camera) -> NDArray[np.float64]:
    """(h, w, 3) sensor-frame points of a depth image (optical frame)."""
    v, u = np.mgrid[0:camera.height, 0:camera.width]
    return np.stack([(u - camera.cx) / camera.f * depth, (v - camera.cy) / camera.f * depth,
                     depth], axis=-1)


def noisy_frame(depth: NDArray, camera: Camera, rng: np.random.Generator,
                sigma: float = 0.0005, p_nan: float = 0.01,
                p_zero: float = 0.01) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    """Apply the sensor model; return (h, w, 3) float32 sensor points and validity."""
    noisy = depth + rng.normal(0.0, sigma, depth.shape)
    jump = np.zeros(depth.shape, dtype=bool)
    finite = np.where(np.isfinite(depth), depth, 10.0)
    jump[:, 1:] |= np.abs(np.diff(finite, axis=1)) > 0.01
    jump[1:, :] |= np.abs(np.diff(finite, axis=0)) > 0.01
    u = rng.random(depth.shape)
    nan = ~np.isfinite(depth) | (u < p_nan) | (jump & (rng.random(depth.shape) < 0.5))
    zero = ~nan & (u >= p_nan) & (u < p_nan + p_zero)
    xyz = sensor_points(noisy, camera)
    xyz[nan] = np.nan
    xyz[zero] = 0.0
    return xyz.astype(np.float32), ~(nan | zero)


def ground_truth(shapes: list[Shape], depth: NDArray, hit: NDArray, valid: NDArray,
                 camera: Camera, sensor_to_bin=SENSOR_TO_BIN) -> list[dict]:
    """Per object: id, centroid (mean of its valid noise-free points), height, touches."""
    pose = check_pose(sensor_to_bin)
    rot = matrix_from_quaternion(pose[3:])
    pts = sensor_points(np.where(np.isfinite(depth), depth, 0.0), camera) @ rot.T + pose[:3]
    touches = touching(shapes)
    out = []
    for i, s in enumerate(shapes):
        seen = (hit == i) & valid
        centroid = pts[seen].mean(axis=0) if seen.any() else np.full(3, np.nan)
        out.append({'id': i, 'kind': s.kind, 'centroid': [round(float(c), 6) for c in centroid],
                    'height': round(float(s.size[2]), 6), 'touches': touches[i],
                    'visible_points': int(seen.sum())})
    return out


def _normals(xyz: NDArray) -> NDArray[np.float32]:
    """Per-pixel normals from neighbour differences (NaN where undefined)."""
    dx = np.zeros_like(xyz)
    dy = np.zeros_like(xyz)
    dx[:, 1:-1] = xyz[:, 2:] - xyz[:, :-2]
    dy[1:-1] = xyz[2:] - xyz[:-2]
    n = np.cross(dy, dx)
    with np.errstate(invalid='ignore', divide='ignore'):
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return n.astype(np.float32)


def pack_frame(xyz: NDArray[np.float32], hit: NDArray, valid: NDArray, layout: str):
    """The frame as a RawCloud in the ``phoxi`` or ``xyz`` layout."""
    cols = {'x': xyz[..., 0], 'y': xyz[..., 1], 'z': xyz[..., 2]}
    if layout == 'xyz':
        return pack_fields(cols, point_step=16)
    if layout != 'phoxi':
        raise ValueError(f'expected layout phoxi or xyz, got {layout!r}')
    grey = np.where(hit < 0, 90, 60 + 40 * (hit % 4)).astype(np.uint32)
    rgb = ((grey << 16) | (grey << 8) | grey).view(np.float32)  # PCL packs rgb as float
    n = _normals(xyz)
    cols = {'x': cols['x'], 'y': cols['y'], 'z': cols['z'], 'rgb': rgb,
            'normal_x': n[..., 0], 'normal_y': n[..., 1], 'normal_z': n[..., 2],
            'confidence': np.where(valid, 0.9, 0.0).astype(np.float32)}
    return pack_fields(cols, point_step=32)


def record_scene(out_dir: Path, name: str, n_separated: int, n_pairs: int, layout: str,
                 frames: int = 3, seed: int = 0, camera: Camera = Camera(),
                 storage: str = 'mcap', start_ns: int = 1_700_000_000_000_000_000) -> Path:
    """Write ``out_dir/name/`` (rosbag2) and ``out_dir/name.json`` (ground truth).

    Each frame is a new random arrangement of the same composition, stamped
    0.5 s apart. Returns the recording folder.
    """
    rng = np.random.default_rng(seed)
    bag_dir = out_dir / name
    if bag_dir.exists():
        shutil.rmtree(bag_dir)
    truth = {'bin_size': list(BIN_SIZE), 'sensor_to_bin': list(SENSOR_TO_BIN),
             'frame_id': FRAME_ID, 'frames': [], 'source': 'synthetic', 'seed': seed,
             'sensor_model': {'depth_sigma_m': 0.0005, 'p_nan': 0.01, 'p_zero': 0.01,
                              'width': camera.width, 'height': camera.height,
                              'f_px': camera.f, 'layout': layout}}
    with CloudBagWriter(bag_dir, TOPIC, storage=storage) as writer:
        for k in range(frames):
            shapes = random_scene(rng, n_separated, n_pairs)
            depth, hit = render(shapes, camera)
            xyz, valid = noisy_frame(depth, camera, rng)
            stamp = start_ns + k * 500_000_000
            writer.write_cloud(pack_frame(xyz, hit, valid, layout), FRAME_ID, stamp)
            truth['frames'].append({'stamp_ns': stamp, 'objects': ground_truth(
                shapes, depth, hit, valid, camera)})
    (out_dir / f'{name}.json').write_text(json.dumps(truth, indent=1) + '\n')
    return bag_dir


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, required=True, help='output folder')
    parser.add_argument('--scene', choices=sorted(SCENES), action='append',
                        help='scene(s) to record (default: all)')
    parser.add_argument('--frames', type=int, default=3)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--storage', choices=['mcap', 'sqlite3'], default='mcap')
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for i, name in enumerate(args.scene or sorted(SCENES)):
        n_sep, n_pairs, layout = SCENES[name]
        record_scene(args.out, name, n_sep, n_pairs, layout, args.frames, args.seed + i,
                     storage=args.storage)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
