"""run_node: a node refused at start says so in one line and exits 2; hooks run in order."""

from push_ros.node_runner import EXIT_BAD_PARAMETERS, run_node


def test_a_node_refused_at_start_exits_2_with_one_line(capsys):
    calls = []

    def make():
        raise ValueError('expected voxel_size >= 0, got -1')

    status = run_node(make, [], name='demo_node', before_init=lambda: calls.append('init'),
                      on_shutdown=calls.append)
    assert status == EXIT_BAD_PARAMETERS == 2
    assert capsys.readouterr().err == 'demo_node: cannot start: expected voxel_size >= 0, got -1\n'
    assert calls == ['init']  # no node was made, so none is shut down


def test_spin_returns_the_status_and_the_node_is_shut_down():
    import rclpy
    seen = []

    def make():
        return rclpy.create_node('run_node_test')

    def spin(executor, node):
        seen.append(type(executor).__name__)
        return 7

    assert run_node(make, [], spin=spin, on_shutdown=lambda node: seen.append(node.get_name())
                    ) == 7
    assert seen == ['SteadyMultiThreadedExecutor', 'run_node_test']
    assert not rclpy.ok()
