"""One ``main()`` for every node: init, build, spin on the steady executor, shut down.

::

    def main(args=None):
        return run_node(PlannerNode, args, num_threads=3)

A node whose parameters are refused at start (``ValueError`` from its constructor)
prints one line, ``<name>: cannot start: <reason>``, and exits with status 2; Ctrl-C
and an external shutdown end it with status 0 (STYLE.md: main catches only those).
"""

import sys
from typing import Callable, Optional

from push_ros.executor import SteadyMultiThreadedExecutor
import rclpy
from rclpy.executors import ExternalShutdownException

#: Exit status of a node that cannot start on its parameters.
EXIT_BAD_PARAMETERS = 2


def spin_forever(executor, node) -> int:
    """The default spin: until shutdown; status 0."""
    executor.spin()
    return 0


def run_node(make_node: Callable, args: Optional[list] = None, *, name: str = '',
             num_threads: int = 2, before_init: Optional[Callable[[], None]] = None,
             spin: Callable = spin_forever,
             on_shutdown: Optional[Callable] = None) -> int:
    """Run ``make_node()`` until shutdown and return the process's exit status.

    Parameters
    ----------
    make_node : callable
        Builds the node (after ``rclpy.init``).
    args : list of str, optional
        Command-line arguments for ``rclpy.init`` (None: ``sys.argv``).
    name : str
        Used in the one-line start error ('' = the class or function name).
    num_threads : int
        Worker threads (>= 2: rclpy warns on one) of the
        :class:`~push_ros.executor.SteadyMultiThreadedExecutor` (rclpy's
        MultiThreadedExecutor busy-loops, ros2/rclpy#1452). Callbacks of one mutually
        exclusive group (a node's default) still run one at a time.
    before_init : callable, optional
        Runs before ``rclpy.init`` (e.g. transport settings Fast DDS reads then).
    spin : callable
        ``spin(executor, node) -> int``; the default spins until shutdown.
    on_shutdown : callable, optional
        ``on_shutdown(node)`` before the node is destroyed.
    """
    name = name or getattr(make_node, '__name__', 'node')
    if before_init is not None:
        before_init()
    rclpy.init(args=args)
    node, status = None, 0
    try:
        node = make_node()
        executor = SteadyMultiThreadedExecutor(num_threads=num_threads)
        executor.add_node(node)
        status = spin(executor, node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as err:
        if node is not None:
            raise
        print(f'{name}: cannot start: {err}', file=sys.stderr)  # parameters out of range
        status = EXIT_BAD_PARAMETERS
    finally:
        if node is not None:
            if on_shutdown is not None:
                on_shutdown(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return status
