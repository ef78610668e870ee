"""Does a cloud show the bin? Units, byte order and bin-floor checks (no rclpy).

A frame in which no object is found is an *empty bin* only if the sensor saw the bin
floor. These checks tell the other cases apart, each with a cause name the node logs
once (see :class:`push_core.health.CauseLatch`):

- ``byte_order``: the coordinates are implausible as read but plausible byte-swapped
  (``is_bigendian`` is wrong);
- ``values``: the coordinates are implausible either way (garbage, inf);
- ``units``: the points lie about 1000 times farther from the sensor than the bin
  (:data:`UNITS_RATIO`): millimetres, not metres;
- ``incoherent``: in an organised cloud, neighbouring pixels do not see neighbouring
  points (:func:`coherence_problem`): noise, interference, a garbled frame;
- ``below_floor``: many points inside the walls lie below the bin floor, which is
  opaque (:func:`geometry_problem`): noise, or a wrong ``sensor_to_bin``;
- ``out_of_view``: fewer than ``min_floor_points`` points on the bin floor (within
  ``floor_band`` of z = 0, inside the walls): the sensor did not see the bin floor
  (wrong ``sensor_to_bin``, camera moved, lid, lights off);
- ``not_floor``: no object, but what was seen is not an empty bin's floor
  (:func:`empty_bin_problem`: too little of the floor's area seen, too few of the points
  inside the walls on the floor, or the floor points too far from the calibrated plane);
- ``floor_hole``: no object, but in an organised cloud a patch of invalid pixels
  enclosed by floor points is wide enough to hide an object that returns no light (a
  dark, shiny or transparent one: :func:`floor_hole`).
- ``floor_raised``: no object, but in an organised cloud a patch of the floor points
  stands higher above the floor than its noise, wide enough to be an object thinner than
  ``floor_margin`` (a card, a plate: :func:`raised_patch`).

The scale, coherence and geometry checks look at an evenly strided sample of at most
:data:`SAMPLE` points (well under a millisecond for any frame), so a garbage frame is
rejected before the segmentation runs; the floor evidence looks at every point but runs
only when no object was found.
"""

from dataclasses import dataclass
import math

import cv2
import numpy as np
from numpy.typing import NDArray
from push_core.frames import check_pose, matrix_from_quaternion
from push_perception.filters import fit_floor_plane

#: Points looked at by the scale checks (an evenly strided sample of the frame).
SAMPLE = 4096
#: Median sensor-to-point distance over the sensor-to-bin distance above which a cloud
#: is not in metres (a millimetre cloud gives about 1000).
UNITS_RATIO = 100.0
#: A coordinate triple is plausible when its norm is within these bounds, metres.
PLAUSIBLE = (1e-4, 1e4)
#: Coherence: in a depth image, a pixel and its right-hand neighbour see nearby points
#: (except at depth edges), so the median neighbour distance is a small fraction of the
#: median distance between unrelated pixels (about 1 / width); in a frame of noise the
#: two are alike. Incoherent above this ratio.
MAX_NEIGHBOUR_RATIO = 0.5
#: Fewest sampled valid points (or pixel pairs) a sample check judges on; fewer: no verdict.
MIN_JUDGED = 32
#: The bin floor is opaque: a view of the bin has no points under it. More than this
#: fraction of the sampled points inside the walls more than ``floor_band`` below the
#: floor: not a view of the bin.
MAX_BELOW_FLOOR = 0.2
#: Floor evidence: the bin interior is divided into this grid of cells (along x, y); a
#: cell is seen when at least FLOOR_CELL_POINTS floor points fall in it.
FLOOR_GRID = (12, 12)
FLOOR_CELL_POINTS = 3
#: Floor evidence: at least this fraction of the sampled points inside the walls and
#: below their top lie on the floor (an empty bin shows only floor there).
MIN_ON_FLOOR = 0.8
#: Floor evidence: the floor points' RMS height above the calibrated floor (z = 0) is at
#: most this fraction of ``floor_band`` (points spread evenly through the band, as noise
#: is, give 0.58).
MAX_FLOOR_RMS = 0.4


def sample_points(columns: tuple[NDArray, NDArray, NDArray],
                  size: int = SAMPLE) -> NDArray[np.float64]:
    """An evenly strided sample of at most ``size`` points of x, y, z columns, (m, 3)."""
    x = columns[0]
    if x.ndim == 2 and x.size > size:
        step = max(1, int(np.ceil(np.sqrt(x.size / size))))
        while -(-x.shape[0] // step) * -(-x.shape[1] // step) > size:
            step += 1
        cols = [c[::step, ::step] for c in columns]  # strided views, no full copy
    else:
        n = x.size
        step = max(1, n // size)
        cols = [c.reshape(-1)[::step] for c in columns]
    with np.errstate(invalid='ignore', over='ignore'):  # a wrong byte order reads NaNs
        return np.stack([np.asarray(c, dtype=np.float64).reshape(-1) for c in cols], axis=1)


def _plausible_fraction(points: NDArray) -> float:
    with np.errstate(over='ignore', invalid='ignore'):
        r = np.linalg.norm(points, axis=1)
    ok = np.isfinite(r) & (r > PLAUSIBLE[0]) & (r < PLAUSIBLE[1])
    return float(ok.mean()) if r.size else 0.0


def scale_problem(sample: NDArray, sensor_to_bin, is_bigendian: bool,
                  ) -> tuple[str, str] | None:
    """``(cause, message)`` if the sampled points cannot be a metric view of the bin.

    Parameters
    ----------
    sample : (m, 3) float64, sensor frame, as read (invalid points included)
    sensor_to_bin : (7,) pose; the sensor-to-bin distance is ``|t|``
    is_bigendian : bool, the cloud's flag (named in the byte-order message)
    """
    finite = np.isfinite(sample).all(axis=1)
    valid = sample[finite & (sample != 0).any(axis=1)]  # NaN and (0, 0, 0): no return
    if valid.shape[0] == 0:
        return None  # nothing valid: the caller reports 'no valid point'
    plausible = _plausible_fraction(valid)
    if plausible < 0.5:
        with np.errstate(invalid='ignore', over='ignore'):
            swapped = valid.astype(np.float32).byteswap().astype(np.float64)
        if _plausible_fraction(swapped) > 0.9:
            return 'byte_order', (
                f'cloud coordinates are implausible as read ({100 * plausible:.0f} % of '
                f'sampled points within {PLAUSIBLE[0]:g}..{PLAUSIBLE[1]:g} m) but plausible '
                f'byte-swapped: is_bigendian = {bool(is_bigendian)} is probably wrong')
        return 'values', (
            f'cloud coordinates are implausible ({100 * plausible:.0f} % of sampled points '
            f'within {PLAUSIBLE[0]:g}..{PLAUSIBLE[1]:g} m of the sensor, byte-swapped too)')
    pose = check_pose(sensor_to_bin)
    expected = max(float(np.linalg.norm(pose[:3])), 0.05)
    with np.errstate(over='ignore', invalid='ignore'):
        r = np.linalg.norm(valid, axis=1)
    ratio = float(np.median(r)) / expected
    if ratio > UNITS_RATIO:
        unit = 'evidently in millimetres' if 300 <= ratio <= 3000 else 'not in metres'
        return 'units', (
            f'cloud points are about {ratio:.0f} times farther from the sensor than the bin '
            f'(median {ratio * expected:.4g}, sensor_to_bin distance {expected:.3g} m): '
            f'the cloud is {unit}; expected metres')
    return None


def _valid_rows(points: NDArray) -> NDArray[np.bool_]:
    """Finite and not (0, 0, 0) (the PhoXi driver's no-return), per row of (m, 3)."""
    return np.isfinite(points).all(axis=1) & (points != 0).any(axis=1)


def neighbour_pairs(columns: tuple[NDArray, NDArray, NDArray], size: int = SAMPLE
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """Sampled pixels of an organised cloud and their right-hand neighbours.

    Returns two (m, 3) float64 arrays (m <= about ``size``), or None for a cloud that is
    not organised (1-d columns, or fewer than 2 rows or columns).
    """
    x = columns[0]
    if x.ndim != 2 or min(x.shape) < 2:
        return None
    width = x.shape[1]
    step = max(1, int(np.ceil(np.sqrt(x.size / size))))
    with np.errstate(invalid='ignore', over='ignore'):
        left, right = (np.stack([np.asarray(c[::step, lo:width - 1 + lo:step],
                                            dtype=np.float64).reshape(-1) for c in columns],
                                axis=1) for lo in (0, 1))
    return left, right


def coherence_problem(columns: tuple[NDArray, NDArray, NDArray]) -> tuple[str, str] | None:
    """``('incoherent', message)`` if an organised cloud's pixels are not a depth image.

    Compares the median distance between sampled pixels and their right-hand neighbours
    with the median distance between unrelated sampled pixels (the sample against itself
    shifted by half its length): a surface seen by a camera gives a ratio of about
    1 / width, pixel-independent noise about 1 (:data:`MAX_NEIGHBOUR_RATIO`). No verdict
    (None) for an unorganised cloud or fewer than :data:`MIN_JUDGED` valid pairs.
    """
    pairs = neighbour_pairs(columns)
    if pairs is None:
        return None
    left, right = pairs
    ok = _valid_rows(left) & _valid_rows(right)
    a, b = left[ok], right[ok]
    if a.shape[0] < MIN_JUDGED:
        return None
    with np.errstate(over='ignore', invalid='ignore'):
        near = float(np.median(np.linalg.norm(a - b, axis=1)))
        far = float(np.median(np.linalg.norm(a - np.roll(a, a.shape[0] // 2, axis=0),
                                             axis=1)))
    if not far > 0 or not near <= MAX_NEIGHBOUR_RATIO * far:
        return 'incoherent', (
            f'neighbouring pixels do not see neighbouring points (median distance '
            f'{near:.3g} m between {a.shape[0]} sampled pixels and their neighbours, '
            f'{far:.3g} m between unrelated pixels; a depth image gives under '
            f'{MAX_NEIGHBOUR_RATIO:g} times): noise or a garbled frame, not a view')
    return None


def bin_frame_sample(sample: NDArray, sensor_to_bin) -> NDArray[np.float64]:
    """The valid points of a sensor-frame sample, in the bin frame, (m, 3) float64."""
    pose = check_pose(sensor_to_bin)
    valid = sample[_valid_rows(sample)]
    with np.errstate(over='ignore', invalid='ignore'):
        return valid @ matrix_from_quaternion(pose[3:]).T + pose[:3]


def _inside_walls(points_bin: NDArray, bin_size, wall_margin: float) -> NDArray[np.bool_]:
    half = np.asarray(bin_size[:2], dtype=np.float64) / 2 - wall_margin
    return (np.abs(points_bin[:, 0]) <= half[0]) & (np.abs(points_bin[:, 1]) <= half[1])


def geometry_problem(sample_bin: NDArray, bin_size, floor_band: float, wall_margin: float,
                     ) -> tuple[str, str] | None:
    """``('below_floor', message)`` if the sample sees through the (opaque) bin floor.

    Parameters
    ----------
    sample_bin : (m, 3) float64, metres, bin frame (:func:`bin_frame_sample`)
    bin_size : (3,) [L, W, H] metres
    floor_band, wall_margin : float, metres
    """
    inside = sample_bin[_inside_walls(sample_bin, bin_size, wall_margin)]
    if inside.shape[0] < MIN_JUDGED:
        return None
    below = float(np.mean(inside[:, 2] < -floor_band))
    if below > MAX_BELOW_FLOOR:
        return 'below_floor', (
            f'{100 * below:.0f} % of the {inside.shape[0]} sampled points inside the bin '
            f'walls lie more than floor_band = {floor_band:g} m below the bin floor, which '
            f'is opaque (at most {100 * MAX_BELOW_FLOOR:.0f} %): noise, a wrong '
            'sensor_to_bin, or the camera does not see the bin')
    return None


@dataclass(frozen=True)
class FloorEvidence:
    """What a frame without objects shows of the bin floor (:func:`floor_evidence`).

    Attributes
    ----------
    points : int
        Points within ``floor_band`` of z = 0, inside the walls.
    coverage : float
        Fraction of the :data:`FLOOR_GRID` cells of the interior holding at least
        :data:`FLOOR_CELL_POINTS` of those points: how much of the floor's area was seen.
    rms : float
        Metres, RMS height of those points above the calibrated floor z = 0 (nan: none).
    on_floor : float
        Fraction of the sampled valid points inside the walls and below their top that
        are floor points (nan: no sample given, or none there).
    """

    points: int
    coverage: float
    rms: float
    on_floor: float = math.nan


def floor_evidence(columns: tuple[NDArray, NDArray, NDArray], sensor_to_bin, bin_size,
                   floor_band: float, wall_margin: float, sample_bin: NDArray | None = None,
                   chunk: int = 262144) -> FloorEvidence:
    """Floor points, the share of the floor's area they cover and their spread.

    Parameters
    ----------
    columns : x, y, z columns (any matching shape), metres, sensor frame
    sensor_to_bin : (7,) pose, ``p_bin = R p + t``
    bin_size : (3,) [L, W, H] metres
    floor_band, wall_margin : float, metres
    sample_bin : (m, 3) float64 or None, the frame's sample in the bin frame
        (:func:`bin_frame_sample`), for ``on_floor``.
    """
    pose = check_pose(sensor_to_bin)
    rot, t = matrix_from_quaternion(pose[3:]), pose[:3]
    half = np.asarray(bin_size[:2], dtype=np.float64) / 2 - wall_margin
    grid = np.asarray(FLOOR_GRID)
    cells = np.zeros(int(grid.prod()), dtype=np.int64)
    cols = [np.asarray(c).reshape(-1) for c in columns]
    count, square = 0, 0.0
    with np.errstate(invalid='ignore', over='ignore'):
        for s in range(0, cols[0].shape[0], chunk):  # chunks of points, not points
            part = [c[s:s + chunk] for c in cols]
            # Bin z first (one row of R, zero coefficients skipped), then x, y and the
            # (0, 0, 0) test of the few points near the floor only.
            z = _row(part, rot[2], t[2])
            near = np.flatnonzero(np.abs(z) <= floor_band)
            if near.shape[0] == 0:
                continue
            sub = [c[near] for c in part]
            bx, by = _row(sub, rot[0], t[0]), _row(sub, rot[1], t[1])
            ok = ((np.abs(bx) <= half[0]) & (np.abs(by) <= half[1])
                  & ((sub[0] != 0) | (sub[1] != 0) | (sub[2] != 0)))
            count += int(np.count_nonzero(ok))
            square += float(np.sum(np.square(z[near[ok]])))
            ix = np.clip(((bx[ok] + half[0]) / (2 * half[0]) * grid[0]).astype(np.intp),
                         0, grid[0] - 1)
            iy = np.clip(((by[ok] + half[1]) / (2 * half[1]) * grid[1]).astype(np.intp),
                         0, grid[1] - 1)
            cells += np.bincount(ix * grid[1] + iy, minlength=cells.shape[0])
    on_floor = math.nan
    if sample_bin is not None:
        inside = sample_bin[_inside_walls(sample_bin, bin_size, wall_margin)
                            & (sample_bin[:, 2] <= bin_size[2])]
        if inside.shape[0]:
            on_floor = float(np.mean(np.abs(inside[:, 2]) <= floor_band))
    return FloorEvidence(count, float(np.mean(cells >= FLOOR_CELL_POINTS)),
                         math.sqrt(square / count) if count else math.nan, on_floor)


def floor_point_count(columns: tuple[NDArray, NDArray, NDArray], sensor_to_bin,
                      bin_size, floor_band: float, wall_margin: float,
                      chunk: int = 262144) -> int:
    """Number of points within ``floor_band`` of the bin floor, inside the walls
    (:func:`floor_evidence`'s ``points``)."""
    return floor_evidence(columns, sensor_to_bin, bin_size, floor_band, wall_margin,
                          chunk=chunk).points


def empty_bin_problem(evidence: FloorEvidence, min_floor_points: int, min_coverage: float,
                      floor_band: float) -> tuple[str, str] | None:
    """``(cause, message)`` unless ``evidence`` shows an empty bin's floor.

    ``out_of_view``: fewer than ``min_floor_points`` floor points. ``not_floor``: the floor
    seen over less than ``min_coverage`` of the bin's area, fewer than
    :data:`MIN_ON_FLOOR` of the points inside the walls on the floor, or the floor
    points' RMS height above the calibrated floor over :data:`MAX_FLOOR_RMS` x
    ``floor_band``.
    """
    e = evidence
    if e.points < min_floor_points:
        return 'out_of_view', (
            f'no object and only {e.points} points on the bin floor (min_floor_points = '
            f'{min_floor_points}): the sensor did not see the bin (check sensor_to_bin and '
            'the camera view)')
    if e.coverage < min_coverage:
        return 'not_floor', (
            f'no object, but the bin floor is seen over only {100 * e.coverage:.0f} % of '
            f'its area (min_floor_coverage = {min_coverage:g}; {e.points} floor points)')
    if e.on_floor < MIN_ON_FLOOR:  # False for nan: no sample, no verdict
        return 'not_floor', (
            f'no object, but only {100 * e.on_floor:.0f} % of the sampled points inside the '
            f'bin lie on its floor (at least {100 * MIN_ON_FLOOR:.0f} % in an empty bin)')
    if e.rms > MAX_FLOOR_RMS * floor_band:
        return 'not_floor', (
            f'no object, but the floor points lie {1e3 * e.rms:.1f} mm RMS from the '
            f'calibrated floor plane (at most {1e3 * MAX_FLOOR_RMS * floor_band:.1f} mm): '
            'not a floor (noise), or sensor_to_bin is off (refit_floor)')
    return None


#: A patch of invalid pixels is enclosed by the floor when at least this fraction of
#: the valid pixels around it are floor points inside the walls (a wall's or an
#: object's shadow borders a wall or the object).
MIN_HOLE_FLOOR_RIM = 0.9


@dataclass(frozen=True)
class FloorHole:
    """A patch of the bin floor where an object may lie unseen: not seen
    (:func:`floor_hole`) or standing above the floor (:func:`raised_patch`).

    Attributes
    ----------
    centre : (2,) float, metres, bin frame (middle of the floor points around an unseen
        patch; of a raised patch's own points)
    size : (2,) float, metres, extent in x and y of those points
    pixels : int
        Pixels in the patch.
    height : float, metres
        A raised patch's median height above the floor (0 for an unseen patch).
    """

    centre: tuple
    size: tuple
    pixels: int
    height: float = 0.0

    @classmethod
    def around(cls, x: NDArray, y: NDArray, pixels: int, height: float = 0.0) -> 'FloorHole':
        """The patch whose bin-frame points (or the floor points around it) are x, y."""
        return cls(centre=(0.5 * float(x.min() + x.max()), 0.5 * float(y.min() + y.max())),
                   size=(float(x.max() - x.min()), float(y.max() - y.min())),
                   pixels=int(pixels), height=float(height))


@dataclass(frozen=True)
class FloorView:
    """An organised cloud's pixels in the bin frame: invalid ones (NaN or (0, 0, 0)),
    valid ones inside the walls, those on the floor (within ``floor_band`` of z = 0),
    their bin coordinates and the floor's pixel spacing (the median distance of
    neighbouring floor pixels; None when fewer than :data:`MIN_JUDGED` pairs or 0).
    Made once, it serves both :func:`floor_hole` and :func:`raised_patch` (``view``)."""

    invalid: NDArray
    inside: NDArray
    floor: NDArray
    x: NDArray
    y: NDArray
    z: NDArray
    spacing: float | None

    @classmethod
    def of(cls, columns: tuple[NDArray, NDArray, NDArray], sensor_to_bin, bin_size,
           floor_band: float, wall_margin: float) -> 'FloorView':
        """The view of x, y, z columns ((h, w) each, sensor frame)."""
        cols = [np.asarray(c) for c in columns]
        pose = check_pose(sensor_to_bin)
        rot, t = matrix_from_quaternion(pose[3:]), pose[:3]
        with np.errstate(invalid='ignore', over='ignore'):
            invalid = ~(np.isfinite(cols[0]) & np.isfinite(cols[1]) & np.isfinite(cols[2]))
            invalid |= (cols[0] == 0) & (cols[1] == 0) & (cols[2] == 0)
            bx, by, bz = (_row(cols, rot[k], t[k]) for k in range(3))
            half = np.asarray(bin_size[:2], dtype=np.float64) / 2 - wall_margin
            inside = ~invalid & (np.abs(bx) <= half[0]) & (np.abs(by) <= half[1])
            floor = inside & (np.abs(bz) <= floor_band)
            steps = np.concatenate([
                np.hypot(np.diff(bx, axis=a)[pair], np.diff(by, axis=a)[pair])
                for a, pair in ((1, floor[:, 1:] & floor[:, :-1]),
                                (0, floor[1:, :] & floor[:-1, :]))])
        spacing = float(np.median(steps)) if steps.shape[0] >= MIN_JUDGED else 0.0
        return cls(invalid, inside, floor, bx, by, bz, spacing if spacing > 0 else None)


def _holding(mask: NDArray, labels: NDArray, count: int, diameter: float) -> NDArray:
    """(count,) which of the ``count`` labelled patches of ``mask`` (uint8) hold a disc of
    ``diameter`` pixels: a pixel at least its radius from anything outside the patch (one
    exact distance transform, O(pixels) whatever the diameter)."""
    depth = cv2.distanceTransform(mask, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    holding = np.zeros(count, dtype=bool)
    holding[labels[depth >= 0.5 * diameter]] = True
    holding[0] = False
    return holding


def floor_hole(columns: tuple[NDArray, NDArray, NDArray], sensor_to_bin, bin_size,
               floor_band: float, wall_margin: float, min_size: float,
               view: FloorView | None = None) -> FloorHole | None:
    """The largest patch of pixels not seen as floor that the floor encloses and that
    holds a disc of diameter ``min_size`` on the floor, or None.

    An object that returns no light (dark, shiny, transparent) shows as invalid pixels
    where the floor should be, perhaps with a few points too few for a cluster, and
    the floor-coverage rule cannot tell it from a clear bin (a 5 cm object hides 3 % of
    the floor). In an organised cloud the pixels are labelled into 8-connected patches
    of invalid points (NaN or (0, 0, 0)) and points inside the walls off the floor; a
    patch is a hole when :data:`MIN_HOLE_FLOOR_RIM` of the pixels around it are floor
    points inside the walls (a wall's structured-light shadow borders the wall), it
    does not touch the image border, and it holds a disc of ``min_size`` at the floor's
    pixel spacing (the median distance of neighbouring floor pixels; an exact distance
    transform), so scattered dropouts and thin edge shadows are no hole.

    Parameters
    ----------
    columns : x, y, z columns, (h, w) each (an unorganised cloud gives None: no verdict)
    sensor_to_bin : (7,) pose, ``p_bin = R p + t``
    bin_size : (3,) [L, W, H] metres
    floor_band, wall_margin : float, metres
    min_size : float, metres (<= 0: the rule is off, None)
    view : FloorView or None
        The columns' view with these arguments, when already made.
    """
    shape = np.shape(columns[0])
    if min_size <= 0 or len(shape) != 2 or min(shape) < 3:
        return None
    if view is None:
        view = FloorView.of(columns, sensor_to_bin, bin_size, floor_band, wall_margin)
    floor = view.floor
    # The patch: what is not seen, and what is seen inside the walls off the floor (the
    # few points a dark object does return, too few to be a cluster).
    patch = view.invalid | (view.inside & ~floor)
    if view.spacing is None or not patch.any():
        return None
    mask = patch.astype(np.uint8)
    count, labels = cv2.connectedComponents(mask, connectivity=8)
    square = np.ones((3, 3), np.uint8)
    # The component a pixel outside the patch borders: the largest label among its 8
    # neighbours; enclosed when that rim is (almost) all floor.
    ring = (cv2.dilate(mask, square) > 0) & ~patch
    beside = cv2.dilate(labels.astype(np.float32), square)[ring].astype(np.intp)
    around = np.bincount(beside, minlength=count)
    on_floor = np.bincount(beside, weights=floor[ring], minlength=count)
    enclosed = (around > 0) & (on_floor >= MIN_HOLE_FLOOR_RIM * around)
    enclosed[0] = False
    edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    enclosed[edge] = False
    if not enclosed.any():
        return None
    holes = np.flatnonzero(enclosed & _holding(mask, labels, count, min_size / view.spacing))
    if holes.shape[0] == 0:
        return None
    sizes = np.bincount(labels.reshape(-1), minlength=count)
    best = int(holes[np.argmax(sizes[holes])])
    rim = beside == best
    return FloorHole.around(view.x[ring][rim], view.y[ring][rim], sizes[best])


def raised_patch(columns: tuple[NDArray, NDArray, NDArray], sensor_to_bin, bin_size,
                 floor_band: float, wall_margin: float, min_height: float,
                 min_size: float, refit: bool = False,
                 view: FloorView | None = None) -> FloorHole | None:
    """The largest patch of floor points standing more than ``min_height`` above the
    floor that holds a disc of diameter ``min_size``, or None.

    An object thinner than segmentation's ``floor_margin`` (a card, a plate lying
    flat) is floor to the segmentation and to the floor evidence alike, and the bin
    would be called clear with it inside. Its top is still a patch of the floor points
    (within ``floor_band`` of z = 0, inside the walls) standing higher than the floor's
    noise. In an organised cloud the heights are median filtered over 5 x 5 pixels
    (invalid pixels and pixels off the floor count as the floor, z = 0; the noise of
    a median of 25 is about a quarter of a pixel's), floor and invalid pixels whose
    median is above ``min_height`` (a dropout on the plate takes its neighbours')
    are labelled into 8-connected patches, and a patch holding a disc of ``min_size`` at
    the floor's pixel spacing is raised. Nothing is asked of what is around it: a plate
    against a wall is raised too. Heights are above the calibrated floor (z = 0), or with
    ``refit`` above the plane fitted to the floor points (``filters.fit_floor_plane``,
    as segmentation's ``refit_floor``); a floor bent, tilted or offset by more than
    ``min_height`` against it over such a patch is raised as well, and an offset the
    other way hides objects that much thicker. The refit plane starts from every point
    within ``floor_band``: a thin sheet covering about half of the floor or more pulls
    it up and is missed.

    Parameters as :func:`floor_hole`'s; ``min_height`` (m) <= 0 turns the rule off too.
    """
    shape = np.shape(columns[0])
    if min_size <= 0 or min_height <= 0 or len(shape) != 2 or min(shape) < 5:
        return None
    if view is None:
        view = FloorView.of(columns, sensor_to_bin, bin_size, floor_band, wall_margin)
    if view.spacing is None:
        return None
    z = view.z
    if refit:
        on = view.floor
        a, b, c = fit_floor_plane(np.column_stack([view.x[on], view.y[on], z[on]]), floor_band)
        z = z - (a * view.x + b * view.y + c)
    height = cv2.medianBlur(np.where(view.floor, z, 0.0).astype(np.float32), 5)
    # Dropouts inside the patch take their neighbours' median (holes would shrink it).
    raised = (view.floor | view.invalid) & (height > min_height)
    if not raised.any():
        return None
    mask = raised.astype(np.uint8)
    count, labels = cv2.connectedComponents(mask, connectivity=8)
    # A patch of dropouts alone (no floor point in it) is floor_hole's to judge.
    seen = np.bincount(labels[view.floor], minlength=count) > 0
    patches = np.flatnonzero(_holding(mask, labels, count, min_size / view.spacing) & seen)
    if patches.shape[0] == 0:
        return None
    sizes = np.bincount(labels.reshape(-1), minlength=count)
    best = int(patches[np.argmax(sizes[patches])])
    mine = (labels == best) & view.floor
    return FloorHole.around(view.x[mine], view.y[mine], sizes[best], np.median(z[mine]))


def raised_patch_problem(patch: FloorHole | None, min_height: float
                         ) -> tuple[str, str] | None:
    """``('floor_raised', message)`` for a :func:`raised_patch` result, None for None."""
    if patch is None:
        return None
    return 'floor_raised', (
        f'no object, but a patch of the floor about {100 * patch.size[0]:.1f} x '
        f'{100 * patch.size[1]:.1f} cm around ({patch.centre[0]:.3f}, {patch.centre[1]:.3f}) '
        f'm stands {1e3 * patch.height:.1f} mm above it ({patch.pixels} pixels, '
        f'min_thin_height = {1e3 * min_height:g} mm): an object thinner than floor_margin '
        'may lie there, or the floor is not flat where sensor_to_bin puts it (refit_floor)')


def floor_hole_problem(hole: FloorHole | None, min_size: float) -> tuple[str, str] | None:
    """``('floor_hole', message)`` for a :func:`floor_hole` result, None for None."""
    if hole is None:
        return None
    return 'floor_hole', (
        f'no object, but a patch of the floor about {100 * hole.size[0]:.1f} x '
        f'{100 * hole.size[1]:.1f} cm around ({hole.centre[0]:.3f}, {hole.centre[1]:.3f}) '
        f'm returned no points ({hole.pixels} pixels, min_floor_hole = {min_size:g} m): a '
        'dark, shiny or transparent object may lie there')


def _row(cols: list[NDArray], row: NDArray, t: float) -> NDArray[np.float64]:
    """``row . p + t`` per point, leaving out exactly zero coefficients."""
    out = np.full(cols[0].shape, t, dtype=np.float64)
    for k in range(3):
        if row[k] != 0:
            out += row[k] * cols[k]
    return out


@dataclass(frozen=True)
class EmptyRule:
    """What an empty scene needs: segmentation_node's parameters of the same names (their
    defaults), which the studies' in-process cell reads too."""

    min_floor_points: int = 1000
    min_floor_coverage: float = 0.6
    min_floor_hole: float = 0.02
    min_thin_height: float = 0.0015


def empty_scene_problem(columns: tuple[NDArray, NDArray, NDArray], sensor_to_bin, bin_size,
                        floor_band: float, wall_margin: float, refit_floor: bool,
                        rule: EmptyRule = EmptyRule(), sample_bin: NDArray | None = None
                        ) -> tuple[tuple[str, str] | None, FloorEvidence]:
    """``(problem, evidence)`` of a frame in which no object was found: ``problem`` (a
    ``(cause, message)``) unless the frame shows the empty bin's floor, as
    segmentation_node requires before it publishes an empty scene.

    :func:`empty_bin_problem` of :func:`floor_evidence`; then, for an organised cloud (2-D
    columns), :func:`floor_hole` and :func:`raised_patch` on one :class:`FloorView`.
    """
    evidence = floor_evidence(columns, sensor_to_bin, bin_size, floor_band, wall_margin,
                              sample_bin)
    problem = empty_bin_problem(evidence, rule.min_floor_points, rule.min_floor_coverage,
                                floor_band)
    if problem is None and np.ndim(columns[0]) == 2:
        floor = (sensor_to_bin, bin_size, floor_band, wall_margin)
        view = FloorView.of(columns, *floor)  # one view for both
        problem = (floor_hole_problem(floor_hole(columns, *floor, rule.min_floor_hole,
                                                 view=view), rule.min_floor_hole)
                   or raised_patch_problem(raised_patch(columns, *floor, rule.min_thin_height,
                                                        rule.min_floor_hole, refit_floor,
                                                        view=view), rule.min_thin_height))
    return problem, evidence
