"""Free-space points of objects in the bin (Section V).

Section V defines the free-space point of object i as the position that maximises the
minimum distance from object i to the other objects and the bin walls, with an L2
penalty on the distance from the object's current position. Here, on an occupancy
image of the floor at the planner's resolution:

    J(p) = d_min(p) - lambda * ||p - c_i||

where ``d_min(p)`` is the smallest distance from object i's footprint translated so
its centroid is at ``p`` to any other footprint or wall, ``c_i`` the current centroid
and ``lambda`` (``PlannerConfig.free_space_weight``, dimensionless) the penalty
weight. The paper-literal policies (``push_planner.paper_policies``) use the squared
L2 penalty the text names, ``J(p) = d_min(p) - lambda_2 * ||p - c_i||^2``
(``penalty='squared'``, ``lambda_2`` in 1/m). ``d_min`` over all ``p`` at once is a
distance transform of the free pixels (cv2.distanceTransform) followed by a grey-scale
erosion with the footprint as the structuring element (a min filter over the
footprint), so the whole map costs two image operations.
"""

from dataclasses import dataclass

import cv2
import numpy as np

from push_planner.raster import fill_polygon, FloorGrid
from push_planner.scene import BoolArray, FloatArray

#: Forms of the L2 penalty of the free-space objective.
PENALTIES = ('linear', 'squared')


@dataclass(frozen=True, eq=False)
class FreeSpacePoint:
    """Free-space point of one object.

    Attributes
    ----------
    point : (2,) float64
        The maximiser of J on the floor, metres, bin frame.
    clearance : float
        ``d_min`` at ``point``: distance from the translated footprint to the nearest
        other object or wall, metres.
    direction : (2,) float64
        Unit vector from the current centroid towards ``point``; zeros when the
        object already sits at its free-space point (closer than one pixel).
    distance : float
        ``||point - c_i||``, metres.
    """

    point: FloatArray
    clearance: float
    direction: FloatArray
    distance: float


def clearance_map(grid: FloorGrid, obstacles: BoolArray) -> FloatArray:
    """Distance (metres) from each pixel centre to the nearest obstacle or wall.

    Parameters
    ----------
    grid : FloorGrid
    obstacles : (rows, cols) bool
        Occupied pixels.

    Returns
    -------
    distance : (rows, cols) float32, metres, >= 0
    """
    free = np.zeros((grid.shape[0] + 2, grid.shape[1] + 2), dtype=np.uint8)
    free[1:-1, 1:-1] = ~obstacles
    # The zero border is the bin wall; distances are between pixel centres, so half a
    # pixel is taken off to measure to the obstacle's edge.
    distance = cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)[1:-1, 1:-1]
    return np.maximum(distance * grid.resolution - 0.5 * grid.resolution, 0.0).astype(
        np.float32)


def footprint_kernel(grid: FloorGrid, footprint: FloatArray, centroid: FloatArray) -> tuple:
    """Structuring element of a footprint relative to its centroid.

    Returns
    -------
    kernel : (h, w) uint8
        1 where the footprint covers the pixel when the centroid is at the anchor.
    anchor : (int, int)
        (column, row) of the centroid inside ``kernel``.
    """
    relative = (footprint - centroid) / grid.resolution
    low = np.floor(relative.min(axis=0)).astype(int) - 1
    high = np.ceil(relative.max(axis=0)).astype(int) + 1
    kernel = np.zeros((high[1] - low[1] + 1, high[0] - low[0] + 1), dtype=np.uint8)
    # Rasterise in a grid whose pixel (0, 0) is the kernel's corner.
    local = FloorGrid((0.5 * grid.resolution, 0.5 * grid.resolution), grid.resolution,
                      kernel.shape)
    fill_polygon(kernel, local, (relative - low) * grid.resolution)
    if not kernel.any():
        kernel[-low[1], -low[0]] = 1
    return kernel, (int(-low[0]), int(-low[1]))


def free_space_point(grid: FloorGrid, masks: BoolArray, index: int, footprint: FloatArray,
                     centroid: FloatArray, weight: float,
                     penalty: str = 'linear') -> FreeSpacePoint:
    """Free-space point of object ``index`` (Section V).

    Parameters
    ----------
    grid : FloorGrid
        Grid over the bin interior.
    masks : (n, rows, cols) bool
        Footprint masks of all objects on ``grid``.
    index : int
        Row of the object in ``masks``.
    footprint : (k, 2) float64
        The object's footprint, metres.
    centroid : (2,) float64
        The object's centroid on the floor, metres.
    weight : float
        lambda, the weight of the L2 penalty (>= 0): dimensionless for
        ``penalty='linear'`` (``lambda * ||p - c_i||``), 1/m for ``'squared'``
        (``lambda * ||p - c_i||^2``).
    penalty : {'linear', 'squared'}
        The form of the penalty on the distance from the current centroid.

    Returns
    -------
    FreeSpacePoint

    Raises
    ------
    ValueError
        ``penalty`` is neither 'linear' nor 'squared'.
    """
    if penalty not in PENALTIES:
        raise ValueError(f'expected penalty one of {list(PENALTIES)}, got {penalty!r}')
    counts = masks.sum(axis=0, dtype=np.int16)
    others = (counts - masks[index]) > 0
    distance = clearance_map(grid, others)
    kernel, anchor = footprint_kernel(grid, footprint, centroid)
    # Min filter of the distance map over the footprint: d_min(p) for every p at once.
    d_min = cv2.erode(distance, kernel, anchor=anchor, borderType=cv2.BORDER_CONSTANT,
                      borderValue=0.0)
    xs, ys = _pixel_centres(grid)
    offset = np.hypot(xs[None, :] - centroid[0], ys[:, None] - centroid[1])
    objective = d_min - weight * (offset if penalty == 'linear' else offset * offset)
    best = np.unravel_index(int(np.argmax(objective)), grid.shape)
    point = np.array([xs[best[1]], ys[best[0]]])
    delta = point - centroid
    norm = float(np.hypot(delta[0], delta[1]))
    direction = delta / norm if norm >= grid.resolution else np.zeros(2)
    return FreeSpacePoint(point=point, clearance=float(d_min[best]), direction=direction,
                          distance=norm)


def _pixel_centres(grid: FloorGrid) -> tuple:
    """x of each column and y of each row of ``grid``, metres."""
    xs = (np.arange(grid.shape[1]) + 0.5) * grid.resolution - grid.half_extents[0]
    ys = (np.arange(grid.shape[0]) + 0.5) * grid.resolution - grid.half_extents[1]
    return xs, ys
