"""Validators for public entry points (pytransform3d style: ``check_*``).

Each converts to an array (float64 unless said otherwise), checks shape and
finiteness and raises ``ValueError('expected ... got ...')``. None modifies its input
(the returned array may be a new one); none uses ``assert`` (``python -O`` drops it).
"""

from dataclasses import fields
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray


def check_points(points: ArrayLike, name: str = 'points', min_count: int = 0,
                 keep_float32: bool = False, finite: bool = True) -> NDArray:
    """Return ``points`` as an (n, 3) array.

    Parameters
    ----------
    points : (n, 3) float
    name : str
        Used in the error message.
    min_count : int
        Fewest rows accepted.
    keep_float32 : bool
        float32 input stays float32 (clouds: half the memory traffic); otherwise, and
        for any other dtype, the result is float64.
    finite : bool
        Refuse NaN and inf entries (a cost of one pass over the points).

    Raises
    ------
    ValueError
        Wrong shape, non-finite entries (with ``finite``), fewer than ``min_count`` rows.
    """
    arr = np.asarray(points)
    if not (keep_float32 and arr.dtype == np.float32):
        arr = arr.astype(np.float64, copy=False)
    if arr.ndim == 1 and arr.size == 0:
        arr = arr.reshape(0, 3)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f'expected {name} of shape (n, 3), got shape {arr.shape}')
    if finite and not np.all(np.isfinite(arr)):
        raise ValueError(f'expected finite {name}, got {int(np.sum(~np.isfinite(arr)))} '
                         'NaN/inf entries')
    if arr.shape[0] < min_count:
        raise ValueError(f'expected at least {min_count} {name}, got {arr.shape[0]}')
    return arr


def check_vector(vector: ArrayLike, size: int, name: str) -> NDArray[np.float64]:
    """Return ``vector`` as a finite (size,) float64 array.

    Raises
    ------
    ValueError
        If the shape is not ``(size,)`` or an entry is NaN or infinite.
    """
    arr = np.array(vector, dtype=np.float64)
    if arr.shape != (size,):
        raise ValueError(f'expected {name} of shape ({size},), got shape {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'expected finite {name}, got {arr.tolist()}')
    return arr


def check_bin_size(bin_size: ArrayLike) -> NDArray[np.float64]:
    """Return ``[L, W, H]`` (metres) as a (3,) float64 array of finite positive values.

    Raises
    ------
    ValueError
        Wrong shape, a non-finite value or a value <= 0.
    """
    arr = np.array(bin_size, dtype=np.float64)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        raise ValueError('expected bin_size [L, W, H] of 3 finite positive floats, '
                         f'got {arr.tolist()}')
    return arr


def check_positive(value: float, name: str, allow_zero: bool = False) -> float:
    """Return ``value`` as a finite float > 0 (``>= 0`` with ``allow_zero``).

    Raises
    ------
    ValueError
        If the value is not finite or out of range.
    """
    number = float(value)
    if not math.isfinite(number) or number < 0.0 or (number == 0.0 and not allow_zero):
        bound = '>= 0' if allow_zero else '> 0'
        raise ValueError(f'expected {name} {bound}, got {value!r}')
    return number


def check_non_negative(value: float, name: str) -> float:
    """Return ``value`` as a finite float >= 0 (:func:`check_positive` with zero)."""
    return check_positive(value, name, allow_zero=True)


def check_positive_fields(obj, allow_zero=()) -> None:
    """:func:`check_positive` on every int or float field of the dataclass ``obj``.

    Fields named in ``allow_zero`` may be 0. For a frozen dataclass's ``__post_init__``.
    """
    for f in fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            check_positive(value, f.name, allow_zero=f.name in allow_zero)
