"""The cell cycle under faults, whole graph (issue 28): real node processes over DDS,
the sim driver's pybullet world, the heaps of scripts/demo_heaps/ (heap_4, 6 objects;
heap_3, 3 objects, where a grasp is found at once, for the grasp-mid-goal tests).

1. A burst of garbage clouds (tests/standins/garbage_camera.py: all NaN, noise, noise
   with inf pixels, 30 Hz) during a cycle: never an empty scene, never "bin clear" with
   objects left; the rejected frames are counted and named, /diagnostics WARN.
2. driver_node killed during an /execute_grasp goal and restarted 5 s later: WARN
   "waiting on driver_node" while it is gone; the restarted driver's new world is seen
   from its own diagnostics: the grasp is counted as failed, the cycle stops with ERROR
   naming the node; a new run's status starts clean.
3. planner_node killed and restarted 3 s later: the cycle holds with WARN and goes on;
   grasp_quality_node killed for good: the next run stops with ERROR after node_wait.
4. stop: after the current action by default (the grasp is not cancelled), a second stop
   is refused, stop_now cancels the running goal; two simultaneous starts: one runs.
"""

from collections import Counter
import re
import subprocess
import sys
import time

from conftest import INSTALL, ROOT
from graph_utils import call_service, spin_until, start_cycle, wait_for_driver_scene
import pytest

pytestmark = pytest.mark.ros_graph

HEAP = ROOT / 'scripts' / 'demo_heaps' / 'heap_4.json'    # 6 objects
#: A heap whose first observation has a grasp (heap_4's has none with the points model).
GRASP_HEAP = ROOT / 'scripts' / 'demo_heaps' / 'heap_3.json'    # 3 objects
GARBAGE = ROOT / 'tests' / 'standins' / 'garbage_camera.py'
CYCLE = 'cell_cycle_node: /perception/objects'
OK, WARN, ERROR, STALE = b'\x00', b'\x01', b'\x02', b'\x03'


def params_file(pkg, name):
    return ['--params-file', str(INSTALL / pkg / 'share' / pkg / 'config' / name)]


def start_driver(start_node, min_goal_time=0.0, heap=HEAP):
    """The sim driver on ``heap``; ``min_goal_time``: each goal lasts at least that long
    (the simulator alone finishes a missed suction grasp in 0.15 s)."""
    return start_node('yumi_driver_sim', 'driver_node',
                      *params_file('yumi_driver_sim', 'cell.yaml'),
                      params={'mode': 'sim', 'width': 320, 'height': 240,
                              'heap_file': str(heap), 'push_speed': 0.1,
                              'min_goal_time': min_goal_time})


def start_graph(start_node, planner=False, min_goal_time=0.0, heap=HEAP, **cycle_params):
    """driver (sim), segmentation, grasp quality, [planner,] cycle; returns them by name."""
    nodes = {'driver': start_driver(start_node, min_goal_time, heap)}
    nodes['segmentation'] = start_node('push_perception', 'segmentation_node',
                                       *params_file('push_perception', 'segmentation.yaml'))
    nodes['grasp_quality'] = start_node('grasp_quality', 'grasp_quality_node',
                                        *params_file('grasp_quality', 'grasp_quality.yaml'))
    if planner:
        nodes['planner'] = start_node('push_planner', 'planner_node',
                                      *params_file('push_planner', 'planner.yaml'))
    params = {'decision': 'grasp_only', 'scene_timeout': 60.0, 'capture_retry': 1.0,
              'max_actions': 3}
    params.update(cycle_params)
    nodes['cycle'] = start_node('push_cell', 'cell_cycle_node',
                                *params_file('push_cell', 'cell_cycle.yaml'), params=params)
    return nodes


class Watch:
    """The cycle's latched statuses and its /diagnostics (arrival time, status)."""

    def __init__(self, node):
        from diagnostic_msgs.msg import DiagnosticArray
        from push_interfaces.msg import CycleStatus
        from rclpy.qos import DurabilityPolicy, QoSProfile
        self.node, self.statuses, self.diags, self.heard = node, [], [], Counter()
        node.create_subscription(CycleStatus, '/cell_cycle/status', self.statuses.append,
                                 QoSProfile(depth=50,
                                            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        node.create_subscription(DiagnosticArray, '/diagnostics', self._diag, 50)

    def _diag(self, msg):
        self.diags.extend((time.monotonic(), s) for s in msg.status if s.name == CYCLE)
        self.heard.update({s.name.split(':')[0] for s in msg.status})

    def until_heard(self, node_name, timeout=30.0):
        """Wait until 3 of ``node_name``'s /diagnostics reached this test (and so, with
        discovery done under load too, the cycle): the cycle notices a lost node only once
        it has heard it (a node it never heard is unknown, not lost)."""
        assert spin_until(self.node, lambda: self.heard[node_name] >= 3, timeout), \
            f'fewer than 3 /diagnostics from {node_name}'
        spin_until(self.node, lambda: False, 1.5)  # one more status period for the cycle

    def diag(self, predicate, timeout, since=0.0):
        """The first cycle status after ``since`` (monotonic) that satisfies ``predicate``."""
        def found():
            return next((s for t, s in self.diags if t >= since and predicate(s)), None)
        spin_until(self.node, lambda: found() is not None, timeout)
        return found()

    def start(self):
        first = len(self.statuses)
        started = start_cycle(self.node)
        assert started is None or started.success, started.message
        assert spin_until(self.node, lambda: any(s.state == 'running'
                                                 for s in self.statuses[first:]), 30.0)
        return first

    def stopped(self, first, timeout):
        assert spin_until(self.node, lambda: any(s.state == 'stopped'
                                                 for s in self.statuses[first:]), timeout), \
            [(s.state, s.actions, s.last_reason) for s in self.statuses[first:]]
        return next(s for s in self.statuses[first:] if s.state == 'stopped')


def values(status):
    return {kv.key: kv.value for kv in status.values}


def check_counts(status):
    pushes_failed = status.failures - status.grasp_failures
    assert pushes_failed >= 0
    assert status.picks + status.grasp_failures + status.pushes + pushes_failed \
        == status.actions


def wait_for_executing_goal(node, action, timeout):
    """Spin until ``action`` reports a goal EXECUTING (its status topic)."""
    from action_msgs.msg import GoalStatus, GoalStatusArray
    from rclpy.qos import DurabilityPolicy, QoSProfile
    seen = []
    sub = node.create_subscription(
        GoalStatusArray, f'{action}/_action/status',
        lambda m: seen.extend(s for s in m.status_list if s.status == GoalStatus.STATUS_EXECUTING),
        QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    try:
        return spin_until(node, lambda: seen, timeout)
    finally:
        node.destroy_subscription(sub)


def start_garbage(ros_env, rate=30):
    """The garbage camera stand-in in its own process (stopped with the graph)."""
    log = open(ros_env.log_dir / 'garbage_camera.log', 'w')
    proc = subprocess.Popen([sys.executable, str(GARBAGE), '--rate', str(rate)],
                            env=ros_env.env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    proc.log_file, proc.log_path = log, log.name
    ros_env.processes.append(proc)
    return proc


def trigger(node, name):
    from std_srvs.srv import Trigger
    return call_service(node, Trigger, name, Trigger.Request(), retries=0)


def test_a_garbage_burst_during_a_cycle_is_never_bin_clear(start_node, rclpy_node, ros_env):
    from push_interfaces.msg import FrameRejection, SegmentedScene
    nodes = start_graph(start_node, max_actions=6)
    watch = Watch(rclpy_node)
    truth, scenes, rejected = [], [], []
    rclpy_node.create_subscription(SegmentedScene, '/perception/objects', scenes.append, 50)
    rclpy_node.create_subscription(FrameRejection, '/perception/rejected', rejected.append, 50)
    from rclpy.qos import DurabilityPolicy, QoSProfile
    rclpy_node.create_subscription(SegmentedScene, '/sim/ground_truth', truth.append,
                                   QoSProfile(depth=5,
                                              durability=DurabilityPolicy.TRANSIENT_LOCAL))
    wait_for_driver_scene(rclpy_node)
    garbage = start_garbage(ros_env)
    assert spin_until(rclpy_node, lambda: len(rejected) >= 30, 60.0), 'no rejections'
    started = time.monotonic()
    first = watch.start()
    last = watch.stopped(first, 240.0)
    garbage.kill()
    # The true outcome: no empty scene was ever published, and the cycle did not end
    # "bin clear" while the simulator still had objects in the bin.
    assert not [s for s in scenes if not s.objects]
    assert spin_until(rclpy_node, lambda: truth, 10.0)
    assert truth[-1].objects, 'the heap was cleared: the test proves nothing'
    assert 'bin clear' not in last.last_reason, last.last_reason
    check_counts(last)
    assert {r.cause for r in rejected} == {'no_valid', 'incoherent'}
    assert all(r.message.endswith('frame skipped') for r in rejected)
    # The rejections during the run are counted and named; /diagnostics said WARN.
    assert last.frames_rejected > 0
    warn = watch.diag(lambda s: s.level == WARN and 'frames rejected by segmentation_node'
                      in s.message, 5.0, since=started)
    assert warn is not None, [s.message for _, s in watch.diags[-5:]]
    # Segmentation's warnings stay rate-limited while the two causes alternate.
    text = ros_env.log_text(nodes['segmentation'])
    warnings = text.count('frame skipped (said once until the cause changes')
    minutes = (time.monotonic() - started) / 60.0 + 1.0
    assert warnings <= 2 * (6 * minutes + 1), warnings
    assert all(p.poll() is None for p in nodes.values())


def test_only_garbage_frames_stop_the_cycle_naming_the_rejected_frame(
        start_node, rclpy_node, ros_env):
    """A camera sending only garbage: no scene, the stop reason and /diagnostics say
    which frame was rejected and why (no driver, no capture service)."""
    start_node('push_perception', 'segmentation_node',
               *params_file('push_perception', 'segmentation.yaml'))
    start_node('push_cell', 'cell_cycle_node', *params_file('push_cell', 'cell_cycle.yaml'),
               params={'capture_service': '/no_capture_here', 'scene_timeout': 6.0})
    watch = Watch(rclpy_node)
    start_garbage(ros_env, rate=10)
    assert spin_until(rclpy_node, lambda: watch.statuses, 60.0)
    started = time.monotonic()
    first = watch.start()
    warn = watch.diag(lambda s: 'frames rejected by segmentation_node' in s.message, 10.0,
                      since=started)
    assert warn is not None and warn.level in (WARN, STALE), \
        [s.message for _, s in watch.diags[-3:]]
    last = watch.stopped(first, 60.0)
    assert last.frames_rejected > 0 and last.actions == 0
    assert re.match(r'stopped: no scene captured after the last motion within 6 s; \d+ frames '
                    r'rejected this run, the last: the cloud stamped \d+\.\d{3} s was '
                    r'rejected \((no_valid|incoherent)\): ', last.last_reason), last.last_reason
    error = watch.diag(lambda s: s.level == ERROR, 10.0, since=started)
    assert error is not None and 'rejected' in error.message


def test_a_driver_restart_mid_goal_is_a_failed_grasp_and_a_reset_world(
        start_node, rclpy_node, ros_env):
    nodes = start_graph(start_node, min_goal_time=3.0, heap=GRASP_HEAP, node_wait=30.0)
    watch = Watch(rclpy_node)
    wait_for_driver_scene(rclpy_node)
    watch.until_heard('driver_node')
    first = watch.start()
    assert wait_for_executing_goal(rclpy_node, '/execute_grasp', 120.0), 'no grasp goal'
    nodes['driver'].kill()
    killed = time.monotonic()
    warn = watch.diag(lambda s: s.level == WARN and 'waiting on driver_node' in s.message,
                      10.0, since=killed)
    assert warn is not None, [s.message for _, s in watch.diags[-5:]]
    noticed = next(t for t, s in watch.diags if s is warn)
    print(f'driver loss on /diagnostics {noticed - killed:.1f} s after the kill: {warn.message}')
    assert 'during /execute_grasp result' in warn.message
    spin_until(rclpy_node, lambda: time.monotonic() - killed >= 5.0, 6.0)
    nodes['driver'] = start_driver(start_node, min_goal_time=3.0, heap=GRASP_HEAP)
    last = watch.stopped(first, 90.0)
    # The interrupted grasp is a failed grasp, named; the reset world stops the cycle.
    assert 'driver_node restarted during /execute_grasp result' in last.last_reason
    assert 'its world was reset' in last.last_reason, last.last_reason
    assert last.grasp_failures >= 1 and last.actions >= 1
    check_counts(last)
    error = watch.diag(lambda s: s.level == ERROR, 10.0, since=killed)
    assert error is not None and 'driver_node restarted' in error.message
    # A new run starts clean: its first status has no counts and no old reason.
    again = watch.start()
    fresh = watch.statuses[again]
    assert (fresh.state, fresh.actions, fresh.failures, fresh.run) == ('running', 0, 0, 2)
    assert fresh.last_reason == 'run 2 started' and fresh.frames_rejected == 0
    stopped = trigger(rclpy_node, '/cell_cycle/stop_now')
    assert stopped.success, stopped.message
    watch.stopped(again, 120.0)
    assert all(p.poll() is None for name, p in nodes.items())


def test_a_restarted_planner_holds_the_cycle_a_lost_grasp_quality_stops_it(
        start_node, rclpy_node, ros_env):
    nodes = start_graph(start_node, planner=True, decision='threshold', max_actions=3,
                        node_wait=30.0)
    watch = Watch(rclpy_node)
    wait_for_driver_scene(rclpy_node)
    watch.until_heard('planner_node')
    first = watch.start()
    nodes['planner'].kill()
    killed = time.monotonic()
    # The cycle's 0.25 s watch says so within node_timeout (1.75 s); a loaded machine
    # (the grasp evaluation of six objects in flight) can take several seconds more. The
    # level is WARN, or STALE when the cycle has also waited too long for a scene (the
    # message then carries the degraded state too).
    warn = watch.diag(lambda s: s.level in (WARN, STALE)
                      and 'planner_node' in s.message and 'not heard for' in s.message,
                      60.0, since=killed)
    assert warn is not None, ([s.message for _, s in watch.diags[-5:]],
                              ros_env.log_text(nodes['cycle'])[-2000:])
    spin_until(rclpy_node, lambda: time.monotonic() - killed >= 3.0, 4.0)
    nodes['planner'] = start_node('push_planner', 'planner_node',
                                  *params_file('push_planner', 'planner.yaml'))
    last = watch.stopped(first, 240.0)
    # It went on after the restart and ended by one of its own rules, counts whole.
    assert any(why in last.last_reason for why in (
        'bin clear', 'max_actions 3', 'consecutive failures', 'nothing to do: ')), \
        last.last_reason
    # It acted, or the restarted planner's own answer (no push on heap_4's first view with
    # the points model) ended it: either way it went on past the restart.
    assert last.actions >= 1 or 'no push available' in last.last_reason, last.last_reason
    check_counts(last)
    text = ros_env.log_text(nodes['cycle'])
    assert 'planner_node not heard for' in text and 'planner_node is heard again' in text
    # grasp_quality_node gone for good: noticed while stopped; the next run holds
    # node_wait s, then ERROR.
    nodes['grasp_quality'].kill()
    gone = time.monotonic()
    warn = watch.diag(lambda s: 'grasp_quality_node not heard for' in s.message, 10.0,
                      since=gone)
    assert warn is not None and warn.level == WARN, [s.message for _, s in watch.diags[-3:]]
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=4.0)
    answer = call_service(rclpy_node, SetParameters, '/cell_cycle_node/set_parameters',
                          SetParameters.Request(parameters=[Parameter(name='node_wait',
                                                                      value=value)]))
    assert answer.results[0].successful, answer.results[0].reason
    second = watch.start()
    last = watch.stopped(second, 60.0)
    assert last.last_reason.startswith('stopped: grasp_quality_node lost before the next '
                                       'step: not heard for'), last.last_reason
    assert last.actions == 0
    error = watch.diag(lambda s: s.level == ERROR and 'grasp_quality_node lost' in s.message,
                       10.0, since=killed)
    assert error is not None


def test_stop_waits_for_the_action_stop_now_cancels_it_starts_do_not_race(
        start_node, rclpy_node, ros_env):
    start_graph(start_node, min_goal_time=3.0, heap=GRASP_HEAP, max_actions=10)
    watch = Watch(rclpy_node)
    wait_for_driver_scene(rclpy_node)
    # Two starts at once: exactly one starts the cycle.
    from std_srvs.srv import Trigger
    client = rclpy_node.create_client(Trigger, '/cell_cycle/start')
    assert client.wait_for_service(timeout_sec=30.0)
    futures = [client.call_async(Trigger.Request()) for _ in range(2)]
    assert spin_until(rclpy_node, lambda: all(f.done() for f in futures), 30.0)
    answers = sorted((f.result().success, f.result().message) for f in futures)
    assert answers[0] == (False, 'the cycle is already running'), answers
    assert answers[1] == (True, 'cycle started (run 1)'), answers
    first = next(i for i, s in enumerate(watch.statuses) if s.state == 'running')
    # stop during a grasp: the grasp runs to its end and counts as what it was.
    assert wait_for_executing_goal(rclpy_node, '/execute_grasp', 120.0)
    stop = trigger(rclpy_node, '/cell_cycle/stop')
    assert stop.success and stop.message.startswith(
        'stopping after the current action: the /execute_grasp goal runs to its end'), \
        stop.message
    again = trigger(rclpy_node, '/cell_cycle/stop')
    assert not again.success and again.message.startswith('a stop is already pending')
    last = watch.stopped(first, 120.0)
    assert last.last_reason == 'stopped by /cell_cycle/stop after the current action'
    assert last.actions == 1 and last.picks + last.grasp_failures == 1
    text = ros_env.log_text(next(p for p in ros_env.processes
                                 if 'cell_cycle_node' in p.args[0]))
    assert 'canceled' not in text.lower() and 'cancelled by' not in text
    # stop_now cancels the running grasp and says so; it counts as a failed grasp. The
    # heap is loaded again first: whatever the first grasp did, the second run starts on
    # the scene whose first observation has a grasp.
    loaded = trigger(rclpy_node, '/load_heap')
    assert loaded.success, loaded.message
    second = watch.start()
    assert wait_for_executing_goal(rclpy_node, '/execute_grasp', 120.0)
    now = trigger(rclpy_node, '/cell_cycle/stop_now')
    assert now.success and now.message == ('cancelled the running /execute_grasp goal; the '
                                           'cycle stops'), now.message
    last = watch.stopped(second, 60.0)
    assert 'cancelled by /cell_cycle/stop_now: ' in ros_env.log_text(
        next(p for p in ros_env.processes if 'cell_cycle_node' in p.args[0]))
    assert last.last_reason == 'stopped now by /cell_cycle/stop_now', last.last_reason
    assert last.run == 2 and last.grasp_failures == 1 and last.actions == 1
    check_counts(last)
    stop = trigger(rclpy_node, '/cell_cycle/stop')
    assert not stop.success and stop.message == 'the cycle is stopped'
