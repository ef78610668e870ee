"""SteadyMultiThreadedExecutor: every message handled, no task submitted twice at once."""

import threading
import time

import pytest


@pytest.mark.ros_graph
def test_each_task_is_submitted_once_and_every_message_arrives(ros_domain_id):
    import rclpy
    from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
    from std_msgs.msg import Int32
    from push_ros.executor import SteadyMultiThreadedExecutor
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    executor = SteadyMultiThreadedExecutor(num_threads=4, context=context)
    submitted = []  # every task handed to the pool (plain callbacks: each is new)
    submit = executor._executor.submit

    def counting_submit(fn, handler, started):
        submitted.append(handler)
        return submit(fn, handler, started)

    executor._executor.submit = counting_submit
    try:
        sub_node = rclpy.create_node('executor_test_sub', context=context)
        pub_node = rclpy.create_node('executor_test_pub', context=context)
        received, ticks = [], []
        group = MutuallyExclusiveCallbackGroup()  # as driver_node's monitor group
        sub_node.create_subscription(Int32, 'executor_test', lambda m: received.append(m.data),
                                     100, callback_group=group)
        sub_node.create_timer(0.02, lambda: ticks.append(1), callback_group=group)
        pub = pub_node.create_publisher(Int32, 'executor_test', 100)
        executor.add_node(sub_node)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        deadline = time.monotonic() + 30.0  # discovery
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        for i in range(200):
            pub.publish(Int32(data=i))
            time.sleep(0.004)
        deadline = time.monotonic() + 30.0
        while len(received) < 200 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert received == list(range(200))
        assert ticks
        # rclpy's MultiThreadedExecutor submits a task again while it waits in the pool
        # (ros2/rclpy#1452); here each callback's task is submitted once.
        assert len(submitted) >= 200 and len({id(t) for t in submitted}) == len(submitted)
    finally:
        executor.shutdown()
        rclpy.try_shutdown(context=context)
