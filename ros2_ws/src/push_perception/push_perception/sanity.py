"""Does a cloud show the bin? Units, byte order and bin-floor checks (no rclpy).

A frame in which no object is found is an *empty bin* only if the sensor saw the bin
floor. These checks tell the other cases apart, each with a cause name the node logs
once (see :class:`push_core.health.CauseLatch`):

- ``byte_order``: the coordinates are implausible as read but plausible byte-swapped
  (``is_bigendian`` is wrong);
- ``values``: the coordinates are implausible either way (garbage, inf);
- ``units``: the points lie about 1000 times farther from the sensor than the bin
  (:data:`UNITS_RATIO`): millimetres, not metres;
- ``out_of_view``: fewer than ``min_floor_points`` points on the bin floor (within
  ``floor_band`` of z = 0, inside the walls): the sensor did not see the bin floor
  (wrong ``sensor_to_bin``, camera moved, lid, lights off).

The scale checks look at an evenly strided sample of at most :data:`SAMPLE` points
(microseconds for any frame); the floor count looks at every point but runs only when
no object was found.
"""

import numpy as np
from numpy.typing import NDArray
from push_core.frames import check_pose, matrix_from_quaternion

#: Points looked at by the scale checks (an evenly strided sample of the frame).
SAMPLE = 4096
#: Median sensor-to-point distance over the sensor-to-bin distance above which a cloud
#: is not in metres (a millimetre cloud gives about 1000).
UNITS_RATIO = 100.0
#: A coordinate triple is plausible when its norm is within these bounds, metres.
PLAUSIBLE = (1e-4, 1e4)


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


def floor_point_count(columns: tuple[NDArray, NDArray, NDArray], sensor_to_bin,
                      bin_size, floor_band: float, wall_margin: float,
                      chunk: int = 262144) -> int:
    """Number of points within ``floor_band`` of the bin floor, inside the walls.

    Parameters
    ----------
    columns : x, y, z columns (any matching shape), metres, sensor frame
    sensor_to_bin : (7,) pose, ``p_bin = R p + t``
    bin_size : (3,) [L, W, H] metres
    floor_band, wall_margin : float, metres
    """
    pose = check_pose(sensor_to_bin)
    rot, t = matrix_from_quaternion(pose[3:]), pose[:3]
    half = np.asarray(bin_size[:2], dtype=np.float64) / 2 - wall_margin
    cols = [np.asarray(c).reshape(-1) for c in columns]
    count = 0
    with np.errstate(invalid='ignore', over='ignore'):
        for s in range(0, cols[0].shape[0], chunk):  # chunks of points, not points
            part = [c[s:s + chunk] for c in cols]
            # Bin z first (one row of R, zero coefficients skipped), then x, y and the
            # (0, 0, 0) test of the few points near the floor only.
            near = np.flatnonzero(np.abs(_row(part, rot[2], t[2])) <= floor_band)
            if near.shape[0] == 0:
                continue
            sub = [c[near] for c in part]
            ok = ((np.abs(_row(sub, rot[0], t[0])) <= half[0])
                  & (np.abs(_row(sub, rot[1], t[1])) <= half[1])
                  & ((sub[0] != 0) | (sub[1] != 0) | (sub[2] != 0)))
            count += int(np.count_nonzero(ok))
    return count


def _row(cols: list[NDArray], row: NDArray, t: float) -> NDArray[np.float64]:
    """``row . p + t`` per point, leaving out exactly zero coefficients."""
    out = np.full(cols[0].shape, t, dtype=np.float64)
    for k in range(3):
        if row[k] != 0:
            out += row[k] * cols[k]
    return out
