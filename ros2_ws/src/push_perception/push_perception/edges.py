"""Edge-aware segmentation of an organised cloud (no rclpy).

Euclidean clusters (:mod:`push_perception.clustering`) join objects that touch. This
module splits each cluster along the image's edges and merges the pieces of one object
back, on a block image of the organised cloud (``block`` x ``block`` pixels averaged,
so that normals are not dominated by the sensor's per-pixel noise):

1. depth discontinuities, relative to depth as in PCL's ``OrganizedEdgeDetection``:
   4-neighbours whose ranges differ by more than ``depth_jump`` times the nearer range;
   the farther (occluded) block is the edge, so that edges form a barrier between the
   two sides under 4-connectivity;
2. concave creases from the normals: the convexity criterion of LCCP (Stein et al.,
   CVPR 2014, section 3.2): two surface elements at ``x1``, ``x2`` with normals ``n1``,
   ``n2`` are convexly connected when ``(n1 - n2) . (x1 - x2) / |x1 - x2| >= 0``; a
   block whose neighbours on either side (rows or columns) are concavely connected,
   by more than the angle ``crease_angle`` between their normals, is a crease;
3. connected components (4-connectivity) of the blocks that are neither edges nor
   creases, within one Euclidean cluster;
4. merging, LCCP's region growing across convex connections: pieces whose common
   border (across edge, crease and invalid blocks, never across floor or wall
   blocks, which are observed surface between objects) is mostly convexly
   connected, without depth jump and within ``merge_distance``, are one object.

Invalid pixels (NaN or (0, 0, 0)) are neither edges nor surface: they neither
separate nor join, and pieces on either side of them can be merged.
"""

from dataclasses import dataclass
import functools
import math

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components


@dataclass(frozen=True)
class EdgeParams:
    """Parameters of :func:`split_and_merge`.

    Attributes
    ----------
    depth_jump : float
        Relative depth discontinuity (PCL's ``depth_discontinuation_threshold``):
        neighbours whose ranges differ by more than this times the nearer range.
    crease_angle : float, radians
        Concave connections whose normals differ by less are convex (LCCP's
        concavity tolerance).
    merge_distance : float, metres
        Pieces farther apart than this across their border are never merged.
    block : int
        Block size in pixels; 0 = blocks of about 3.5 mm at the cell's bin floor
        (``ceil(width / 215)``: 3 at 640 pixels, 5 at 1032, 10 at 2064).
    min_blocks : int
        Pieces of fewer blocks are not objects; their points join the nearest piece.
    """

    depth_jump: float = 0.01
    crease_angle: float = math.radians(25.0)
    merge_distance: float = 0.01
    block: int = 0
    min_blocks: int = 6

    def __post_init__(self) -> None:
        checks = [('depth_jump', self.depth_jump > 0),
                  ('crease_angle', 0 <= self.crease_angle < np.pi),
                  ('merge_distance', self.merge_distance >= 0),
                  ('block', self.block >= 0), ('min_blocks', self.min_blocks >= 1)]
        for name, ok in checks:
            if not ok:
                raise ValueError(f'expected a valid {name} (see EdgeParams), got '
                                 f'{getattr(self, name)!r}')


def block_size(width: int, params: EdgeParams) -> int:
    """Block size in pixels for an image ``width`` pixels wide."""
    return params.block or max(1, -(-width // 215))


def split_and_merge(points: ArrayLike, labels: ArrayLike, index: ArrayLike,
                    shape: tuple[int, int], valid: ArrayLike, origin: ArrayLike,
                    params: EdgeParams = EdgeParams()) -> NDArray[np.intp]:
    """Split Euclidean clusters along depth edges and creases, merge convex pieces.

    :func:`piece_ids` minus one: piece index per point, -1 for none.
    """
    return piece_ids(points, labels, index, shape, valid, origin, params) - 1


def piece_ids(points: ArrayLike, labels: ArrayLike, index: ArrayLike,
              shape: tuple[int, int], valid: ArrayLike, origin: ArrayLike,
              params: EdgeParams = EdgeParams()) -> NDArray[np.intp]:
    """Split Euclidean clusters along depth edges and creases, merge convex pieces.

    :func:`piece_ids_and_sizes` without the sizes; see there.
    """
    return piece_ids_and_sizes(points, labels, index, shape, valid, origin, params)[0]


def piece_ids_and_sizes(points: ArrayLike, labels: ArrayLike, index: ArrayLike,
                        shape: tuple[int, int], valid: ArrayLike, origin: ArrayLike,
                        params: EdgeParams = EdgeParams()
                        ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Split Euclidean clusters along depth edges and creases, merge convex pieces.

    Parameters
    ----------
    points : (m, 3) float, metres, bin frame
        The kept points (inside the bin, above the floor).
    labels : (m,) int
        Euclidean cluster of each point, -1 for none.
    index : (m,) int
        Flat pixel index (row-major in ``shape``) of each point.
    shape : (h, w)
        Image size.
    valid : (hb, wb) bool
        Whether the sensor gave a valid point at the top-left pixel of each block
        (``hb = h // block``, ``wb = w // block``): blocks with no kept point and a
        valid pixel are floor or wall (surface that separates), the others invalid.
    origin : (3,) float, metres, bin frame
        The sensor's position (ranges are measured from it).
    params : EdgeParams

    Returns
    -------
    ids : (m,) intp
        Piece id per point (not ordered, from 1; 0 for none); pieces never cross
        Euclidean clusters, and a cluster that leaves no piece of at least
        ``min_blocks`` blocks is one piece.
    sizes : (k,) intp
        ``np.bincount(ids)`` (the count the merge needs anyway, so not recounted).
    """
    pts = np.asarray(points)
    lab = np.asarray(labels, dtype=np.intp)
    idx = np.asarray(index, dtype=np.intp)
    h, w = shape
    if pts.ndim != 2 or pts.shape[1:] != (3,) or lab.shape != (pts.shape[0],) \
            or idx.shape != lab.shape:
        raise ValueError(f'expected (m, 3) points with (m,) labels and index, got '
                         f'{pts.shape}, {lab.shape}, {idx.shape}')
    out = np.zeros(lab.shape[0], dtype=np.intp)
    s = block_size(w, params)
    hb, wb = h // s, w // s
    if idx.shape[0] == 0 or hb == 0 or wb == 0:
        return out, np.bincount(out)
    if idx.min() < 0 or idx.max() >= h * w:
        raise ValueError(f'expected pixel indices in [0, {h * w}), got '
                         f'[{idx.min()}, {idx.max()}]')
    blk = _block_of_pixel(h, w, s)[idx]  # one gather instead of five passes
    inside = (lab >= 0) & (blk >= 0)
    if inside.all():  # the usual case: no copies
        inside = slice(None)
    elif not inside.any():
        return out, np.bincount(out)
    img = _block_image(pts if isinstance(inside, slice) else np.compress(inside, pts, axis=0),
                       lab[inside], blk[inside], hb, wb, origin)
    pieces = _pieces(img, params)
    merged = _merge(img, pieces, np.asarray(valid, dtype=bool), params)
    # The cluster of each merged piece (pieces never cross clusters); a point whose
    # block went to a piece of another cluster belongs to no piece.
    own = pieces > 0
    piece_cluster = np.full(int(merged.max()) + 1, -1, dtype=np.intp)
    piece_cluster[merged[own]] = img.cluster[own]
    seg = merged.reshape(-1)[blk[inside]]
    seg[piece_cluster[seg] != lab[inside]] = 0
    if isinstance(inside, slice):
        out = seg
    else:
        out[inside] = seg
    # A cluster with no piece left (all edge: a steep wall seen edge-on, or pieces
    # below min_blocks) stays the Euclidean cluster it was, not nothing.
    # The pieces left hold points of their own cluster only (masked above).
    sizes = np.bincount(seg, minlength=piece_cluster.shape[0])
    left = np.flatnonzero(sizes[1:]) + 1
    has_piece = np.zeros(int(lab.max()) + 1, dtype=bool)
    has_piece[piece_cluster[left]] = True
    if not has_piece.all():  # the usual case: every cluster has a piece
        orphan = (lab >= 0) & ~has_piece[np.maximum(lab, 0)]
        out[orphan] = out.max() + 1 + lab[orphan]
    if not (isinstance(inside, slice) and has_piece.all()):
        sizes = np.bincount(out)  # points outside or orphaned: count again
    return out, sizes


@functools.lru_cache(maxsize=4)
def _block_of_pixel(h: int, w: int, s: int) -> NDArray[np.intp]:
    """Block index (row-major on the (h // s, w // s) grid) of each flat pixel index
    of an (h, w) image, -1 for the pixels of the partial blocks at the right and
    bottom edges; read-only, cached per image and block size (intp: bincount and
    indexing would convert int32 on every call)."""
    hb, wb = h // s, w // s
    row = np.arange(h) // s
    col = np.arange(w) // s
    blk = np.where((row < hb)[:, None] & (col < wb)[None, :],
                   (row * wb)[:, None] + col[None, :], -1).astype(np.intp).reshape(-1)
    blk.flags.writeable = False
    return blk


@dataclass
class _BlockImage:
    """Per-block mean point, range, cluster and normal on the (hb, wb) block grid.

    Planar (3, hb, wb) float32 layout: per-coordinate arithmetic on contiguous planes
    is several times faster than reductions over a last axis of length 3.
    """

    xyz: NDArray          # (3, hb, wb) float32, NaN where no kept point
    rng: NDArray          # (hb, wb) float32, range from the sensor, NaN where none
    cluster: NDArray      # (hb, wb) intp, Euclidean cluster of the block, -1 none
    normal: NDArray       # (3, hb, wb) float32, unit, towards the sensor
    smooth: NDArray       # (3, hb, wb) float32, 3x3 mean of xyz (defined next to holes)

    @property
    def kept(self) -> NDArray[np.bool_]:
        return self.cluster >= 0


def _block_image(pts: NDArray, lab: NDArray, blk: NDArray, hb: int, wb: int,
                 origin: ArrayLike) -> _BlockImage:
    n = hb * wb
    cnt = np.bincount(blk, minlength=n)
    o = np.asarray(origin, dtype=np.float64)
    with np.errstate(invalid='ignore', divide='ignore'):
        # Relative to the sensor, so that float32 keeps sub-millimetre precision.
        xyz = np.stack([(np.bincount(blk, weights=pts[:, k], minlength=n) / cnt - o[k])
                        .astype(np.float32).reshape(hb, wb) for k in range(3)])
    cluster = np.full(n, -1, dtype=np.intp)
    cluster[blk] = lab  # a block on a cluster border takes one of them
    cluster = cluster.reshape(hb, wb)
    rng = np.sqrt(xyz[0] * xyz[0] + xyz[1] * xyz[1] + xyz[2] * xyz[2])
    normal, smooth = _normals(xyz, cluster >= 0)
    return _BlockImage(xyz, rng, cluster, normal, smooth)


def _normals(xyz: NDArray, kept: NDArray) -> tuple[NDArray, NDArray]:
    """Unit normals (towards the sensor at the origin of ``xyz``) of the 3x3-smoothed
    block image, from central differences, and that smoothed image; both defined
    where a neighbour is kept."""
    weight = _box3(kept.astype(np.float32))
    with np.errstate(invalid='ignore', divide='ignore'):
        smooth = [_box3(np.where(kept, c, np.float32(0))) / weight for c in xyz]  # 3 planes
    du, dv = [], []
    for c in smooth:
        u = np.full_like(c, np.nan)
        u[:, 1:-1] = c[:, 2:] - c[:, :-2]
        v = np.full_like(c, np.nan)
        v[1:-1] = c[2:] - c[:-2]
        du.append(u)
        dv.append(v)
    n = np.stack([du[1] * dv[2] - du[2] * dv[1], du[2] * dv[0] - du[0] * dv[2],
                  du[0] * dv[1] - du[1] * dv[0]])
    with np.errstate(invalid='ignore', divide='ignore'):
        norm = np.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
        # Towards the sensor: n . (0 - p) > 0.
        sign = np.where(n[0] * smooth[0] + n[1] * smooth[1] + n[2] * smooth[2] > 0,
                        -1, 1).astype(np.float32)
        n *= sign / norm
    return n, np.stack(smooth)


_CROSS = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))


def _box3(a: NDArray[np.float32]) -> NDArray[np.float32]:
    """3x3 sum with zeros outside (cv2's box filter: several times scipy's speed)."""
    return cv2.boxFilter(a, -1, (3, 3), normalize=False, borderType=cv2.BORDER_CONSTANT)


def _nearest_piece_pixel(pieces: NDArray[np.intp]) -> NDArray[np.intp]:
    """Flat index of the nearest pixel with a piece (> 0), for every pixel."""
    free = (pieces == 0).astype(np.uint8)  # cv2: distance to the nearest zero pixel
    _, ids = cv2.distanceTransformWithLabels(free, cv2.DIST_L2, 3,
                                             labelType=cv2.DIST_LABEL_PIXEL)
    seeds = np.flatnonzero(free.reshape(-1) == 0)
    pixel = np.zeros(int(ids.max()) + 1, dtype=np.intp)
    pixel[ids.reshape(-1)[seeds]] = seeds
    return pixel[ids.reshape(-1)].reshape(pieces.shape)


def _pieces(img: _BlockImage, params: EdgeParams) -> NDArray[np.intp]:
    """Connected pieces (labels >= 1, 0 none) of the blocks that are no edge."""
    kept = img.kept
    edge = ~kept.copy()
    r = np.where(kept, img.rng, np.nan)
    for axis in (0, 1):  # two directions, not a loop over points
        a, b = _pair_views(r, axis)
        ca, cb = _pair_views(img.cluster, axis)
        near = np.fmin(a, b)
        with np.errstate(invalid='ignore'):
            jump = np.abs(a - b) > params.depth_jump * near
        # The farther block is the edge; another cluster next door is one too.
        ea, eb = _pair_views(edge, axis)
        ea |= (jump & (a > b)) | ((ca != cb) & (cb >= 0))
        eb |= jump & (b > a)
    edge |= _creases(img, params.crease_angle)
    count, pieces = cv2.connectedComponents((~edge).astype(np.uint8), connectivity=4)
    pieces = pieces.astype(np.intp)
    pieces[edge] = 0
    sizes = np.bincount(pieces.reshape(-1), minlength=count)
    small = sizes < params.min_blocks
    small[0] = True
    pieces[small[pieces]] = 0
    return pieces


def _pair_views(a: NDArray, axis: int) -> tuple[NDArray, NDArray]:
    """Views of the first and second block of each 4-neighbour pair along ``axis``."""
    if axis == 0:
        return a[:-1], a[1:]
    return a[:, :-1], a[:, 1:]


def _concavity(x1: NDArray, n1: NDArray, x2: NDArray, n2: NDArray) -> NDArray:
    """LCCP's ``(n1 - n2) . (x1 - x2) / |x1 - x2|``: negative = concave.

    Coordinates first: (3, ...) arrays.
    """
    d = [a - b for a, b in zip(x1, x2)]
    dot = sum((p - q) * e for p, q, e in zip(n1, n2, d))
    with np.errstate(invalid='ignore', divide='ignore'):
        return dot / np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])


def _creases(img: _BlockImage, angle: float) -> NDArray[np.bool_]:
    """Blocks between two concavely connected neighbours (rows or columns)."""
    # For unit normals at angle beta, |n1 - n2| = 2 sin(beta / 2): the tolerance.
    tol = 2 * np.sin(angle / 2)
    crease = np.zeros(img.cluster.shape, dtype=bool)
    # Smoothed positions: a hole beside a crease block must not hide the crease
    # (invalid points are no surface, but the crease barrier must stay closed).
    x, n = img.smooth, img.normal
    with np.errstate(invalid='ignore'):
        c = _concavity(x[:, :, :-2], n[:, :, :-2], x[:, :, 2:], n[:, :, 2:])
        crease[:, 1:-1] |= c < -tol
        c = _concavity(x[:, :-2], n[:, :-2], x[:, 2:], n[:, 2:])
        crease[1:-1] |= c < -tol
    # One block of dilation closes the gaps that noise leaves in a crease line (the
    # blocks it takes join their nearest piece afterwards).
    return cv2.dilate(crease.view(np.uint8), _CROSS).view(bool)


def _merge(img: _BlockImage, pieces: NDArray[np.intp], valid: NDArray[np.bool_],
           params: EdgeParams) -> NDArray[np.intp]:
    """Every kept block labelled with its merged piece (0 for none); LCCP's merge."""
    hb, wb = pieces.shape
    if valid.shape != (hb, wb):
        raise ValueError(f'expected valid of shape {(hb, wb)}, got {valid.shape}')
    # Floor and walls (valid, not kept) separate; everything else takes the nearest
    # piece's label, so that pieces that face each other across edges, creases or
    # invalid blocks become 4-neighbours.
    surface = valid & ~img.kept
    src = _nearest_piece_pixel(pieces)
    filled = np.where(surface, 0, pieces.reshape(-1)[src.reshape(-1)].reshape(hb, wb))
    count = int(pieces.max()) + 1
    if count <= 2:
        return np.where(img.kept, filled, 0)
    flat_x, flat_n = img.xyz.reshape(3, -1), img.normal.reshape(3, -1)
    flat_r, flat_c = img.rng.reshape(-1), img.cluster.reshape(-1)
    a_all, b_all, ok_all = [], [], []
    for axis in (0, 1):  # two directions
        fa, fb = _pair_views(filled, axis)
        sa, sb = _pair_views(src, axis)
        sel = (fa != fb) & (fa > 0) & (fb > 0)
        ia, ib = sa[sel], sb[sel]
        # take: column gathers of a (3, n) array through [] are several times slower.
        xa, xb = np.take(flat_x, ia, axis=1), np.take(flat_x, ib, axis=1)
        close = np.sqrt(((xa - xb) ** 2).sum(axis=0)) <= params.merge_distance
        ra, rb = flat_r[ia], flat_r[ib]
        smooth = np.abs(ra - rb) <= params.depth_jump * np.minimum(ra, rb)
        convex = _concavity(xa, np.take(flat_n, ia, axis=1), xb,
                            np.take(flat_n, ib, axis=1)) >= -2 * np.sin(
            params.crease_angle / 2)
        same = flat_c[ia] == flat_c[ib]
        a_all.append(fa[sel])
        b_all.append(fb[sel])
        ok_all.append(close & smooth & convex & same)
    a, b, ok = (np.concatenate(v) for v in (a_all, b_all, ok_all))
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * count + hi
    total = np.bincount(key, minlength=count * count)
    good = np.bincount(key, weights=ok, minlength=count * count)
    pair = np.flatnonzero((total > 0) & (good * 2 > total))
    graph = coo_matrix((np.ones(pair.shape[0], dtype=np.int8),
                        (pair // count, pair % count)), shape=(count, count))
    _, comp = connected_components(graph, directed=False)
    comp = comp + 1
    comp[0] = 0
    return np.where(img.kept, comp[filled], 0)
