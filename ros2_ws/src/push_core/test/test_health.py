"""/diagnostics content: levels, rate, age, last processing time and refusal."""

from push_core.health import ERROR, HealthMonitor, OK, STALE, WARN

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
