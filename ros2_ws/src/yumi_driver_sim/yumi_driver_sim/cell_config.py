"""The driver's cell.yaml values other nodes read (no rclpy; the launch files use it).

grasp_quality_node applies the driver's workspace rule (``push_core.reach``) to the grasps
it rates; ``cell.launch.py`` and ``sim.launch.py`` pass it :func:`reach_params` of the
cell.yaml they give driver_node, so one file holds the numbers on the cell.
"""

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
