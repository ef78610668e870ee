"""The observed scene as the camera sees it: a height map of every observed point.

Grasps on observed input are planned on the points themselves (Dex-Net 2.0 samples jaw
grasps from a depth image's edges and normals; Dex-Net 3.0 judges a suction seal from the
points under the cup), never on a shape invented around them. A camera above the bin
sees top surfaces, so the scene becomes a 2.5D map on an xy grid of the bin frame:

- ``occupied``: per cell, the highest observed point; the column below it is occupied
  (the camera cannot see under a silhouette), and so is what lies in a point's shadow
  seen from the camera (the space behind each observed point along its camera ray, down
  to the floor); cells outside the bin interior are walls up to the wall height; an
  unobserved cell neither shadowed nor walled is the free floor (segmentation removed
  the floor's points);
- ``surface``: the mean height of a cell's points (NaN where none), the top surface the
  suction cup meets (the mean, not the maximum: sensor noise averages out);
- ``label``: the object whose point is highest in the cell (index into the objects
  given), :data:`REST` for unsegmented points, :data:`FREE`, :data:`WALL`;
- ``normal``: the outward horizontal edge normal, from the gradient of the smoothed
  ``occupied`` map (the depth image's gradient, Dex-Net 2.0's edge normals).

One-cell holes between points (edge dropout) are closed: an empty cell with at least
``fill_neighbours`` observed neighbours takes the highest neighbour. An object sampled
more sparsely than the grid (a dark or shiny surface, a decimated cloud) would otherwise
be lone columns with free floor between them that the jaws pinch: an object with fewer
than ``sparse_points_per_cell`` points per cell they occupy has the free cells of its
points' convex hull within ``unseen_gap`` times its points' median spacing of one of its
cells occupied, at that cell's height, as what the camera cannot see. A densely seen
object, concave or not, is left as seen.
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.constants import DEFAULT_SENSOR_TO_BIN
from push_core.validation import check_bin_size, check_points, check_positive_fields
from scipy import ndimage
from scipy.spatial import cKDTree, ConvexHull, QhullError

#: Labels of cells that hold no object.
FREE, REST, WALL = -1, -2, -3


@dataclass(frozen=True)
class HeightMapParams:
    """Grid of the observed scene.

    Attributes
    ----------
    pitch : float
        Cell size, m [ours: 2 mm, about twice the sim PhoXi's point spacing on the bin
        floor, so a top surface leaves no empty cell].
    margin : float
        Grid border outside the bin interior (walls), m [ours: 40 mm, more than half the
        palm].
    edge_drop : float
        A cell is a depth edge of its object when a 4-neighbour not of that object is
        lower by more than this, m [ours: 3 mm, about 4 sensor sd].
    fill_neighbours : int
        An empty cell with at least this many observed 8-neighbours is closed [ours: 5].
    unseen_gap : float
        A sparsely seen object's unseen hull cells are occupied out to this many times
        the median spacing of its points (to each one's nearest) [ours: 3; a uniform
        random sampling leaves a place farther than that from every point at about
        0.2 % of places; 0: off].
    sparse_points_per_cell : float
        An object is sparsely seen when it has fewer points than this per cell its
        points occupy [ours: 1.5; the sim camera gives more: push_experiment's
        test_grasp_calibration].
    shadow_steps : int
        Samples per camera ray behind an observed point [ours: 8, a cell apart for a
        60 mm object 0.2 m off the camera axis].
    camera : (3,) float
        Camera centre in the bin frame, m [the cell's sensor_to_bin translation].
    """

    pitch: float = 0.002
    margin: float = 0.04
    edge_drop: float = 0.003
    fill_neighbours: int = 5
    unseen_gap: float = 3.0
    sparse_points_per_cell: float = 1.5
    shadow_steps: int = 8
    camera: tuple = tuple(DEFAULT_SENSOR_TO_BIN[:3])

    def __post_init__(self):
        check_positive_fields(self, allow_zero=('shadow_steps', 'unseen_gap'))
        if len(self.camera) != 3 or not np.all(np.isfinite(self.camera)):
            raise ValueError(f'expected a finite (3,) camera position, got {self.camera}')


class HeightMap:
    """See the module docstring. Arrays are (nx, ny), cell (i, j) centred at
    ``origin + (i + 0.5, j + 0.5) * pitch``."""

    def __init__(self, points: list, rest_points: ArrayLike | None, bin_size: ArrayLike,
                 params: HeightMapParams | None = None):
        self.params = params = HeightMapParams() if params is None else params
        size = check_bin_size(bin_size)
        self.bin_size = size
        self.pitch = p = params.pitch
        self._centres = None
        half = 0.5 * size[:2] + params.margin
        self.origin = -half
        self.shape = tuple(int(v) for v in np.ceil(2.0 * half / p))
        pts, labels = _stack(points, rest_points)
        self.occupied, self.surface, self.label, self.top = self._rasterise(pts, labels)
        self.observed = np.isfinite(self.surface)
        self._close_holes()
        self._fill_unseen(len(points))
        self._shadows()
        self._walls()
        smooth = ndimage.gaussian_filter(self.occupied, 1.0, mode='nearest')
        gx, gy = np.gradient(smooth, p)
        norm = np.hypot(gx, gy)
        self.normal = np.stack([-gx, -gy], axis=-1) / np.maximum(norm, 1e-9)[..., None]
        self.edge = self._edges()
        #: What blocks a gripper part: the occupied height, -inf on the free floor.
        self.blocking = np.where(self.label == FREE, -np.inf, self.occupied)
        #: The highest occupied column (the walls at least), m: above it an approach
        #: path is free.
        self.highest = float(self.occupied.max())

    # ------------------------------------------------------------ construction
    def _rasterise(self, pts, labels):
        n = int(np.prod(self.shape))
        occupied = np.zeros(n)
        surface = np.full(n, np.nan)
        label = np.full(n, FREE, dtype=np.int64)
        top = np.full(n, -1, dtype=np.int64)
        if len(pts):
            flat, inside = self.cells(pts[:, :2])
            pts, labels, flat = pts[inside], labels[inside], flat[inside]
            order = np.lexsort((pts[:, 2], flat))
            last = np.r_[flat[order][1:] != flat[order][:-1], True]
            cell, idx = flat[order][last], order[last]
            occupied[cell] = np.maximum(pts[idx, 2], 0.0)
            label[cell] = labels[idx]
            top[cell] = idx
            count = np.bincount(flat, minlength=n)
            total = np.bincount(flat, weights=pts[:, 2], minlength=n)
            seen = count > 0
            surface[seen] = total[seen] / count[seen]
            self._points, self._labels = pts, labels
        else:
            self._points, self._labels = np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
        return (occupied.reshape(self.shape), surface.reshape(self.shape),
                label.reshape(self.shape), top.reshape(self.shape))

    def _close_holes(self):
        seen = self.observed
        count = ndimage.convolve(seen.astype(np.int64), np.ones((3, 3), np.int64),
                                 mode='constant') - seen
        fill = ~seen & (count >= self.params.fill_neighbours)
        if not fill.any():
            return
        pad = np.pad(np.where(seen, self.occupied, -np.inf), 1, constant_values=-np.inf)
        lab = np.pad(self.label, 1, constant_values=FREE)
        nx, ny = self.shape
        shifts = [(a, b) for a in range(3) for b in range(3) if (a, b) != (1, 1)]
        heights = np.stack([pad[a:a + nx, b:b + ny] for a, b in shifts])
        labels = np.stack([lab[a:a + nx, b:b + ny] for a, b in shifts])
        best = np.argmax(heights, axis=0)
        i, j = np.nonzero(fill)
        self.occupied[i, j] = heights[best[i, j], i, j]
        self.label[i, j] = labels[best[i, j], i, j]
        self.surface[i, j] = self.occupied[i, j]
        self.observed = seen | fill

    def _fill_unseen(self, count: int):
        """Occupy the unseen hull cells of each sparsely seen object (module docstring).

        Every fill is judged on the map as seen (no object's fill feeds another's), and
        a cell is filled only by the object it is nearest to (one distance transform of
        all objects' cells; a tie goes by position, not by the objects' order)."""
        factor, below = self.params.unseen_gap, self.params.sparse_points_per_cell
        if factor == 0 or count == 0 or len(self._labels) == 0:
            return
        lab = self._labels
        seen = (self.top >= 0) & (self.label >= 0) & (self.label < count)
        cells = np.bincount(self.label[seen], minlength=count)[:count]
        points = np.bincount(lab[lab >= 0], minlength=count)[:count]
        sparse = np.flatnonzero((cells >= 3) & (points < below * cells))
        if len(sparse) == 0:
            return
        order = np.argsort(lab, kind='stable')
        start = np.searchsorted(lab[order], np.arange(count + 1))
        label = self.label.copy()          # the map as seen: what every fill is judged on
        boxes = ndimage.find_objects(np.where(label >= 0, label + 1, 0), count)
        candidates = []
        for k in sparse:
            xy = self._points[order[start[k]:start[k + 1]], :2]
            try:
                hull = ConvexHull(xy)
            except QhullError:
                continue  # collinear: a segment, no area to fill
            win = boxes[k]
            eq = hull.equations
            fill = label[win] == FREE
            fill &= np.all(self.centres()[win] @ eq[:, :2].T + eq[:, 2] <= 1e-9, axis=-1)
            if fill.any():
                candidates.append((k, win, fill, xy))
        if not candidates:
            return
        gap, (ni, nj) = ndimage.distance_transform_edt(label < 0, return_indices=True)
        gap *= self.pitch
        nearest = label[ni, nj]
        height = self.occupied[ni, nj]
        for k, win, fill, xy in candidates:
            # The median spacing to the nearest other point: a stray point does not
            # stretch it, as it would the hull's area.
            unique = np.unique(xy, axis=0)
            spacing = float(np.median(cKDTree(unique).query(unique, k=2)[0][:, 1]))
            fill &= (nearest[win] == k) & (gap[win] <= factor * spacing)
            self.label[win][fill] = k
            self.occupied[win][fill] = height[win][fill]

    def _shadows(self):
        """What the camera cannot see behind each observed top point is occupied."""
        k = self.params.shadow_steps
        i, j = np.nonzero((self.top >= 0) & (self.label != FREE))
        if k == 0 or len(i) == 0:
            return
        cam = np.asarray(self.params.camera, dtype=np.float64)
        top = self._points[self.top[i, j]]
        depth = cam[2] - top[:, 2]
        ok = depth > 1e-3
        top, lab = top[ok], self.label[i[ok], j[ok]]
        # q = p + s (p - cam) reaches the floor at s = z / (cam_z - z).
        s = (top[:, 2] / (cam[2] - top[:, 2]))[:, None] * (np.arange(1, k + 1) / k)
        q = top[:, None, :] + s[..., None] * (top - cam)[:, None, :]
        flat, inside = self.cells(q.reshape(-1, 3)[:, :2])
        z = q[..., 2].reshape(-1)
        lab = np.repeat(lab, k)
        free = inside & ~self.observed.reshape(-1)[np.where(inside, flat, 0)]
        flat, z, lab = flat[free], z[free], lab[free]
        if len(flat) == 0:
            return
        order = np.lexsort((z, flat))
        last = np.r_[flat[order][1:] != flat[order][:-1], True]
        cell, idx = flat[order][last], order[last]
        occ, label = self.occupied.reshape(-1), self.label.reshape(-1)
        higher = z[idx] > occ[cell]
        occ[cell[higher]] = z[idx][higher]
        label[cell[higher]] = lab[idx][higher]

    def _walls(self):
        centres = self.centres()
        half = 0.5 * self.bin_size[:2]
        outside = np.any(np.abs(centres) > half, axis=-1)
        self.occupied[outside] = np.maximum(self.occupied[outside], self.bin_size[2])
        self.label[outside] = WALL

    def _edges(self):
        """(nx, ny) bool: object cells with a lower 4-neighbour of another label."""
        occ = np.pad(self.occupied, 1, mode='edge')
        lab = np.pad(self.label, 1, mode='edge')
        nx, ny = self.shape
        edge = np.zeros(self.shape, dtype=bool)
        for a, b in ((0, 1), (2, 1), (1, 0), (1, 2)):
            lower = occ[a:a + nx, b:b + ny] < self.occupied - self.params.edge_drop
            edge |= lower & (lab[a:a + nx, b:b + ny] != self.label)
        return edge & (self.label >= 0)

    # ------------------------------------------------------------ queries
    def centres(self) -> NDArray[np.float64]:
        """(nx, ny, 2) cell centres, bin frame (computed once, read-only)."""
        if self._centres is None:
            i, j = np.meshgrid(np.arange(self.shape[0]), np.arange(self.shape[1]),
                               indexing='ij')
            self._centres = self.origin + (np.stack([i, j], axis=-1) + 0.5) * self.pitch
            self._centres.setflags(write=False)
        return self._centres

    def cells(self, xy: NDArray) -> tuple[NDArray, NDArray]:
        """Flat cell index of (..., 2) positions (clipped into the grid) and whether
        the position is on the grid."""
        # Per axis, in place: the hot path of every probe (a third of a request's time
        # went to the stacked version's temporaries and np.clip's wrapper).
        nx, ny = self.shape
        i = np.floor((xy[..., 0] - self.origin[0]) / self.pitch).astype(np.int64)
        j = np.floor((xy[..., 1] - self.origin[1]) / self.pitch).astype(np.int64)
        inside = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
        np.maximum(i, 0, out=i)
        np.minimum(i, nx - 1, out=i)
        np.maximum(j, 0, out=j)
        np.minimum(j, ny - 1, out=j)
        i *= ny
        i += j
        return i, inside

    def sample(self, xy: NDArray, *names: str) -> list:
        """Values of the named (nx, ny[, 2]) maps at (..., 2) positions (off the grid:
        the nearest border cell, a wall)."""
        flat, _ = self.cells(xy)
        out = []
        for name in names:
            grid = getattr(self, name)
            out.append(grid.reshape(-1, *grid.shape[2:])[flat])
        return out

    def highest_within(self, cells: int) -> NDArray[np.float64]:
        """(nx, ny) the highest blocking column in the square of ``cells`` cells each
        side of each cell (cached per size; the grid's border continues as walls)."""
        cache = self.__dict__.setdefault('_highest_within', {})
        if cells not in cache:
            cache[cells] = ndimage.maximum_filter(self.blocking, size=2 * cells + 1,
                                                  mode='nearest')
        return cache[cells]

    def object_cells(self, index: int) -> NDArray[np.int64]:
        """Flat indices of the cells labelled ``index``."""
        return np.flatnonzero(self.label.reshape(-1) == index)

    def mass_properties(self, count: int, density: float) -> tuple[NDArray, NDArray]:
        """Per object 0..count-1: mass (kg) of its occupied columns at ``density`` and
        their centre of mass (count, 3)."""
        lab = self.label.reshape(-1)
        h = self.occupied.reshape(-1)
        ok = (lab >= 0) & (lab < count)
        c = self.centres().reshape(-1, 2)
        w = np.where(ok, h, 0.0)
        idx = np.where(ok, lab, 0)
        vol = np.bincount(idx, weights=w, minlength=count)[:count]
        safe = np.maximum(vol, 1e-12)
        com = np.column_stack([np.bincount(idx, weights=w * c[:, 0], minlength=count)[:count],
                               np.bincount(idx, weights=w * c[:, 1], minlength=count)[:count],
                               np.bincount(idx, weights=0.5 * w * h, minlength=count)[:count]])
        return density * vol * self.pitch ** 2, com / safe[:, None]


def _stack(points: list, rest_points) -> tuple[NDArray, NDArray]:
    arrays, labels = [], []
    for k, pts in enumerate(points):
        pts = check_points(pts, f'points of object {k}')
        arrays.append(pts)
        labels.append(np.full(len(pts), k, dtype=np.int64))
    if rest_points is not None:
        rest = check_points(rest_points, 'rest_points')
        arrays.append(rest)
        labels.append(np.full(len(rest), REST, dtype=np.int64))
    if not arrays:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    return np.vstack(arrays), np.concatenate(labels)
