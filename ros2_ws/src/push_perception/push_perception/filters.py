"""Bin-frame filtering: interior crop, floor and wall removal, voxel downsampling.

The bin geometry is known (``bin_size = [L, W, H]``, origin at the centre of the
floor, z up), so floor and walls are removed by margins around their known planes
rather than by searching for planes. :func:`fit_floor_plane` optionally refits the
floor (robust least squares) to absorb a small calibration error in
``sensor_to_bin``: heights above the refit plane decide what is floor, while point
coordinates stay in the calibrated bin frame.
"""

import functools

import numpy as np
from numpy.typing import ArrayLike, NDArray

from push_core.validation import check_bin_size, check_points


def interior_mask(points: ArrayLike, bin_size: ArrayLike, floor_margin: float = 0.0,
                  wall_margin: float = 0.0,
                  floor_height: NDArray | None = None) -> NDArray[np.bool_]:
    """Points inside the bin, above the floor margin and away from the walls.

    Parameters
    ----------
    points : (n, 3) float, metres, bin frame
    bin_size : (3,) float, [L, W, H] metres
    floor_margin : float, metres
        Points with height ``<= floor_margin`` are floor.
    wall_margin : float, metres
        Points within this distance of a wall plane are wall.
    floor_height : (n,) float or None
        Height of each point above the floor; None means its z (the floor is
        the plane z = 0), else e.g. from :func:`height_above_plane`.

    Returns
    -------
    mask : (n,) bool
        ``|x| <= L/2 - wall_margin``, ``|y| <= W/2 - wall_margin``,
        ``floor_margin < height`` and ``z <= H``.
    """
    pts = check_points(points, keep_float32=True, finite=False)
    z = pts[:, 2] if floor_height is None else floor_height
    return interior_mask_columns(pts[:, 0], pts[:, 1], pts[:, 2], bin_size, floor_margin,
                                 wall_margin, z)


def interior_mask_columns(x: NDArray, y: NDArray, z: NDArray, bin_size: ArrayLike,
                          floor_margin: float = 0.0, wall_margin: float = 0.0,
                          floor_height: NDArray | None = None) -> NDArray[np.bool_]:
    """:func:`interior_mask` of points given as x, y, z columns (n,) each (no copy)."""
    length, width, height = check_bin_size(bin_size)
    if floor_margin < 0 or wall_margin < 0:
        raise ValueError(f'expected margins >= 0, got floor {floor_margin}, '
                         f'wall {wall_margin}')
    hx, hy = length / 2 - wall_margin, width / 2 - wall_margin
    x, y, z = np.asarray(x), np.asarray(y), np.asarray(z)
    above = z if floor_height is None else np.asarray(floor_height)
    return ((np.abs(x) <= _as_column_scalar(hx, x.dtype))
            & (np.abs(y) <= _as_column_scalar(hy, y.dtype))
            & (above > _as_column_scalar(floor_margin, above.dtype))
            & (z <= _as_column_scalar(height, z.dtype)))


@functools.lru_cache(maxsize=64)
def _as_column_scalar(value: float, dtype: np.dtype) -> float | np.floating:
    """``value`` in a column's float ``dtype``, giving the same ``<=`` and ``>`` results.

    numpy compares a float32 column with an np.float64 scalar in float64 (a float64
    copy of the column per comparison); with a Python float, in float32 after
    rounding the value to nearest. For float32 ``v`` and real ``t``, ``v <= t`` and
    ``v > t`` equal ``v <= f`` and ``v > f`` with ``f`` the largest float32 not above
    ``t``: so the comparisons stay in float32 with unchanged results. Cached: the
    crop calls it per chunk with the same bounds.
    """
    if dtype.kind != 'f' or dtype.itemsize >= 8 or type(value) in (float, int):
        return value  # float64, or numpy's own (weak scalar) rule already
    t = float(value)
    f = np.float32(t) if dtype.itemsize == 4 else np.float16(t)
    return np.nextafter(f, f.dtype.type(-np.inf)) if float(f) > t else f  # float64 compare


def fit_floor_plane(points: ArrayLike, band: float = 0.01,
                    iterations: int = 3) -> NDArray[np.float64]:
    """Robust least-squares plane ``z = a x + b y + c`` through the floor points.

    Starts from the points with ``|z| < band`` (the calibrated floor), then
    re-fits on the points within 3 sigma of the previous fit, ``iterations`` times.

    Parameters
    ----------
    points : (n, 3) float, metres, bin frame
    band : float, metres
    iterations : int

    Returns
    -------
    plane : (3,) float64, (a, b, c)
        (0, 0, 0) when fewer than 3 points lie in the band.
    """
    pts = check_points(points, keep_float32=True, finite=False).astype(np.float64)
    sel = np.abs(pts[:, 2]) < band
    plane = np.zeros(3)
    for _ in range(iterations):  # a few refits of the whole set, not a loop over points
        if sel.sum() < 3:
            break
        a = np.column_stack([pts[sel, 0], pts[sel, 1], np.ones(sel.sum())])
        plane, *_ = np.linalg.lstsq(a, pts[sel, 2], rcond=None)
        resid = pts[:, 2] - (plane[0] * pts[:, 0] + plane[1] * pts[:, 1] + plane[2])
        sigma = max(float(np.std(resid[sel])), 1e-4)
        sel = np.abs(resid) < min(3 * sigma, band)
    return plane


def height_above_plane(points: ArrayLike, plane: ArrayLike) -> NDArray:
    """Vertical height of points above ``z = a x + b y + c``; (n,) same dtype."""
    pts = check_points(points, keep_float32=True, finite=False)
    a, b, c = np.asarray(plane, dtype=np.float64)
    return pts[:, 2] - (a * pts[:, 0] + b * pts[:, 1] + c)


def voxel_downsample(points: ArrayLike, voxel_size: float,
                     origin: ArrayLike | None = None,
                     max_dense_cells: int = 20_000_000, return_cells: bool = False,
                     ) -> tuple[NDArray, NDArray[np.intp]] | tuple[NDArray, NDArray[np.intp],
                                                                   NDArray[np.intp]]:
    """Voxel-grid downsampling: one point per occupied voxel, the mean of its points.

    Parameters
    ----------
    points : (n, 3) float, metres
    voxel_size : float, metres, > 0
    origin : (3,) float or None
        A corner of the voxel grid; None uses the points' minimum.
    max_dense_cells : int
        When the grid spanned by the points has at most this many cells, voxels
        are counted with ``np.bincount`` on a dense index (O(n), no sort);
        otherwise with ``np.unique``.
    return_cells : bool
        Also return the integer cell of every voxel.

    Returns
    -------
    centroids : (m, 3) float, the input's dtype rule (float32 or float64)
        Ordered by linear voxel index (deterministic for a given input).
    inverse : (n,) intp
        ``inverse[i]`` is the row of ``centroids`` holding point ``i``.
    cells : (m, 3) intp, only with ``return_cells``
        Integer (x, y, z) cell of each voxel, counted from the lowest occupied cell
        along each axis: voxel ``j`` holds the points with
        ``floor((p - origin) / voxel_size) - lowest == cells[j]``, so its centroid
        lies in that cell (up to rounding), which
        :func:`push_perception.clustering.grid_components` relies on.
    """
    pts = check_points(points, keep_float32=True, finite=False)
    if not voxel_size > 0:
        raise ValueError(f'expected voxel_size > 0, got {voxel_size}')
    if pts.shape[0] == 0:
        empty = pts.copy(), np.zeros(0, dtype=np.intp)
        return empty + (np.zeros((0, 3), dtype=np.intp),) if return_cells else empty
    cols = [pts[:, k] for k in range(3)]  # 1-D work: axis=0 reductions on (n, 3) are slow
    lo = ([c.min() for c in cols] if origin is None
          else np.asarray(origin, dtype=pts.dtype).tolist())
    size = pts.dtype.type(voxel_size)
    cell = [np.floor((c - pts.dtype.type(o)) / size).astype(np.int64) for c, o in zip(cols, lo)]
    for c in cell:
        c -= c.min()  # an origin above the minimum must not give negative cells
    dims = [int(c.max()) + 1 for c in cell]
    key = (cell[2] * dims[1] + cell[1]) * dims[0] + cell[0]
    if int(np.prod(dims)) <= max_dense_cells:
        counts = np.bincount(key, minlength=int(np.prod(dims)))
        occupied = np.flatnonzero(counts != 0)  # on a bool mask: 8x faster than on int64
        remap = np.zeros(counts.shape[0], dtype=np.intp)
        remap[occupied] = np.arange(occupied.shape[0])
        inverse = remap[key]
        counts = counts[occupied]
    else:
        occupied, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
        inverse = inverse.reshape(-1)
    m = counts.shape[0]
    centroids = np.empty((m, 3), dtype=pts.dtype)
    for k in range(3):  # per coordinate, not per point
        centroids[:, k] = np.bincount(inverse, weights=cols[k], minlength=m) / counts
    if not return_cells:
        return centroids, inverse
    occupied = occupied.astype(np.intp)
    cells = np.stack([occupied % dims[0], occupied // dims[0] % dims[1],
                      occupied // (dims[0] * dims[1])], axis=1)
    return centroids, inverse, cells
