"""Benchmark: what a rejected garbage frame costs segmentation, against a valid frame.

Issue 28: a burst of 1032 x 772 garbage clouds (all NaN, uniform noise, noise with inf
pixels) at 30 Hz went through the whole segmentation and the floor count; the noise
frames were published as empty scenes. Now the sample checks reject them first. This
times ``segmentation_node.process_cloud`` (the node's callback logic: parse the
PointCloud2, check, segment, build the message) in one process, on:

- valid frames (the baseline, the bound a rejected frame must stay under): the
  synthetic recorder's 1032 x 772 frames (PhoXi layout, 32-byte points, noise and
  invalid pixels) with 10 objects, and with none (the empty bin, the floor evidence);
- the issue's garbage frames, and for each the previous rule's cost in the same run
  (``segment_cloud`` on every point, then the floor count: what a garbage frame cost
  before), with the cause each is now rejected for.

Usage: ``python benchmarks/bench_garbage_frames.py [--repeats 15] [--seed 0]``. The last
line printed is one JSON object (``*_ms`` medians, ``max_garbage_over_valid``).
"""

import argparse
import json

import numpy as np
from push_perception import cloud, conversions, record_synthetic as rs, sanity
from push_perception.pipeline import segment_cloud
from push_perception.segmentation_node import process_cloud, SegmentationNodeParams
from sensor_msgs.msg import PointCloud2
from timing import median_ms

WIDTH, HEIGHT = 1032, 772


def valid_frame(k: int, seed: int) -> PointCloud2:
    """A synthetic 1032 x 772 frame with ``k`` separated objects (0: the empty bin)."""
    cam = rs.Camera(width=WIDTH, height=HEIGHT, f=427.0 * WIDTH / 256)
    rng = np.random.default_rng(seed)
    shapes = rs.random_scene(rng, k, 0) if k else []
    depth, hit = rs.render(shapes, cam)
    xyz, valid = rs.noisy_frame(depth, cam, rng)
    return conversions.cloud_msg_from_raw(rs.pack_frame(xyz, hit, valid, 'phoxi'),
                                          rs.FRAME_ID)


def garbage_frame(kind: str, seed: int) -> PointCloud2:
    """The issue's garbage, in the same 32-byte PhoXi layout as the valid frames."""
    rng = np.random.default_rng(seed)
    if kind == 'nan':
        xyz = np.full((HEIGHT, WIDTH, 3), np.nan)
    else:
        xyz = rng.uniform(-1.0, 1.0, (HEIGHT, WIDTH, 3)) + [0.0, 0.0, 1.0]
        if kind == 'noise_inf':
            xyz[rng.random((HEIGHT, WIDTH)) < 0.1] = np.inf
    xyz = xyz.astype(np.float32)
    hit = np.full((HEIGHT, WIDTH), -1)
    with np.errstate(invalid='ignore'):  # the layout's normals of garbage are NaN
        raw = rs.pack_frame(xyz, hit, np.isfinite(xyz).all(axis=-1), 'phoxi')
    return conversions.cloud_msg_from_raw(raw, rs.FRAME_ID)


def previous_rule(msg: PointCloud2, params: SegmentationNodeParams) -> None:
    """What a frame cost before: segment every point, then count the floor points."""
    cfg = params.config
    columns = cloud.xyz_columns(msg)
    sanity.scale_problem(sanity.sample_points(columns), cfg.sensor_to_bin, msg.is_bigendian)
    if not segment_cloud(columns, cfg):
        sanity.floor_point_count(columns, cfg.sensor_to_bin, cfg.bin_size, cfg.floor_band,
                                 cfg.wall_margin)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=15)
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args(argv)
    params = SegmentationNodeParams(sensor_frame=rs.FRAME_ID)
    figures, rows = {}, []
    for name, k in (('valid_10_objects', 10), ('valid_empty_bin', 0)):
        msg = valid_frame(k, args.seed)
        out = process_cloud(msg, params)
        assert out.scene is not None, out.warning
        figures[f'{name}_ms'] = median_ms(lambda: process_cloud(msg, params), args.repeats)
        rows.append((name, f'published, {len(out.scene.objects)} objects',
                     figures[f'{name}_ms'], None))
    valid = min(figures['valid_10_objects_ms'], figures['valid_empty_bin_ms'])
    for kind in ('nan', 'noise', 'noise_inf'):
        msg = garbage_frame(kind, args.seed)
        out = process_cloud(msg, params)
        assert out.scene is None, f'{kind} was published'
        ms = median_ms(lambda: process_cloud(msg, params), args.repeats)
        before = median_ms(lambda: previous_rule(msg, params), args.repeats)
        figures[f'garbage_{kind}_ms'] = ms
        figures[f'garbage_{kind}_previous_rule_ms'] = before
        rows.append((f'garbage_{kind}', f'rejected: {out.cause}', ms, before))
    worst = max(figures[f'garbage_{k}_ms'] for k in ('nan', 'noise', 'noise_inf'))
    figures['max_garbage_over_valid'] = worst / valid
    print(f'{WIDTH} x {HEIGHT} frames, point_step 32, median of {args.repeats}')
    print(f'{"frame":<20} {"outcome":<30} {"now ms":>8} {"previous rule ms":>17}')
    for name, outcome, ms, before in rows:
        old = '' if before is None else f'{before:.2f}'
        print(f'{name:<20} {outcome:<30} {ms:>8.2f} {old:>17}')
    print(f'slowest garbage frame / fastest valid frame: {figures["max_garbage_over_valid"]:.3f}')
    print(json.dumps({k: round(v, 3) for k, v in figures.items()}))
    return 0 if worst <= valid else 1


if __name__ == '__main__':
    raise SystemExit(main())
