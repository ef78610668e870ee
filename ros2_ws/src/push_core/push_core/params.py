"""Frozen-dataclass node parameters: declare them on a node, apply changed values.

The nodes of this workspace read their parameters once into a frozen dataclass and
validate every runtime change as a whole (see STYLE.md). This holds the two steps
that are the same for each of them; each node keeps its own validation.
No rclpy import: ``node`` is any object with ``declare_parameter``/``get_parameter``.
"""

from dataclasses import replace
from typing import Any, Iterable

import numpy as np


def declare_from_defaults(node: Any, defaults: Any, names: Iterable[str]) -> dict:
    """Declare parameter ``name`` with the value of ``defaults.name``, for each name.

    Tuples are declared as lists (rclpy arrays). Returns ``{name: current value}``,
    i.e. the defaults overridden by ``--ros-args`` / ``--params-file``.
    """
    names = tuple(names)
    for name in names:
        value = getattr(defaults, name)
        node.declare_parameter(name, list(value) if isinstance(value, tuple) else value)
    return {name: node.get_parameter(name).value for name in names}


def replace_known(base: Any, values: dict, names: Iterable[str]) -> Any:
    """``base`` (a dataclass) with the entries of ``values`` whose key is in ``names``.

    rclpy gives arrays as lists or numpy arrays; they become tuples, as the frozen
    dataclasses hold them. Other keys are ignored.
    """
    names = set(names)
    known = {k: tuple(v) if isinstance(v, (list, np.ndarray)) else v
             for k, v in values.items() if k in names}
    return replace(base, **known)


def check_ranges(params: Any, ranges: dict) -> None:
    """Refuse a parameter value outside its range.

    Parameters
    ----------
    params : dataclass
        Node parameters.
    ranges : dict
        ``{name: (low, high)}``, both inclusive; a name whose value is a tuple is
        checked element-wise. ``int`` bounds also require an integer value.

    Raises
    ------
    ValueError
        ``expected NAME in [low, high], got VALUE`` for the first value out of range.
    """
    for name, (low, high) in ranges.items():
        value = getattr(params, name)
        values = value if isinstance(value, (tuple, list)) else (value,)
        for v in values:
            integer = isinstance(low, int) and isinstance(high, int)
            ok = isinstance(v, (int, float)) and not isinstance(v, bool)
            ok = ok and (not integer or float(v).is_integer())
            if not ok or not low <= v <= high:  # NaN fails the comparison too
                kind = 'an integer' if integer else 'a number'
                raise ValueError(f'expected {name} {kind} in [{low:g}, {high:g}], got '
                                 f'{value!r}')
