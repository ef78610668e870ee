"""push_perception.health: input rate, age, levels and the once-per-cause latch."""

from push_perception.health import CauseLatch, ERROR, InputHealth, OK, STALE, WARN
import pytest


def test_stale_before_the_first_input_and_after_inputs_stop():
    h = InputHealth(stale_after=2.0)
    h.start(100.0)
    assert (h.status(101.0).level, h.status(101.0).message) == (OK, 'waiting for the first input')
    assert h.status(102.5).level == STALE
    assert h.status(102.5).message == 'no input yet (stale after 2 s)'
    h.on_input(103.0, age=0.05)
    h.on_processed(0.12)
    s = h.status(103.5)
    assert s.level == OK and s.message == 'inputs processed'
    assert s.values['age of last input at arrival (s)'] == '0.050'
    assert s.values['last processing time (s)'] == '0.1200'
    s = h.status(105.5)
    assert s.level == STALE and s.message == 'no input for 2.5 s (stale after 2 s)'


def test_rate_over_the_window():
    h = InputHealth(stale_after=5.0, rate_window=10.0)
    h.start(0.0)
    for k in range(20):
        h.on_input(10.0 + 0.5 * k)  # 2 Hz from t = 10 s to 19.5 s
    assert h.rate(19.5) == pytest.approx(20 / 10.0)
    assert h.status(19.6).values['input rate (Hz)'] == '2.00'
    assert h.rate(25.0) == pytest.approx(10 / 10.0)  # arrivals 15.0 .. 19.5 remain


def test_warn_then_error_on_skips_and_ok_when_processed_again():
    h = InputHealth(stale_after=5.0, error_after=3)
    h.start(0.0)
    for k in range(2):
        h.on_input(1.0 + k)
        h.on_skipped('cloud in millimetres')
    s = h.status(2.5)
    assert s.level == WARN and s.message == 'last input skipped: cloud in millimetres'
    h.on_input(3.0)
    h.on_skipped('cloud in millimetres')
    s = h.status(3.5)
    assert s.level == ERROR and s.message == 'last 3 inputs skipped: cloud in millimetres'
    assert s.values['inputs skipped'] == '3' and s.values['inputs received'] == '3'
    h.on_input(4.0)
    h.on_processed(0.01)
    assert h.status(4.5).level == OK and h.status(4.5).values['last skip reason'] == ''


def test_invalid_settings():
    with pytest.raises(ValueError, match='expected stale_after > 0 s, got 0'):
        InputHealth(stale_after=0)
    with pytest.raises(ValueError, match='expected error_after >= 1, got 0'):
        InputHealth(error_after=0)
    with pytest.raises(ValueError, match='expected rate_window > 0 s, got -1'):
        InputHealth(rate_window=-1)


def test_cause_latch_reports_each_cause_once_until_it_changes_or_clears():
    latch = CauseLatch()
    assert [latch.report(c) for c in ('units', 'units', 'frame', 'frame', 'units')] == \
        [True, False, True, False, True]
    assert latch.clear() is True and latch.clear() is False
    assert latch.report('units') is True
