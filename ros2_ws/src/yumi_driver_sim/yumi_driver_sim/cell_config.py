"""The driver's cell.yaml values other nodes read (no rclpy; the launch files use it).

grasp_quality_node applies the driver's workspace rule (``push_core.reach``) to the grasps
it rates; ``cell.launch.py`` and ``sim.launch.py`` pass it :func:`reach_params` of the
cell.yaml they give driver_node, so one file holds the numbers on the cell;
:func:`config` and :func:`cell_reach` are the two launch files' shared lookups.
"""

import os

import yaml

#: driver_node parameters grasp quality's workspace rule reads (same names there).
REACH_PARAMS = ('workspace_min', 'workspace_max', 'approach_height', 'min_push_height')


def reach_params(path: str) -> dict:
    """``{name: value}`` of :data:`REACH_PARAMS` in a driver_node parameter file.

    Raises
    ------
    ValueError
        The file has no ``driver_node.ros__parameters`` or lacks one of them.
    """
    with open(path) as f:
        doc = yaml.safe_load(f) or {}
    values = (doc.get('driver_node') or {}).get('ros__parameters') or {}
    missing = [name for name in REACH_PARAMS if name not in values]
    if missing:
        raise ValueError(f'expected {", ".join(missing)} under driver_node.ros__parameters '
                         f'in {path}')
    return {name: values[name] for name in REACH_PARAMS}


def config(pkg: str, name: str) -> list:
    """``[path]`` of an installed package's ``config/<name>``, or ``[]`` if it ships none."""
    from ament_index_python.packages import get_package_share_directory
    path = os.path.join(get_package_share_directory(pkg), 'config', name)
    return [path] if os.path.exists(path) else []


def cell_reach() -> list:
    """``[{name: value}]`` of the installed cell.yaml's workspace rule, for
    grasp_quality_node (``[]`` without the file)."""
    return [reach_params(path) for path in config('yumi_driver_sim', 'cell.yaml')]
