"""driver_node: the /execute_push action on the simulated cell or the real YuMi.

One executable, one node class per mode, chosen by the ``mode`` parameter:

- ``mode:=sim`` (:class:`~yumi_driver_sim.sim_node.SimDriverNode`): the pybullet cell;
  also ``/camera/points``, ``/camera/image``, ``/capture``, ``/load_heap``,
  ``/sim/ground_truth`` and ``/sim/heap_state``.
- ``mode:=real`` (:class:`~yumi_driver_sim.real_node.RealDriverNode`): abb_ros2's YuMi
  ``joint_trajectory_controller``; success only when ``/joint_states`` arrived.

A lifecycle node: motion goals only in ACTIVE (``autostart`` true: configured and activated
at start). Parameters, topics and the bring-up on the cell: this package's README.md.
"""

from push_ros.node_runner import run_node
import rclpy
from yumi_driver_sim.driver_params import DriverParams
from yumi_driver_sim.node_base import DriverNodeBase, NODE_NAME
from yumi_driver_sim.real_node import RealDriverNode
from yumi_driver_sim.sim_node import SimDriverNode

NODE_CLASSES = {'sim': SimDriverNode, 'real': RealDriverNode}


def read_mode() -> str:
    """The ``mode`` parameter as the node will see it (command line or params file)."""
    probe = rclpy.create_node(NODE_NAME)
    try:
        return str(probe.declare_parameter('mode', DriverParams.mode).value)
    finally:
        probe.destroy_node()


def make_driver_node(mode: str) -> DriverNodeBase:
    """The lifecycle node of ``mode`` ('sim' or 'real'), configured and activated unless
    ``autostart`` is false."""
    if mode not in NODE_CLASSES:
        raise ValueError(f"expected mode 'sim' or 'real', got {mode!r}")
    node = NODE_CLASSES[mode]()
    if node.common.autostart:
        node.trigger_configure()
        node.trigger_activate()
    return node


def main(args=None) -> int:
    return run_node(lambda: make_driver_node(read_mode()), args, name='driver_node',
                    num_threads=4)


__all__ = ['main', 'make_driver_node', 'NODE_CLASSES']
