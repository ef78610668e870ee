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
