"""push_cell's in-process graph: cell_cycle_node and a fake driver node in this process."""

import threading

import pytest


@pytest.fixture
def in_process_cycle(ros_domain_id):
    """``start(make_driver, **parameters)`` -> (cycle, driver): a CellCycleNode with the
    given parameters and ``make_driver(context)`` (an object with a ``node``), spun by one
    executor in this process over DDS in a private domain; torn down after the test."""
    import rclpy
    from push_cell.cell_cycle_node import CellCycleNode
    from push_ros.executor import SteadyMultiThreadedExecutor
    from rclpy.parameter import Parameter
    made = []

    def start(make_driver, **parameters):
        context = rclpy.context.Context()
        rclpy.init(context=context, domain_id=ros_domain_id)
        driver = make_driver(context)
        cycle = CellCycleNode(context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in parameters.items()])
        executor = SteadyMultiThreadedExecutor(num_threads=4, context=context)
        executor.add_node(driver.node)
        executor.add_node(cycle)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        made.append((context, executor, cycle, driver, spinner))
        return cycle, driver
    yield start
    for context, executor, cycle, driver, spinner in made:
        executor.shutdown()
        cycle.destroy_node()
        driver.node.destroy_node()
        rclpy.try_shutdown(context=context)
        spinner.join(timeout=5.0)
