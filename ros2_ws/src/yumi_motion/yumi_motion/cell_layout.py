"""Cell layout and safety limits: where the bin is relative to the YuMi, what is allowed.

The same values are the driver node's parameters (``config/cell.yaml`` is a ROS 2
parameter file for ``driver_node``), so the in-process simulation and the node agree.
The default puts the bin's floor centre 0.33 m in front of the YuMi base, 1 cm above
the table top the robot stands on, with the bin's length across the robot (bin x =
robot y): every point of the bin interior at the default push height is reachable by
one of the arms, and a push through the bin centre runs with the defaults.
"""

from dataclasses import dataclass, fields, replace

import numpy as np
from numpy.typing import NDArray
from push_core import reach
from push_core.frames import check_pose, invert_transform, matrix_from_pose
import yaml

DEFAULT_BASE_TO_BIN = (0.33, 0.0, 0.01, 0.0, 0.0, 0.70710678, 0.70710678)


@dataclass(frozen=True)
class CellLayout:
    """Bin pose, push motion settings and the hard safety limits (bin frame, SI).

    Attributes
    ----------
    base_to_bin : tuple of 7 float
        Pose of the bin frame in the YuMi base frame [x, y, z, qx, qy, qz, qw].
    workspace_min, workspace_max : tuple of 3 float
        Box (bin frame) every push point must lie in (to within 1 micrometre); the
        default is the bin interior shrunk by the tool's half width (1 cm): the bound
        push_planner plans to with its default ``wall_clearance`` 0 (one margin for
        both; on a cell with a safety margin set both, see push_planner's README).
    min_push_height, max_push_height : float
        Allowed push heights above the bin floor, metres (tool bottom = TCP).
    max_push_speed : float
        Hard limit on the Cartesian push speed, m/s.
    push_speed : float
        Default push speed, m/s.
    approach_speed : float
        Speed of the vertical approach and retract, m/s (capped by max_push_speed).
    approach_height : float
        Height above the bin floor of the approach and retract points, metres.
    min_transit_height : float
        The fingertip stays at least this high above the bin floor during the joint
        moves to and from the approach point (bin walls are 0.10 m), metres.
    max_push_length : float
        Longest push allowed, metres.
    joint_speed_scale : float
        Fraction of the joint speed limits a trajectory may use, (0, 1].
    arm : str
        'auto' (the arm on the push's side first), 'left' or 'right'.
    place_min, place_max : tuple of 3 float
        Box (bin frame) the grasp's place point (driver_node's ``place_pose``) must lie
        in: where the arm may put a picked object (an output bin beside the bin); the
        point must also be outside the bin (see ``yumi_motion.grasp_motion.
        check_place_pose``).
    """

    base_to_bin: tuple = DEFAULT_BASE_TO_BIN
    workspace_min: tuple = reach.WORKSPACE_MIN
    workspace_max: tuple = reach.WORKSPACE_MAX
    min_push_height: float = reach.MIN_PUSH_HEIGHT
    max_push_height: float = 0.08
    max_push_speed: float = 0.25
    push_speed: float = 0.05
    approach_speed: float = 0.1
    approach_height: float = reach.APPROACH_HEIGHT
    min_transit_height: float = 0.12
    max_push_length: float = 0.45
    joint_speed_scale: float = 0.5
    arm: str = 'auto'
    place_min: tuple = (-0.45, -0.35, 0.05)
    place_max: tuple = (0.45, 0.35, 0.30)

    def base_T_bin(self) -> NDArray[np.float64]:
        """(4, 4) transform mapping bin-frame points into the YuMi base frame."""
        return matrix_from_pose(self.base_to_bin)

    def bin_T_base(self) -> NDArray[np.float64]:
        """(4, 4) transform mapping YuMi base-frame points into the bin frame."""
        return invert_transform(self.base_T_bin())


def check_layout(layout: CellLayout) -> CellLayout:
    """Validate a layout and return it with tuples of floats.

    Raises
    ------
    ValueError
        On a malformed pose, an empty or not finite workspace or place box, or a
        non-positive limit.
    """
    pose = check_pose(layout.base_to_bin, 'base_to_bin')
    lo, hi = reach.check_box(layout.workspace_min, layout.workspace_max, 'workspace_min',
                             'workspace_max')
    if not 0.0 <= layout.min_push_height < layout.max_push_height:
        raise ValueError(f'expected 0 <= min_push_height < max_push_height, got '
                         f'{layout.min_push_height}, {layout.max_push_height}')
    if not layout.max_push_height < layout.min_transit_height <= layout.approach_height:
        raise ValueError(f'expected max_push_height < min_transit_height <= approach_height, '
                         f'got {layout.max_push_height}, {layout.min_transit_height}, '
                         f'{layout.approach_height}')
    for name in ('max_push_speed', 'push_speed', 'approach_speed', 'max_push_length'):
        if not getattr(layout, name) > 0:
            raise ValueError(f'expected {name} > 0, got {getattr(layout, name)!r}')
    if not 0 < layout.joint_speed_scale <= 1:
        raise ValueError(f'expected 0 < joint_speed_scale <= 1, got {layout.joint_speed_scale}')
    p_lo, p_hi = reach.check_box(layout.place_min, layout.place_max, 'place_min',
                                 'place_max')
    if layout.arm not in ('auto', 'left', 'right'):
        raise ValueError(f"expected arm 'auto', 'left' or 'right', got {layout.arm!r}")
    return replace(layout, base_to_bin=tuple(pose.tolist()),
                   workspace_min=lo, workspace_max=hi, place_min=p_lo, place_max=p_hi)


def layout_from_dict(values: dict) -> CellLayout:
    """Build a layout from a flat dict of parameter values (unknown keys ignored)."""
    names = {f.name for f in fields(CellLayout)}
    kwargs = {}
    for key, value in values.items():
        if key in names:
            kwargs[key] = tuple(value) if isinstance(value, (list, tuple)) else value
    return check_layout(CellLayout(**kwargs))


def load_cell_layout(path: str, node_name: str = 'driver_node') -> CellLayout:
    """Read a layout from a ROS 2 parameter YAML (``node: ros__parameters: {...}``).

    A plain flat mapping is accepted too.
    """
    with open(path) as f:
        data = yaml.safe_load(f) or {}
    for key in (node_name, f'/{node_name}', '/**'):
        if isinstance(data.get(key), dict) and 'ros__parameters' in data[key]:
            return layout_from_dict(data[key]['ros__parameters'])
    return layout_from_dict(data)
