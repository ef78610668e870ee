"""/diagnostics content: levels, rate, age, last processing time and refusal."""

from push_core.health import CauseLatch, ERROR, HealthMonitor, OK, STALE, WARN
import pytest

S = 10**9


def _values(report):
    return dict(report.values)


def test_levels_follow_inputs_refusals_and_failures():
    health = HealthMonitor('scene', stale_after=2.0, recent=10.0, window=5.0)
    first = health.report(0)
    assert first.level == STALE and first.message == 'no scene received yet'
    for k in range(5):                                  # 2 Hz, stamps 0.1 s old on arrival
        health.input(k * S // 2, k * S // 2 + S // 10)
    now = 2 * S + S // 10
    report = health.report(now)
    assert report.level == OK and report.message == 'scene input fresh'
    values = _values(report)
    assert values['scene rate (Hz)'] == '2.00'
    assert values['scene age (s)'] == '0.100' and values['scenes received'] == '5'
    health.processed(0.0123, now, 'bad request: expected unique object ids, got id 3 twice')
    warn = health.report(now)
    assert warn.level == WARN and 'id 3 twice' in warn.message
    assert _values(warn)['last processing time (ms)'] == '12.3'
    assert _values(warn)['refused'] == '1'
    assert health.report(now + 11 * S).level == STALE            # refusal no longer recent
    stale = health.report(now + 3 * S)                           # inputs stopped 3 s ago
    assert stale.level == STALE and stale.message == 'latest scene is 3.1 s old (stale after 2 s)'
    assert _values(stale)['scene rate (Hz)'] == '2.00'
    assert _values(health.report(now + 30 * S))['scene rate (Hz)'] == '0.00'
    health.failed("ValueError('boom')", now)
    assert health.report(now).level == ERROR
    assert health.report(now).message == "callback failed: ValueError('boom')"
    assert _values(health.report(now))['failed'] == '1'


def test_unstamped_input_is_stale_and_success_clears_nothing_else():
    health = HealthMonitor('scene', stale_after=2.0)
    health.input(0, 5 * S)
    assert health.report(5 * S).level == STALE
    assert health.report(5 * S).message == 'latest scene has no stamp'
    health.input(5 * S, 5 * S)
    health.processed(0.001, 5 * S)
    report = health.report(5 * S)
    assert report.level == OK and _values(report)['last refusal'] == 'none'
    assert _values(report)['processed'] == '1'


def _segmentation_monitor(stale_after=2.0, error_after=5):
    """The rules segmentation_node uses: silence since arrival, refusals until a success."""
    health = HealthMonitor('input', stale_after, recent=None, window=10.0,
                           error_after=error_after, stale_from='arrival')
    health.start(100 * S)
    return health


def test_by_arrival_ok_while_waiting_then_stale_before_and_after_inputs():
    health = _segmentation_monitor()
    assert (health.report(101 * S).level, health.report(101 * S).message) == \
        (OK, 'waiting for the first input')
    assert health.report(102 * S + S // 2).level == STALE
    assert health.report(102 * S + S // 2).message == 'no input yet (stale after 2 s)'
    health.input(103 * S - S // 20, 103 * S)          # stamped 0.05 s before arrival
    health.processed(0.12, 103 * S)
    report = health.report(103 * S + S // 2)
    assert report.level == OK and report.message == 'inputs processed'
    assert _values(report)['input age (s)'] == '0.550'
    assert _values(report)['last processing time (ms)'] == '120.0'
    report = health.report(105 * S + S // 2)
    assert report.level == STALE and report.message == 'no input for 2.5 s (stale after 2 s)'


def test_refusals_in_a_row_warn_then_error_and_a_success_clears_them():
    health = _segmentation_monitor(stale_after=5.0, error_after=3)
    for k in range(2):
        health.input(0, (101 + k) * S)
        health.processed(0.001, (101 + k) * S, 'cloud in millimetres')
    report = health.report(102 * S + S // 2)
    assert report.level == WARN and report.message == 'last input skipped: cloud in millimetres'
    health.input(0, 103 * S)
    health.processed(0.001, 103 * S, 'cloud in millimetres')
    report = health.report(103 * S + S // 2)
    assert (report.level, report.message) == (ERROR,
                                              'last 3 inputs skipped: cloud in millimetres')
    assert _values(report)['refused'] == '3' and _values(report)['inputs received'] == '3'
    health.input(0, 104 * S)
    health.processed(0.01, 104 * S)
    report = health.report(104 * S + S // 2)
    assert report.level == OK and _values(report)['last refusal'] == 'none'
    assert health.report(200 * S).level == STALE  # stale outranks the refusal rules


def test_invalid_settings():
    with pytest.raises(ValueError, match='expected stale_after > 0 s, got 0'):
        HealthMonitor('input', 0)
    with pytest.raises(ValueError, match='expected error_after >= 1, got 0'):
        HealthMonitor('input', 1.0, error_after=0)
    with pytest.raises(ValueError, match='expected window > 0 s, got -1'):
        HealthMonitor('input', 1.0, window=-1)
    with pytest.raises(ValueError, match="expected stale_from 'stamp' or 'arrival'"):
        HealthMonitor('input', 1.0, stale_from='clock')


def test_cause_latch_reports_each_cause_once_until_it_changes_or_clears():
    latch = CauseLatch()
    assert [latch.report(c) for c in ('units', 'units', 'frame', 'frame', 'units')] == \
        [True, False, True, False, True]
    assert latch.clear() is True and latch.clear() is False
    assert latch.report('units') is True


def test_cause_latch_with_hold_says_alternating_causes_once_per_hold():
    latch = CauseLatch(hold=10.0)
    s = 10**9
    # Causes alternating at 30 Hz for 20 s: each said once per 10 s, not 600 times.
    said = [latch.report('noise' if k % 2 else 'nan', k * s // 30) for k in range(600)]
    assert sum(said) == 4 and said[:2] == [True, True]
    assert latch.take_suppressed() == 596 and latch.take_suppressed() == 0
    # "All well again" is said only when a warning was said since the last one.
    latch = CauseLatch(hold=10.0)
    assert latch.report('noise', 0) and latch.clear()
    assert not latch.report('noise', s) and not latch.clear()
    assert latch.report('noise', 11 * s) and latch.clear()
    # The same cause in a row is said once whatever the time (the latch's old rule).
    assert latch.report('units', 12 * s) and not latch.report('units', 40 * s)


def test_cause_latch_forgets_the_oldest_cause_beyond_its_memory():
    latch = CauseLatch(hold=10.0)
    for k in range(CauseLatch.MEMORY + 1):
        assert latch.report(f'frame:{k}', 0)
    assert latch.report('frame:0', 1)    # forgotten: said again
    assert not latch.report(f'frame:{CauseLatch.MEMORY}', 2)
