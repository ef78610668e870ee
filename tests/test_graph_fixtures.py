"""The whole-graph fixtures themselves: a private domain, process clean-up."""

import os

from graph_utils import spin_until


def test_private_domain_and_node(ros_env, rclpy_node):
    assert 1 <= ros_env.domain_id <= 100
    assert ros_env.env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert rclpy_node.context.get_domain_id() == ros_env.domain_id
    # The node talks in its domain: a message it publishes reaches its own subscription
    # through DDS (spin_until returns False unless the predicate becomes true in time).
    from std_msgs.msg import String
    received = []
    rclpy_node.create_subscription(String, '/fixture_check', received.append, 10)
    pub = rclpy_node.create_publisher(String, '/fixture_check', 10)
    assert not spin_until(rclpy_node, lambda: received, 0.2)  # nothing before publishing
    assert spin_until(rclpy_node, lambda: pub.publish(String(data='hello')) or received,
                      30.0)
    assert received[0].data == 'hello'


def test_processes_are_stopped(ros_env):
    import subprocess
    import sys
    proc = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'],
                            start_new_session=True)
    proc.log_file = open(os.devnull, 'w')
    proc.log_path = os.devnull
    ros_env.processes.append(proc)
    ros_env.stop_all()
    assert proc.poll() is not None
