"""The whole-graph fixtures themselves: a private domain, process clean-up."""

import os
import pathlib

from graph_utils import spin_until
import pytest


def test_each_worker_has_its_own_block_of_domain_ids(ros_domain_block):
    index = int(os.environ.get('PYTEST_XDIST_WORKER', 'gw0')[2:])
    size = 100 // int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1'))
    assert ros_domain_block == range(1 + index * size, 1 + (index + 1) * size)


@pytest.mark.ros_graph
def test_private_domain_and_node(ros_env, rclpy_node, ros_domain_block, next_ros_domain_id):
    assert ros_env.domain_id in ros_domain_block
    # The graphs that follow in this worker get the other ids of its block, in turn.
    later = [next_ros_domain_id() for _ in range(len(ros_domain_block) - 1)]
    assert sorted(later + [ros_env.domain_id]) == list(ros_domain_block)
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


@pytest.mark.ros_graph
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


def test_a_test_given_a_domain_without_the_ros_graph_marker_fails(pytester):
    pytester.makeconftest(pathlib.Path(__file__).parents[1].joinpath('conftest.py')
                          .read_text())
    pytester.makeini('[pytest]\nmarkers =\n    ros_graph: starts a ROS graph\n')
    pytester.makepyfile("""
        import pytest

        def test_unmarked(ros_domain_id):
            pass

        @pytest.mark.ros_graph
        def test_marked(ros_domain_id):
            pass
    """)
    result = pytester.runpytest('-p', 'no:cacheprovider', '-p', 'no:dash')
    result.assert_outcomes(passed=1, errors=1)
    result.stdout.fnmatch_lines(['*ERROR at setup of test_unmarked*',
                                 'expected @pytest.mark.ros_graph on a test that talks *'])
