"""Benchmark: PointCloud2 frame -> SegmentedScene, against the Open3D pipeline.

Clouds of about 50k, 200k and 800k points (800k: a full PhoXi S frame,
1032 x 772) with 3, 10 and 30 objects are rendered by the project's synthetic
recorder (organised, PhoXi field layout, noise and invalid pixels). For each:

- ours: parse the PointCloud2 message (push_perception.cloud), segment_cloud
  (valid points, transform, crop, voxel, cluster, objects), build the
  SegmentedScene message; every stage timed;
- Open3D, in the same process, as a user would write it: the same parse, then
  ``Vector3dVector`` (float64), ``transform``, ``crop`` (crop before voxelising),
  ``voxel_down_sample``, ``segment_plane`` (floor), ``cluster_dbscan(min_points=1)``
  and the same min/max cluster size filter, at the same voxel size and tolerance;
  Open3D threads set with ``open3d.utility.set_max_threads``.

The edge-aware method (``segmentation_method='edges'``: the same stages plus
``edges``) is timed in the same loop, against the same Open3D runs.

Checks: (1) the partition of the full-resolution points kept by both pipelines is
identical (ours run with the voxel grid aligned to Open3D's for this check only);
(2) ``cluster_dbscan(min_points=1)`` on our voxels gives exactly our clusters.

Usage: ``python benchmarks/bench_segmentation.py [--repeats 7] [--threads 2]``.
The last line printed is one JSON object with the figures, including
``median_ms_800k`` and ``speedup_vs_open3d_800k`` (and ``..._edges`` for the
edge-aware method).
"""

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np
import open3d as o3d
from push_core.frames import check_pose, matrix_from_pose, matrix_from_quaternion, transform_points
from push_perception import cloud, conversions, record_synthetic as rs
from push_perception.clustering import euclidean_clusters
from push_perception.filters import voxel_downsample
from push_perception.pipeline import label_cloud, segment_cloud, SegmentationConfig

SIZES = {50_000: (258, 194), 200_000: (516, 388), 800_000: (1032, 772)}
OBJECTS = (3, 10, 30)


def grid_scene(rng, k, bin_size=rs.BIN_SIZE, wall_gap=0.02, gap=0.02):
    """``k`` separated boxes and cylinders, one per cell of a jittered grid."""
    cols = int(np.ceil(np.sqrt(k * bin_size[0] / bin_size[1])))
    rows = int(np.ceil(k / cols))
    cw = (bin_size[0] - 2 * wall_gap) / cols
    ch = (bin_size[1] - 2 * wall_gap) / rows
    room = min(cw, ch) - gap
    shapes = []
    for i in rng.permutation(cols * rows)[:k]:  # k objects, not points
        cx = -bin_size[0] / 2 + wall_gap + (i % cols + 0.5) * cw
        cy = -bin_size[1] / 2 + wall_gap + (i // cols + 0.5) * ch
        h = float(rng.uniform(0.02, 0.06))
        if rng.random() < 0.5:
            d = float(rng.uniform(0.6, 0.9) * room)
            shapes.append(rs.Shape('cylinder', (cx, cy), (d, d, h)))
        else:
            s = float(rng.uniform(0.5, 0.7) * room)  # fits the cell at any yaw
            shapes.append(rs.Shape('box', (cx, cy), (s, s * rng.uniform(0.7, 1.0), h),
                                   float(rng.uniform(-np.pi, np.pi))))
    return shapes


def make_frame(n, k, seed):
    width, height = SIZES[n]
    cam = rs.Camera(width=width, height=height, f=427.0 * width / 256)
    rng = np.random.default_rng(seed)
    depth, hit = rs.render(grid_scene(rng, k), cam)
    xyz, valid = rs.noisy_frame(depth, cam, rng)
    raw = rs.pack_frame(xyz, hit, valid, 'phoxi')
    return conversions.cloud_msg_from_raw(raw, rs.FRAME_ID)


def ours(msg, config, timings):
    t0 = time.perf_counter()
    columns = cloud.xyz_columns(msg)  # zero-copy views, what segmentation_node does
    timings['parse'] = time.perf_counter() - t0
    objects = segment_cloud(columns, config, timings)
    t1 = time.perf_counter()
    scene = conversions.scene_msg_from_objects(objects, 'bin', msg.header.stamp)
    timings['message'] = time.perf_counter() - t1
    timings['total'] = time.perf_counter() - t0
    return scene


def open3d_pipeline(msg, config, timings, crop=True):
    """The pipeline a user would otherwise write; returns (voxel cloud, labels, origin).

    ``crop=False`` is the issue's literal baseline (voxel_down_sample,
    segment_plane, cluster_dbscan on the whole frame: the table outside the bin
    goes with the floor plane, the walls stay as clusters); ``crop=True`` adds
    the bin crop first, a stronger baseline with the same objects as ours.
    """
    t0 = time.perf_counter()
    xyz = cloud.xyz_from_cloud(msg, organised=False)
    pts = cloud.valid_points(xyz).astype(np.float64)  # float32 here is 200x slower
    timings['parse'] = time.perf_counter() - t0
    pose = check_pose(config.sensor_to_bin)
    tf = np.eye(4)
    tf[:3, :3], tf[:3, 3] = matrix_from_quaternion(pose[3:]), pose[:3]
    length, width, height = config.bin_size
    m = config.wall_margin
    box = o3d.geometry.AxisAlignedBoundingBox([-length / 2 + m, -width / 2 + m, -1.0],
                                              [length / 2 - m, width / 2 - m, height])
    t = time.perf_counter()
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    pcd.transform(tf)
    if crop:
        pcd = pcd.crop(box)
    timings['crop'] = time.perf_counter() - t
    t = time.perf_counter()
    origin = np.asarray(pcd.get_min_bound()) - config.voxel_size / 2  # Open3D's grid
    down = pcd.voxel_down_sample(config.voxel_size)
    timings['voxel'] = time.perf_counter() - t
    t = time.perf_counter()
    _, inliers = down.segment_plane(distance_threshold=config.floor_margin, ransac_n=3,
                                    num_iterations=200)
    rest = down.select_by_index(inliers, invert=True)
    timings['plane'] = time.perf_counter() - t
    t = time.perf_counter()
    labels = np.asarray(rest.cluster_dbscan(eps=config.cluster_tolerance, min_points=1))
    sizes = np.bincount(labels[labels >= 0]) if labels.size else np.zeros(0, int)
    keep = (sizes >= config.min_cluster_size) & (sizes <= config.max_cluster_size)
    labels = np.where((labels >= 0) & keep[np.maximum(labels, 0)], labels, -1)
    vox = np.asarray(rest.points)
    centroids = [vox[labels == i].mean(axis=0) for i in np.flatnonzero(keep)]
    timings['cluster'] = time.perf_counter() - t
    timings['total'] = time.perf_counter() - t0
    return vox, labels, origin, len(centroids)


def point_labels_ours(msg, config):
    """Full-resolution bin-frame valid points and our object label of each (-1 dropped)."""
    xyz = cloud.valid_points(cloud.xyz_from_cloud(msg, organised=False)).astype(np.float64)
    pts = transform_points(matrix_from_pose(config.sensor_to_bin), xyz)
    _, kept_labels, index = label_cloud(xyz, config)
    labels = np.full(pts.shape[0], -1)
    labels[index] = kept_labels
    return pts, labels


def lookup_labels(keys, vkeys, vlabels):
    """Label of the voxel holding each point: keys (n, 3), vkeys (m, 3) int voxel indices."""
    lo = np.minimum(keys.min(axis=0), vkeys.min(axis=0))
    dims = np.maximum(keys.max(axis=0), vkeys.max(axis=0)) - lo + 1
    lin = np.ravel_multi_index((keys - lo).T, dims)
    vlin = np.ravel_multi_index((vkeys - lo).T, dims)
    order = np.argsort(vlin)
    pos = np.clip(np.searchsorted(vlin[order], lin), 0, len(vlin) - 1)
    found = vlin[order][pos] == lin
    return np.where(found, vlabels[order][pos], -1)


def same_partition(a, b):
    """Whether labels a and b (>= 0 kept, -1 dropped) agree on the points both keep."""
    both = (a >= 0) & (b >= 0)
    pairs = np.unique(np.column_stack([a[both], b[both]]), axis=0)
    one_to_one = (len(np.unique(pairs[:, 0])) == len(pairs)
                  and len(np.unique(pairs[:, 1])) == len(pairs))
    return bool(one_to_one), int(both.sum())


def check(msg, config, crop=True):
    """Partition checks described in the module docstring."""
    vox, o3d_vox_labels, origin, _ = open3d_pipeline(msg, config, {}, crop)
    aligned = SegmentationConfig(**{**config.__dict__, 'voxel_origin': tuple(origin)})
    pts, ours_labels = point_labels_ours(msg, aligned)
    keys = np.floor((pts - origin) / config.voxel_size).astype(np.int64)
    vkeys = np.floor((vox - origin) / config.voxel_size).astype(np.int64)
    o3d_labels = lookup_labels(keys, vkeys, o3d_vox_labels)
    end_to_end, n_compared = same_partition(ours_labels, o3d_labels)
    # Clustering alone: Open3D DBSCAN(min_points=1) on our voxel centroids.
    cents, _ = voxel_downsample(pts[ours_labels >= 0], config.voxel_size, origin)
    mine = euclidean_clusters(cents, config.cluster_tolerance)
    theirs = np.asarray(o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cents))
                        .cluster_dbscan(eps=config.cluster_tolerance, min_points=1))
    clustering, _ = same_partition(mine, theirs)
    return {'same_partition_end_to_end': end_to_end, 'points_compared': n_compared,
            'same_partition_clustering': clustering and len(np.unique(mine)) == len(
                np.unique(theirs))}


def median_ms(runs, key):
    return round(1000 * statistics.median(r[key] for r in runs), 2)


def _bench_case(n, k, config, repeats):
    """One frame of ``n`` points and ``k`` objects: timings of ours and open3d's,
    and whether they partition alike; printed."""
    msg = make_frame(n, k, seed=n + k)
    n_points = msg.width * msg.height
    ours_runs, edge_runs, o3d_runs, literal_runs = [], [], [], []
    edges = SegmentationConfig(**{**config.__dict__, 'segmentation_method': 'edges'})
    for _ in range(repeats):  # interleaved so that load hits both alike
        t = {}
        scene = ours(msg, config, t)
        ours_runs.append(t)
        t = {}
        edge_scene = ours(msg, edges, t)
        edge_runs.append(t)
        t = {}
        *_, n_o3d = open3d_pipeline(msg, config, t)
        o3d_runs.append(t)
        t = {}
        open3d_pipeline(msg, config, t, crop=False)
        literal_runs.append(t)
    case = {'points': n_points, 'objects': k, 'found_ours': len(scene.objects),
            'found_open3d': n_o3d,
            'found_edges': len(edge_scene.objects),
            'ours_ms': {s: median_ms(ours_runs, s) for s in ours_runs[0]},
            'edges_ms': {s: median_ms(edge_runs, s) for s in edge_runs[0]},
            'open3d_ms': {s: median_ms(o3d_runs, s) for s in o3d_runs[0]},
            'open3d_uncropped_ms': {s: median_ms(literal_runs, s)
                                    for s in literal_runs[0]}}
    case['speedup'] = round(case['open3d_ms']['total'] / case['ours_ms']['total'], 2)
    case['speedup_edges'] = round(case['open3d_ms']['total'] / case['edges_ms']['total'], 2)
    case['speedup_uncropped'] = round(
        case['open3d_uncropped_ms']['total'] / case['ours_ms']['total'], 2)
    case.update(check(msg, config))
    case['same_partition_uncropped'] = check(msg, config, crop=False)[
        'same_partition_end_to_end']
    print(f"{n_points:>7} points {k:>2} objects: ours {case['ours_ms']['total']:7.1f} ms "
          f"{case['ours_ms']}\n{'':26}edges {case['edges_ms']['total']:7.1f} ms "
          f"{case['edges_ms']}\n{'':26}open3d {case['open3d_ms']['total']:7.1f} ms "
          f"{case['open3d_ms']}\n{'':26}speedup {case['speedup']}x, found "
          f"{case['found_ours']}/{case['found_open3d']}, same partition "
          f"end-to-end {case['same_partition_end_to_end']} "
          f"({case['points_compared']} points), clustering "
          f"{case['same_partition_clustering']}; open3d uncropped "
          f"{case['open3d_uncropped_ms']['total']:.1f} ms ({case['speedup_uncropped']}x, "
          f"same partition {case['same_partition_uncropped']})", file=sys.stderr)
    return case


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=7)
    parser.add_argument('--threads', type=int, default=os.cpu_count() or 1)
    parser.add_argument('--quick', action='store_true', help='800k with 10 objects only')
    args = parser.parse_args(argv)
    o3d.utility.set_max_threads(args.threads)
    config = SegmentationConfig(segmentation_method='euclidean')
    results = {'threads': args.threads, 'repeats': args.repeats,
               'config': {k: v for k, v in config.__dict__.items() if k != 'voxel_origin'},
               'cases': []}
    cases = [(800_000, 10)] if args.quick else [(n, k) for n in SIZES for k in OBJECTS]
    for n, k in cases:
        results['cases'].append(_bench_case(n, k, config, args.repeats))
    big = [c for c in results['cases'] if c['points'] > 700_000]
    results['median_ms_800k'] = round(statistics.median(c['ours_ms']['total'] for c in big), 2)
    results['open3d_median_ms_800k'] = round(
        statistics.median(c['open3d_ms']['total'] for c in big), 2)
    results['speedup_vs_open3d_800k'] = round(
        results['open3d_median_ms_800k'] / results['median_ms_800k'], 2)
    results['median_ms_800k_edges'] = round(
        statistics.median(c['edges_ms']['total'] for c in big), 2)
    results['speedup_vs_open3d_800k_edges'] = round(
        results['open3d_median_ms_800k'] / results['median_ms_800k_edges'], 2)
    results['open3d_uncropped_median_ms_800k'] = round(
        statistics.median(c['open3d_uncropped_ms']['total'] for c in big), 2)
    results['speedup_vs_open3d_uncropped_800k'] = round(
        results['open3d_uncropped_median_ms_800k'] / results['median_ms_800k'], 2)
    results['same_partition_all'] = all(c['same_partition_end_to_end']
                                        and c['same_partition_clustering']
                                        and c['same_partition_uncropped']
                                        for c in results['cases'])
    print(json.dumps(results))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
