"""The cell cycle through the real graph: driver_node (sim, a committed hard heap),
segmentation_node, grasp_quality_node, planner_node and cell_cycle_node, each a process
with its installed config, over real DDS; grasps and pushes executed in pybullet."""

import re

from conftest import INSTALL, ROOT
from graph_utils import call_service, spin_until, start_cycle, wait_for_driver_scene
import pytest

pytestmark = pytest.mark.ros_graph

# 3 objects; the cycle grasps at once (heap_4's first view has no grasp and no push with
# the points model and edge segmentation).
HEAP = ROOT / 'scripts' / 'demo_heaps' / 'heap_3.json'
MAX_ACTIONS = 4


def params_file(pkg, name):
    return ['--params-file', str(INSTALL / pkg / 'share' / pkg / 'config' / name)]


def start_graph(start_node):
    # scan_multiplier 3: each cloud fuses 3 scans (the PhoXi's ScanMultiplier), as the
    # demo; it lowers the frame-to-frame noise of Q_o* (docs/results/quality_noise).
    start_node('yumi_driver_sim', 'driver_node', *params_file('yumi_driver_sim', 'cell.yaml'),
               params={'mode': 'sim', 'width': 320, 'height': 240, 'heap_file': str(HEAP),
                       'push_speed': 0.1, 'scan_multiplier': 3})
    start_node('push_perception', 'segmentation_node',
               *params_file('push_perception', 'segmentation.yaml'))
    start_node('grasp_quality', 'grasp_quality_node',
               *params_file('grasp_quality', 'grasp_quality.yaml'))
    start_node('push_planner', 'planner_node', *params_file('push_planner', 'planner.yaml'))
    # capture_retry 1 s: a lost best-effort cloud is re-captured sooner than the config's
    # 5 s (the driver republishes the same frame, so nothing else changes).
    return start_node('push_cell', 'cell_cycle_node',
                      *params_file('push_cell', 'cell_cycle.yaml'),
                      params={'max_actions': MAX_ACTIONS, 'scene_timeout': 60.0,
                              'capture_retry': 1.0})


def set_parameter(node, name, value):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    kinds = {str: ('PARAMETER_STRING', 'string_value'),
             int: ('PARAMETER_INTEGER', 'integer_value'),
             float: ('PARAMETER_DOUBLE', 'double_value')}
    kind, field = kinds[type(value)]
    pv = ParameterValue(type=getattr(ParameterType, kind), **{field: value})
    request = SetParameters.Request(parameters=[Parameter(name=name, value=pv)])
    return call_service(node, SetParameters, '/cell_cycle_node/set_parameters',
                        request).results[0]


def start(node, statuses):
    """Start the cycle (graph_utils.start_cycle); a lost answer is judged by the latched
    status. Returns the index of the first status after the start."""
    first = len(statuses)
    started = start_cycle(node)
    if started is None:
        assert any(s.state == 'running' for s in statuses[first:]), 'start: no answer'
    else:
        assert started.success, started.message
    return first


def run_cycle(node, statuses, timeout=150.0):
    """Start the cycle and wait until it stopped by itself; its last status."""
    first = start(node, statuses)
    assert spin_until(node, lambda: any(s.state == 'stopped' for s in statuses[first:]),
                      timeout), [(s.state, s.actions, s.last_reason) for s in statuses[first:]]
    return [s for s in statuses[first:] if s.state == 'stopped'][0], statuses[first:]


def failed(status):
    """Pushes refused or failed: the failures that were not grasps."""
    return status.failures - status.grasp_failures


def check_counts(status):
    assert failed(status) >= 0
    assert status.picks + status.grasp_failures + status.pushes + failed(status) \
        == status.actions
    assert status.pushes_without_motion <= status.pushes


def check_driver_results_logged(log, last):
    """The grasps and pushes went through the driver: the cycle logs, per action, the
    driver's own result message (the sim driver names the body it closed on)."""
    grasps = last.picks + last.grasp_failures
    assert len(re.findall(r': grasp (parallel_jaw|suction) on object \d+ .* - '
                          r'(parallel_jaw|suction) grasp on ', log)) == grasps
    assert len(re.findall(r': picked - \w+ grasp on object \d+: picked object', log)) \
        == last.picks
    assert len(re.findall(r': push \w+ on object \d+ .*: executed.* - push executed', log)) \
        == last.pushes
    assert len(re.findall(r': push \w+ on object \d+ .*: failed - ', log)) == failed(last)
    assert 'cycle ended' in log


def test_cycle_runs_through_the_graph_stops_by_itself_and_restarts(
        start_node, rclpy_node, ros_env):
    from push_interfaces.msg import CycleStatus
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_srvs.srv import Trigger
    cycle = start_graph(start_node)
    statuses = []
    rclpy_node.create_subscription(CycleStatus, '/cell_cycle/status', statuses.append,
                                   QoSProfile(depth=50,
                                              durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert spin_until(rclpy_node, lambda: statuses, 60.0), 'no /cell_cycle/status'
    assert statuses[-1].state == 'idle'
    assert len(wait_for_driver_scene(rclpy_node).objects) >= 3
    # A bad parameter is refused, whole; a good one is taken.
    bad = set_parameter(rclpy_node, 'decision', 'coin_flip')
    assert not bad.successful and 'decision' in bad.reason
    bad = set_parameter(rclpy_node, 'quality_threshold', 1.5)
    assert not bad.successful and 'quality_threshold' in bad.reason
    stopped = call_service(rclpy_node, Trigger, '/cell_cycle/stop', Trigger.Request())
    assert not stopped.success and 'idle' in stopped.message

    last, run = run_cycle(rclpy_node, statuses)
    assert 1 <= last.actions <= MAX_ACTIONS, last.last_reason
    check_counts(last)
    # It stopped by itself, for one of its stop rules, and said which ('nothing to do':
    # what is left has no grasp and no push, e.g. one object boundary shear cannot push).
    assert last.last_decision == 'stop'
    assert any(why in last.last_reason for why in (
        'bin clear', f'max_actions {MAX_ACTIONS}', 'consecutive failures',
        'nothing to do: ')), last.last_reason
    # One status per action, counts never going back; each names its decision.
    during = [s for s in run if s.state == 'running' and s.actions > 0]
    assert [s.actions for s in during] == list(range(1, last.actions + 1))
    assert all(s.last_decision in ('grasp', 'push') and s.last_reason for s in during)
    assert all(0.0 <= s.last_quality <= 1.0 for s in during)
    # The node logs 'cycle ended' before its final status; allow the file a moment.
    assert spin_until(rclpy_node, lambda: 'cycle ended' in ros_env.log_text(cycle), 5.0)
    check_driver_results_logged(ros_env.log_text(cycle), last)

    # A second start runs again from zero; stopping it mid-way works.
    second, _ = run_cycle(rclpy_node, statuses)
    check_counts(second)
    if any(why in last.last_reason for why in ('bin clear', 'nothing to do: ')):
        # What the first run left cannot be acted on: the second stops at once, its
        # counts from zero (not the first run's).
        assert second.actions == 0 and second.last_decision == 'stop', second.last_reason
    else:
        assert 1 <= second.actions <= MAX_ACTIONS
    first = start(rclpy_node, statuses)
    # While it runs, parameters are refused.
    busy = set_parameter(rclpy_node, 'max_actions', 2)
    if any(s.state == 'stopped' for s in statuses[first:]):
        pass    # it already ended (bin clear or failures): nothing was running
    else:
        assert not busy.successful and 'stop the cycle' in busy.reason
        # A stop retried after a lost answer finds the cycle stopped: accepted below.
        stop = call_service(rclpy_node, Trigger, '/cell_cycle/stop', Trigger.Request())
        assert stop.success or 'stopped' in stop.message, stop.message
    assert spin_until(rclpy_node, lambda: any(s.state == 'stopped'
                                              for s in statuses[first:]), 150.0)
    assert cycle.poll() is None and all(p.poll() is None for p in ros_env.processes)
