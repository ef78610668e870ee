"""The segmentation pipeline: sensor-frame cloud in, objects in the bin frame out.

Stages (each timed when ``timings`` is given):

1. ``valid``/``transform``: chunk by chunk over the possibly strided PointCloud2
   field views, bin-frame z of every point (one row of R), selection of the points
   with ``floor_margin < z <= H``, then the full transform and the crop to the
   wall margins (and the bin's x, y extent) of those only, before voxelising, so
   the voxel grid only covers what is kept. NaN points fail the comparisons;
   (0, 0, 0) points map to the sensor origin and are masked explicitly only when
   that origin is inside the kept z range. For float32 columns and a rotation that
   is a signed permutation (a camera looking straight down, the cell's), the crop is
   three exact intervals of sensor coordinates and only the kept points are
   transformed. With ``refit_floor`` the whole cloud is
   transformed and the floor plane refit first.
2. ``crop``: the crop itself (separate only with ``refit_floor``; otherwise
   part of ``transform``).
3. ``voxel``: voxel downsampling (mean per voxel, grid anchored at the bin corner).
4. ``cluster``: Euclidean clustering of the voxel centroids (PCL semantics),
   on the voxel grid (:func:`push_perception.clustering.grid_components`: the
   same partition as the radius graph, distances only near component borders).
5. ``edges`` (``segmentation_method='edges'``, organised clouds only): the clusters
   split along depth edges and concave creases and convex pieces merged back
   (:func:`push_perception.edges.split_and_merge`).
6. ``objects``: per object, from all full-resolution points whose voxel belongs to
   the cluster (a centroid is the mean of the object's observed surface points,
   not of its voxels).
"""

from dataclasses import dataclass
import functools
import time
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.constants import DEFAULT_BIN_SIZE, DEFAULT_SENSOR_TO_BIN
from push_core.frames import (check_pose, matrix_from_pose, matrix_from_quaternion,
                              transform_points)
from push_core.validation import check_bin_size
from push_perception.clustering import euclidean_clusters
from push_perception.edges import block_size, EdgeParams, piece_ids_and_sizes
from push_perception.filters import (fit_floor_plane, height_above_plane,
                                     interior_mask, interior_mask_columns, voxel_downsample)
from push_perception.objects import objects_from_labels, SegmentedObject

CELL_SENSOR_TO_BIN = DEFAULT_SENSOR_TO_BIN
#: Values of ``SegmentationConfig.segmentation_method``.
METHODS = ('euclidean', 'edges')


@dataclass(frozen=True)
class SegmentationConfig:
    """Parameters of :func:`segment_cloud` (the segmentation_node's parameters).

    Attributes
    ----------
    bin_size : (3,) float, [L, W, H] metres
    sensor_to_bin : (7,) float, [x, y, z, qx, qy, qz, qw]; ``p_bin = R p + t``
    voxel_size : float, metres; 0 disables downsampling
    cluster_tolerance : float, metres (PCL)
    min_cluster_size, max_cluster_size : int, points after voxelising (PCL)
    floor_margin : float, metres; points at most this high above the floor are floor
    wall_margin : float, metres; points this close to a wall are wall
    refit_floor : bool
        Refit the floor plane (robust least squares on points within
        ``floor_band`` of z = 0) and measure floor_margin from it, absorbing a
        few millimetres of calibration tilt or offset.
    floor_band : float, metres
    max_points : int
        Clouds with more points (width x height) are rejected.
    voxel_origin : (3,) float or None
        A corner of the voxel grid, metres, bin frame; None = the bin's corner
        (-L/2, -W/2, 0). Set it only to align the grid with another pipeline's.
    segmentation_method : str
        'edges' (default: it wins docs/results/segmentation) or 'euclidean' (the
        paper's Euclidean clusters unsplit); 'edges' are those clusters split
        along depth edges and concave creases of the organised cloud, convex pieces
        merged back (:mod:`push_perception.edges`); an unorganised cloud gets the
        Euclidean clusters.
    depth_jump : float
        'edges': relative depth discontinuity (PCL's depth_discontinuation_threshold).
    crease_angle : float, radians
        'edges': concave connections with normals closer than this are convex (LCCP).
    """

    bin_size: Sequence[float] = DEFAULT_BIN_SIZE
    sensor_to_bin: Sequence[float] = CELL_SENSOR_TO_BIN
    voxel_size: float = 0.003
    cluster_tolerance: float = 0.01
    min_cluster_size: int = 20
    max_cluster_size: int = 100_000
    floor_margin: float = 0.005
    wall_margin: float = 0.005
    refit_floor: bool = False
    floor_band: float = 0.01
    max_points: int = 4_000_000
    voxel_origin: Sequence[float] | None = None
    segmentation_method: str = 'edges'
    depth_jump: float = EdgeParams.depth_jump
    crease_angle: float = EdgeParams.crease_angle

    def __post_init__(self) -> None:
        object.__setattr__(self, 'bin_size', tuple(check_bin_size(self.bin_size).tolist()))
        object.__setattr__(self, 'sensor_to_bin',
                           tuple(check_pose(self.sensor_to_bin).tolist()))
        if self.segmentation_method not in METHODS:
            raise ValueError(f'expected segmentation_method one of {list(METHODS)}, got '
                             f'{self.segmentation_method!r}')
        checks = [('voxel_size', self.voxel_size >= 0),
                  ('cluster_tolerance', self.cluster_tolerance > 0),
                  ('min_cluster_size', self.min_cluster_size >= 1),
                  ('max_cluster_size', self.max_cluster_size >= self.min_cluster_size),
                  ('floor_margin', self.floor_margin >= 0),
                  ('wall_margin', 0 <= self.wall_margin < min(self.bin_size[:2]) / 2),
                  ('floor_band', self.floor_band > 0),
                  ('max_points', self.max_points >= 1),
                  ('depth_jump', self.depth_jump > 0),
                  ('crease_angle', 0 <= self.crease_angle < np.pi)]
        for name, ok in checks:
            if not ok:
                raise ValueError(f'expected a valid {name} (see SegmentationConfig), '
                                 f'got {getattr(self, name)!r}')


def segment_cloud(xyz: ArrayLike, config: SegmentationConfig,
                  timings: dict | None = None) -> list[SegmentedObject]:
    """Segment a sensor-frame cloud into objects in the bin frame.

    Parameters
    ----------
    xyz : (n, 3) or (h, w, 3) float, or a tuple of x, y, z columns; metres, sensor frame
        Invalid points (NaN or (0, 0, 0)) allowed. Columns may be the zero-copy
        views of :func:`push_perception.cloud.xyz_columns` (fastest: only the
        points above the floor are ever copied).
    config : SegmentationConfig
    timings : dict or None
        Filled with seconds per stage: valid, transform, crop, voxel, cluster,
        (edges,) objects.

    Returns
    -------
    objects : list of SegmentedObject, largest first (id 0)

    Raises
    ------
    ValueError
        ``xyz`` not of shape (..., 3), or more than ``config.max_points`` points.
    """
    clock = _Clock(timings)
    pts, labels, _ = label_cloud(xyz, config, clock)
    objects = objects_from_labels(pts, labels)
    clock.lap('objects')
    return objects


def label_cloud(
        xyz: ArrayLike, config: SegmentationConfig, clock: '_Clock | None' = None,
) -> tuple[NDArray, NDArray[np.intp], NDArray[np.intp]]:
    """Cluster label of every point kept by the crop (the core of :func:`segment_cloud`).

    Returns
    -------
    points : (m, 3) float, metres, bin frame
        The valid points inside the bin, above the floor and away from the walls.
    labels : (m,) intp
        Object id per point (0 = largest), -1 for points of dropped clusters.
    index : (m,) intp
        Flat (C-order) index of each point in ``xyz`` reshaped to (n, 3).
    """
    x, y, z, shape = _columns(xyz)
    if x.size > config.max_points:
        raise ValueError(f'expected at most max_points = {config.max_points} points, '
                         f'got {x.size}')
    clock = clock or _Clock(None)
    # NaN points need no mask: they stay NaN through the transform and fail every
    # crop comparison. (0, 0, 0) points map to t, the sensor origin in the bin
    # frame; they need a mask only if that origin lies inside the kept z range
    # (a sensor above the bin, the usual case, removes them with the crop).
    t_z = config.sensor_to_bin[2]
    mask_zeros = config.floor_margin < t_z <= config.bin_size[2]
    clock.lap('valid')
    if config.refit_floor:
        pts = transform_points(matrix_from_pose(config.sensor_to_bin),
                               np.stack([x, y, z], axis=1))
        keep = ((x != 0) | (y != 0) | (z != 0)) & np.isfinite(pts).all(axis=1)
        height = height_above_plane(pts, fit_floor_plane(pts[keep], config.floor_band))
        clock.lap('transform')
        index = np.flatnonzero(keep & interior_mask(
            pts, config.bin_size, config.floor_margin, config.wall_margin, height))
        pts = pts[index]
    else:
        # Most of a bin frame is floor: chunk by chunk, compute bin z (one row of R)
        # of every point, then the full transform and the crop of the few points
        # between floor margin and wall top only, while the chunk is in cache.
        # Same arithmetic as transform_points + interior_mask on every point; the
        # (n, 3) copy of the whole cloud is never made.
        index, pts = _interior_points(x, y, z, config, mask_zeros)
        clock.lap('transform')
    clock.lap('crop')
    if config.voxel_size > 0 and pts.shape[0]:
        origin = (-np.asarray(config.bin_size) * [0.5, 0.5, 0.0]
                  if config.voxel_origin is None else np.asarray(config.voxel_origin))
        voxels, inverse, cells = voxel_downsample(pts, config.voxel_size, origin=origin,
                                                  return_cells=True)
    else:
        voxels, inverse, cells = pts, np.arange(pts.shape[0]), None
    clock.lap('voxel')
    labels = euclidean_clusters(voxels, config.cluster_tolerance, config.min_cluster_size,
                                config.max_cluster_size, cells, config.voxel_size)
    clock.lap('cluster')
    labels = labels[inverse]
    if config.segmentation_method == 'edges' and shape is not None and pts.shape[0]:
        labels = _split_edges(pts, labels, index, shape, (x, y, z), config)
        clock.lap('edges')
    return pts, labels, index


def _split_edges(pts: NDArray, labels: NDArray[np.intp], index: NDArray[np.intp],
                 shape: tuple[int, int], cols: tuple, config: SegmentationConfig
                 ) -> NDArray[np.intp]:
    """Labels of :func:`push_perception.edges.split_and_merge`, largest first (from its
    :func:`~push_perception.edges.piece_ids_and_sizes`: no shifts by one over the
    points, no second count)."""
    params = EdgeParams(depth_jump=config.depth_jump, crease_angle=config.crease_angle,
                        merge_distance=config.cluster_tolerance)
    h, w = shape
    s = block_size(w, params)
    hb, wb = h // s, w // s
    # Validity of one pixel per block (the top-left): floor and walls separate,
    # invalid pixels do not. NaN fails isfinite; the driver's invalid (0, 0, 0) has
    # z = 0, which no valid point in front of the sensor has.
    z = cols[2].reshape(h, w)[:hb * s:s, :wb * s:s]
    valid = np.isfinite(z) & (z != 0)
    ids, sizes = piece_ids_and_sizes(pts, labels, index, shape, valid,
                                     config.sensor_to_bin[:3], params)
    # Largest first (ties: the lower piece index, itself deterministic).
    sizes = sizes[1:]
    order = np.argsort(-sizes, kind='stable')
    rank = np.full(sizes.shape[0] + 1, -1, dtype=np.intp)
    rank[1 + order[sizes[order] > 0]] = np.arange(int((sizes > 0).sum()))
    return rank[ids]


def _columns(xyz: ArrayLike | tuple
             ) -> tuple[NDArray, NDArray, NDArray, tuple[int, int] | None]:
    """x, y, z of an (n, 3) or (h, w, 3) array, or a triple of same-shape columns,
    and the image shape (h, w) of an organised cloud (None for an (n, 3) one or a
    single row)."""
    if isinstance(xyz, tuple) and len(xyz) == 3:
        cols = [np.asarray(c) for c in xyz]
        if len({c.shape for c in cols}) != 1:
            raise ValueError(f'expected x, y, z columns of one shape, '
                             f'got {[c.shape for c in cols]}')
    else:
        pts = np.asarray(xyz)
        if pts.ndim not in (2, 3) or pts.shape[-1] != 3:
            raise ValueError(f'expected (n, 3) or (h, w, 3) points, got shape {pts.shape}')
        cols = [pts[..., 0], pts[..., 1], pts[..., 2]]
    if cols[0].dtype.kind != 'f' or cols[0].dtype.itemsize > 4:
        cols = [c.astype(np.float64) for c in cols]
    # Flat views (no copy unless rows are padded), so kept points are gathered by
    # flat index.
    # A PointCloud2 of height 1 is unorganised (the ROS convention): no image.
    shape = tuple(cols[0].shape) if cols[0].ndim == 2 and cols[0].shape[0] > 1 else None
    cols = [c.reshape(-1) for c in cols]
    return cols[0], cols[1], cols[2], shape


def _interior_points(x: NDArray, y: NDArray, z: NDArray, config: SegmentationConfig,
                     mask_zeros: bool, chunk: int = 32768) -> tuple[NDArray[np.intp], NDArray]:
    """Flat indices and bin-frame coordinates of the points kept by the crop.

    Works through the cloud in chunks of ``chunk`` points (a loop over chunks, not
    points) so that the strided column reads of a chunk hit the cache: bin z of
    every point of the chunk (one row of R, into a contiguous buffer), then bin x,
    y of the points with ``floor_margin < z <= H`` only, then
    :func:`push_perception.filters.interior_mask_columns` on those.

    Returns
    -------
    index : (m,) intp
        Flat index of each kept point.
    points : (m, 3) float32 (float64 for float64 columns), metres, bin frame
        Bit for bit what ``transform_points`` gives for float32 points (float64: the
        same column arithmetic, where ``transform_points`` uses a matmul).
    """
    p = check_pose(config.sensor_to_bin)
    dtype = np.dtype(np.float32 if x.dtype.itemsize <= 4 else np.float64)
    # The casts of transform_points, so that the arithmetic is the same.
    rot = matrix_from_quaternion(p[3:]).astype(dtype)
    t = p[:3].astype(dtype)
    lo, hi = dtype.type(config.floor_margin), dtype.type(config.bin_size[2])
    if (x.dtype == np.float32 and (np.count_nonzero(rot, axis=1) == 1).all()
            and (np.count_nonzero(rot, axis=0) == 1).all()):
        exact = _axis_intervals(tuple(rot.reshape(-1).tolist()), tuple(t.tolist()),
                                config.bin_size, config.floor_margin, config.wall_margin)
        if exact is not None:
            return _interior_points_axis_aligned(x, y, z, mask_zeros, rot, t, exact,
                                                 4 * chunk)
    if rot[2, 0] == 0 and rot[2, 1] == 0 and rot[2, 2] != 0:
        # Larger chunks: two operations per point on the strided column, then work on
        # the candidates only; at 32k points the ~30 numpy calls per chunk cost more
        # than the cache misses that 128k-point chunks add.
        return _interior_points_from_z(x, y, z, config, mask_zeros, rot, t, 4 * chunk)
    zb = np.empty(min(chunk, x.shape[0]), dtype=dtype)
    tmp = np.empty_like(zb)
    index, kept = [], []
    for s in range(0, x.shape[0], chunk):
        e = min(x.shape[0], s + chunk)
        cols = (x[s:e], y[s:e], z[s:e])
        a = _row_into(cols, rot[2], t[2], zb[:e - s], tmp[:e - s], skip_zeros=True)
        keep = (a > lo) & (a <= hi)  # a superset: interior_mask decides below
        if mask_zeros:
            keep &= (cols[0] != 0) | (cols[1] != 0) | (cols[2] != 0)
        loc = np.flatnonzero(keep)
        if loc.shape[0] == 0:
            continue
        sub = [c[loc] for c in cols]  # gathers from the chunk, in cache
        scratch = np.empty(loc.shape[0], dtype=dtype)
        bin_x, bin_y = (_row_into(sub, rot[k], t[k], np.empty(loc.shape[0], dtype=dtype),
                                  scratch) for k in range(2))
        bin_z = a[loc]  # bin z is already known
        inside = np.flatnonzero(interior_mask_columns(
            bin_x, bin_y, bin_z, config.bin_size, config.floor_margin, config.wall_margin))
        index.append(loc[inside] + s)
        kept.append([bin_x[inside], bin_y[inside], bin_z[inside]])
    return _stack_kept(index, kept, dtype)


def _interval_finder(col: NDArray, lo, hi, chunk: int):
    """``find(s, e)``: the indices into ``col[s:e]`` (``e - s <= chunk``) of values in
    ``[lo, hi]``. For native float32 and ``lo > 0``, one integer comparison on the
    float's bits (positive floats order as their bit patterns; NaN and negatives fall
    outside), into one reused buffer; else two comparisons."""
    if col.dtype == np.float32 and col.dtype.isnative and lo > 0:
        bits, lo_bits = col.view(np.int32), np.float32(lo).view(np.int32)
        width = np.uint32(np.float32(hi).view(np.int32) - lo_bits)
        diff = np.empty(min(chunk, col.shape[0]), dtype=np.int32)

        def find(s, e):
            d = np.subtract(bits[s:e], lo_bits, out=diff[:e - s])  # wraps: fine
            return np.flatnonzero(d.view(np.uint32) <= width)
    else:
        def find(s, e):
            return np.flatnonzero((col[s:e] >= lo) & (col[s:e] <= hi))
    return find


def _interior_points_from_z(x: NDArray, y: NDArray, z: NDArray, config: SegmentationConfig,
                            mask_zeros: bool, rot: NDArray, t: NDArray, chunk: int
                            ) -> tuple[NDArray[np.intp], NDArray]:
    """:func:`_interior_points` for a sensor whose z axis is the bin's (a camera
    looking straight down, the cell's): bin z depends on sensor z alone.

    Chunk by chunk, the candidates are selected by sensor z in an interval widened
    well beyond rounding, so that it holds every point the exact test keeps; the
    exact arithmetic (bin z, then x, y and the crop) runs on the candidates only
    (the third of a frame above the floor). For positive native float32 z the
    interval test is one integer comparison on the float's bits (positive floats
    order as their bit patterns; NaN and negatives fall outside): two operations on
    the strided column instead of five. When bin x and y also each depend on one
    sensor coordinate (R a signed permutation, the cell's), the candidates are
    narrowed by widened intervals of those before the rest is gathered and
    transformed (:func:`_axis_prefilter`): about 40 % of the z candidates are the
    walls' and the rim's, outside the bin's x, y range.
    """
    dtype = rot.dtype
    r, tz = float(rot[2, 2]), float(t[2])
    ends = sorted(((config.floor_margin - tz) / r, (config.bin_size[2] - tz) / r))
    pad = 1e-4 * max(abs(ends[0]), abs(ends[1])) + 1e-6
    z_lo, z_hi = dtype.type(ends[0] - pad), dtype.type(ends[1] + pad)
    in_z = _interval_finder(z, z_lo, z_hi, chunk)
    axis_cols, axis_bounds = _axis_prefilter((x, y, z), rot, t, config, dtype)
    index, kept = [], []
    for s in range(0, x.shape[0], chunk):  # chunks, not points: gathers stay in cache
        e = min(x.shape[0], s + chunk)
        loc = in_z(s, e)
        if loc.shape[0] == 0:
            continue
        if axis_cols is not None:
            # Narrow by sensor x, then y, before gathering the rest: each bin
            # coordinate depends on one sensor coordinate (widened intervals again;
            # the exact crop below decides).
            for col, (c_lo, c_hi) in zip(axis_cols, axis_bounds):
                v = col[s:e][loc]
                loc = loc[(v >= c_lo) & (v <= c_hi)]
            if loc.shape[0] == 0:
                continue
        sub = [c[s:e][loc] for c in (x, y, z)]
        n = loc.shape[0]
        bin_z = _row_into(sub, rot[2], t[2], np.empty(n, dtype=dtype), np.empty(n, dtype),
                          skip_zeros=True)
        bin_x, bin_y = (_row_into(sub, rot[k], t[k], np.empty(n, dtype=dtype),
                                  np.empty(n, dtype), skip_zeros=True) for k in range(2))
        keep = interior_mask_columns(bin_x, bin_y, bin_z, config.bin_size,
                                     config.floor_margin, config.wall_margin)
        if mask_zeros:
            keep &= (sub[0] != 0) | (sub[1] != 0) | (sub[2] != 0)
        inside = np.flatnonzero(keep)
        index.append(loc[inside] + s)
        kept.append([bin_x[inside], bin_y[inside], bin_z[inside]])
    return _stack_kept(index, kept, dtype)


def _ordered(v: NDArray[np.float32]) -> NDArray[np.int64]:
    """float32 values as integers of the same order (-0 just below +0)."""
    b = v.view(np.int32).astype(np.int64)
    return np.where(b < 0, -(b & 0x7fffffff) - 1, b)


def _from_ordered(k: NDArray[np.int64]) -> NDArray[np.float32]:
    """Inverse of :func:`_ordered`."""
    b = np.where(k < 0, (-(k + 1)) | -0x80000000, k).astype(np.int32)
    return b.view(np.float32)


@functools.lru_cache(maxsize=16)
def _axis_intervals(rot_flat: tuple, t_flat: tuple, bin_size: tuple, floor_margin: float,
                    wall_margin: float, window: int = 4096) -> list | None:
    """For R a signed permutation and float32 columns: per bin axis k, the sensor
    column j it depends on and the exact closed interval of float32 sensor values
    that the crop keeps on that axis: [(j, lo, hi)] * 3, or None.

    Bin coordinate k is ``fl(fl(c * r) + t)`` (:func:`_row_into` with one term),
    monotone in the sensor value ``c``; each crop condition of
    :func:`~push_perception.filters.interior_mask_columns` is an interval of it, so
    the values kept form an interval of ``c``. Its ends are found by evaluating that
    very arithmetic and those very comparisons on every float32 within ``window``
    steps of the real-valued ends; None (the general path) unless each window holds
    exactly one change from dropped to kept. Cached per pose and bin (R row-major
    and t as tuples of their float32 values).
    """
    dtype = np.dtype(np.float32)
    rot = np.asarray(rot_flat, dtype=dtype).reshape(3, 3)
    t = np.asarray(t_flat, dtype=dtype)
    length, width, height = bin_size
    hx, hy = length / 2 - wall_margin, width / 2 - wall_margin
    mid = (floor_margin + height) / 2
    real = [(-hx, hx), (-hy, hy), (floor_margin, height)]
    out = []
    for k in range(3):
        j = int(np.flatnonzero(rot[k])[0])
        r, tk = rot[k, j], t[k]

        def kept(c: NDArray) -> NDArray[np.bool_]:
            b = np.multiply(c, r)
            b += tk
            probe = [np.zeros_like(b), np.zeros_like(b), np.full_like(b, mid)]
            probe[k] = b
            return interior_mask_columns(*probe, bin_size, floor_margin, wall_margin)

        ends = sorted((float((real[k][0] - float(tk)) / float(r)),
                       float((real[k][1] - float(tk)) / float(r))))
        found = []
        for side, end in enumerate(ends):
            centre = int(_ordered(np.array([end], dtype=dtype))[0])
            probes = _from_ordered(np.arange(centre - window, centre + window + 1))
            ok = kept(probes)
            change = np.flatnonzero(ok[1:] != ok[:-1])
            if not np.isfinite(probes).all() or change.shape[0] != 1 \
                    or ok[0] == (side == 0):
                return None
            found.append(probes[change[0] + (1 if side == 0 else 0)])
        if not found[0] <= found[1]:
            return None
        out.append((j, found[0], found[1]))
    return out


def _interior_points_axis_aligned(x: NDArray, y: NDArray, z: NDArray, mask_zeros: bool,
                                  rot: NDArray, t: NDArray, exact: list, chunk: int
                                  ) -> tuple[NDArray[np.intp], NDArray]:
    """:func:`_interior_points` for float32 columns and R a signed permutation (a
    camera looking straight down, the cell's): the crop is three exact intervals of
    sensor coordinates (:func:`_axis_intervals`), so bin coordinates are computed
    for the kept points only, with :func:`_row_into`'s arithmetic.

    Chunk by chunk: the bin z interval first, on the strided column of every point
    (for a positive interval and native floats, one integer comparison on the
    float's bits: positive floats order as their bit patterns, NaN and negatives
    fall outside); then the bin x and y intervals on the candidates only.
    """
    cols = (x, y, z)
    (jz, z_lo, z_hi), others = exact[2], exact[:2]
    zc = cols[jz]
    in_z = _interval_finder(zc, z_lo, z_hi, chunk)
    index, kept = [], []
    for s in range(0, x.shape[0], chunk):  # chunks, not points: gathers stay in cache
        e = min(x.shape[0], s + chunk)
        loc = in_z(s, e)
        for j, c_lo, c_hi in others:
            v = cols[j][s:e][loc]
            loc = loc[(v >= c_lo) & (v <= c_hi)]
        if mask_zeros and loc.shape[0]:
            sub = [c[s:e][loc] for c in cols]
            loc = loc[(sub[0] != 0) | (sub[1] != 0) | (sub[2] != 0)]
        if loc.shape[0] == 0:
            continue
        n = loc.shape[0]
        sub = [c[s:e][loc] for c in cols]
        index.append(loc + s)
        kept.append([_row_into(sub, rot[k], t[k], np.empty(n, dtype=np.float32),
                               np.empty(n, dtype=np.float32), skip_zeros=True)
                     for k in range(3)])
    return _stack_kept(index, kept, np.dtype(np.float32))


def _axis_prefilter(cols: tuple, rot: NDArray, t: NDArray, config: SegmentationConfig,
                    dtype: np.dtype) -> tuple[list | None, list]:
    """Sensor columns and widened intervals that hold every point of the crop's bin
    x and y ranges, when bin x and y each depend on one sensor coordinate (R a
    signed permutation, as for a camera looking straight down); (None, []) else.

    The intervals are widened well beyond rounding, so they select a superset of
    the exact crop (which still runs on what they keep): the points kept are the
    same."""
    picked, bounds = [], []
    half = (config.bin_size[0] / 2 - config.wall_margin,
            config.bin_size[1] / 2 - config.wall_margin)
    for k in range(2):
        nonzero = np.flatnonzero(rot[k])
        if nonzero.shape[0] != 1:
            return None, []
        j = int(nonzero[0])
        r, tk = float(rot[k, j]), float(t[k])
        ends = sorted(((-half[k] - tk) / r, (half[k] - tk) / r))
        pad = 1e-4 * max(abs(ends[0]), abs(ends[1])) + 1e-6
        picked.append(cols[j])
        bounds.append((dtype.type(ends[0] - pad), dtype.type(ends[1] + pad)))
    return picked, bounds


def _stack_kept(index: list, kept: list, dtype: np.dtype) -> tuple[NDArray[np.intp], NDArray]:
    """The chunks' kept indices and (m, 3) points."""
    points = np.empty((sum(i.shape[0] for i in index), 3), dtype=dtype)
    for k in range(3):  # three columns, not a loop over points
        points[:, k] = np.concatenate([c[k] for c in kept]) if kept else []
    return (np.concatenate(index) if index else np.zeros(0, dtype=np.intp)), points


def _row_into(cols: Sequence[NDArray], row: NDArray, t: np.floating, out: NDArray,
              tmp: NDArray, skip_zeros: bool = False) -> NDArray:
    """``row . p + t`` per point into ``out``, in transform_points' order of operations.

    ``skip_zeros`` leaves out the terms whose coefficient is exactly 0 (a camera
    looking straight down: bin z from sensor z alone). The value is the same for
    finite coordinates (adding x * 0 = +-0 changes nothing but the sign of a zero);
    a NaN or inf in a skipped coordinate no longer reaches bin z, but it still
    reaches bin x or y (R's column of that coordinate has a non-zero entry there),
    which fail the crop, so the points kept are the same.
    """
    terms = [k for k in range(3) if not (skip_zeros and row[k] == 0)] or [2]
    np.multiply(cols[terms[0]], row[terms[0]], out=out)
    for k in terms[1:]:
        np.multiply(cols[k], row[k], out=tmp)
        out += tmp
    out += t
    return out


class _Clock:
    """Lap timer writing into an optional dict."""

    def __init__(self, timings: dict | None) -> None:
        self.timings = timings
        self.last = time.perf_counter()

    def lap(self, name: str) -> None:
        if self.timings is not None:
            now = time.perf_counter()
            self.timings[name] = now - self.last
            self.last = now
