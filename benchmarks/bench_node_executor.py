"""Benchmark: every node idle on the steady executor against rclpy's stock one.

Each node class the executables run (planner_node, grasp_quality_node,
segmentation_node, cell_cycle_node, driver_node in real mode) is built in this process
on a private context and spun idle for ``--seconds`` by
:class:`push_ros.executor.SteadyMultiThreadedExecutor` (what ``push_ros.node_runner``
runs every node on) and, as the baseline in the same run, by rclpy's
``MultiThreadedExecutor``, with the thread count of its ``main()``. Printed per node:
the process CPU time per second of each and their ratio; the last line is one JSON
object. Idle means no client: what remains is the executor's own work plus the nodes'
timers (/diagnostics at 1 Hz, the driver's 50 Hz monitor).

    python benchmarks/bench_node_executor.py [--seconds S]
"""

import argparse
import json
import os
import pathlib
import sys
import threading
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / 'scripts'))

from graph_launch import private_domain_id  # noqa: E402, I100


def node_classes():
    from grasp_quality.grasp_quality_node import GraspQualityNode
    from push_cell.cell_cycle_node import CellCycleNode
    from push_perception.segmentation_node import SegmentationNode
    from push_planner.planner_node import PlannerNode
    from yumi_driver_sim.real_node import RealDriverNode
    # name -> (factory(context), threads of its main())
    return {
        'planner_node': (lambda c: PlannerNode(context=c), 3),
        'grasp_quality_node': (lambda c: GraspQualityNode(context=c), 3),
        'segmentation_node': (lambda c: SegmentationNode(context=c), 2),
        'cell_cycle_node': (lambda c: CellCycleNode(context=c), 2),
        'driver_node (real)': (lambda c: RealDriverNode(
            context=c, parameter_overrides=_real_overrides()), 4),
    }


def _real_overrides():
    from rclpy.parameter import Parameter
    return [Parameter('mode', value='real'), Parameter('dry_run', value=True)]


def idle_cpu(make, threads: int, executor_class, seconds: float, domain: int) -> float:
    """CPU seconds per second of this process while ``make``'s node spins idle."""
    import rclpy
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain)
    try:
        node = make(context)
        executor = executor_class(num_threads=threads, context=context)
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        time.sleep(1.0)  # start-up work (discovery, first timers) is not idle
        cpu0, t0 = time.process_time(), time.monotonic()
        time.sleep(seconds)
        cpu = (time.process_time() - cpu0) / (time.monotonic() - t0)
        executor.shutdown()
        spinner.join(timeout=5.0)
        node.destroy_node()
        return cpu
    finally:
        rclpy.try_shutdown(context=context)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=5.0)
    args = parser.parse_args()
    from push_ros.executor import SteadyMultiThreadedExecutor
    from rclpy.executors import MultiThreadedExecutor
    domain = private_domain_id()
    rows = {}
    print(f'{"node":22s} {"steady CPU/s":>13s} {"stock CPU/s":>12s} {"stock/steady":>13s}')
    for name, (make, threads) in node_classes().items():
        steady = idle_cpu(make, threads, SteadyMultiThreadedExecutor, args.seconds, domain)
        stock = idle_cpu(make, threads, MultiThreadedExecutor, args.seconds, domain)
        rows[name] = {'threads': threads, 'steady_cpu_per_s': round(steady, 4),
                      'stock_cpu_per_s': round(stock, 4),
                      'ratio': round(stock / steady, 2) if steady > 0 else None}
        print(f'{name:22s} {steady:13.3f} {stock:12.3f} {stock / max(steady, 1e-9):13.1f}')
    print(json.dumps({'benchmark': 'node_executor', 'seconds': args.seconds,
                      'load': os.getloadavg()[0], 'nodes': rows}))


if __name__ == '__main__':
    main()
