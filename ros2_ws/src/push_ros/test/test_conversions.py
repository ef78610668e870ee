"""Stamps and /diagnostics messages: the conversions every node shares."""

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from push_core.health import HealthMonitor
from push_ros.conversions import diagnostic_array_from_report, stamp_ns_from_msg

S = 1_000_000_000


def test_stamp_ns():
    assert stamp_ns_from_msg(Time(sec=123, nanosec=4)) == 123 * S + 4
    assert stamp_ns_from_msg(Time()) == 0


def test_a_fresh_input_is_ok_with_its_age():
    health = HealthMonitor('scene', 2.0)
    health.input(S, S)
    array = diagnostic_array_from_report(health.report(2 * S), 'planner_node: /plan_push',
                                         'planner_node', Time(sec=1))
    status = array.status[0]
    assert status.level == DiagnosticStatus.OK and status.name == 'planner_node: /plan_push'
    assert array.header.stamp.sec == 1 and status.hardware_id == 'planner_node'
    assert {v.key: v.value for v in status.values}['scene age (s)'] == '1.000'


def test_no_input_yet_is_stale_and_unstamped_by_default():
    array = diagnostic_array_from_report(HealthMonitor('scene', 2.0).report(S),
                                         'n: /evaluate_grasps', 'n')
    assert array.status[0].level == DiagnosticStatus.STALE
    assert array.status[0].message == 'no scene received yet'
    assert (array.header.stamp.sec, array.header.stamp.nanosec) == (0, 0)


def test_every_status_carries_this_process_start_id():
    from push_ros.conversions import SESSION
    array = diagnostic_array_from_report(HealthMonitor('scene', 2.0).report(S), 'n: x', 'n')
    assert array.status[0].values[-1].key == 'session'
    assert array.status[0].values[-1].value == SESSION
    assert SESSION.startswith(f'{__import__("os").getpid()}-') and len(SESSION) > 9
