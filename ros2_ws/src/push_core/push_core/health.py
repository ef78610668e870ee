"""What a node reports on /diagnostics, computed without rclpy or message types.

A :class:`HealthMonitor` is told when an input arrives (:meth:`~HealthMonitor.input`),
when a request or input has been processed (:meth:`~HealthMonitor.processed`, with its
outcome) and when a callback failed unexpectedly (:meth:`~HealthMonitor.failed`).
:meth:`~HealthMonitor.report` turns that into a :class:`HealthReport`: a level with
the meaning of ``diagnostic_msgs/DiagnosticStatus`` and the key/value pairs an
operator reads. Each package's ``conversions.py`` turns the report into a
``DiagnosticArray``.

Levels, first match wins:

- ``ERROR``: a callback raised an unexpected exception in the last ``recent`` seconds
  (the node answered ``success=false`` and kept running, but it has a bug to report);
- ``STALE``: no input yet, or the latest input is older than ``stale_after`` seconds
  (by its stamp; the input stopped);
- ``WARN``: a request or input was refused in the last ``recent`` seconds;
- ``OK``.

All times are nanoseconds of the node's clock (``now_ns``), passed in, so the monitor
is deterministic under test.
"""

from collections import deque
from dataclasses import dataclass
import threading
from typing import Optional

OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}


@dataclass(frozen=True)
class HealthReport:
    """One status: ``level`` (OK/WARN/ERROR/STALE), a one-line ``message`` and
    ``values``, a tuple of (key, value) string pairs in a fixed order."""

    level: int
    message: str
    values: tuple


class HealthMonitor:
    """Input rate and age, last processing time and outcome of one node.

    Parameters
    ----------
    input_name : str
        What the input is, for the messages (e.g. ``'scene'``).
    stale_after : float
        Seconds after the latest input's stamp at which the input counts as stopped.
    recent : float
        Seconds a refusal (WARN) or a failure (ERROR) stays in the level.
    window : float
        Seconds of arrivals the input rate is computed over.
    """

    def __init__(self, input_name: str, stale_after: float, recent: float = 10.0,
                 window: float = 5.0) -> None:
        self.input_name = input_name
        self.stale_after = float(stale_after)
        self.recent = float(recent)
        self.window = float(window)
        self._arrivals = deque(maxlen=200)
        self.inputs = 0
        self.last_stamp_ns: Optional[int] = None
        self.processed_count = 0
        self.refused_count = 0
        self.failed_count = 0
        self.last_duration: Optional[float] = None
        self.last_refusal: str = ''
        self._refused_at: Optional[int] = None
        self.last_failure: str = ''
        self._failed_at: Optional[int] = None
        # Callbacks of a multi-threaded executor report while the timer reads.
        self._lock = threading.Lock()

    def input(self, stamp_ns: int, now_ns: int) -> None:
        """An input stamped ``stamp_ns`` arrived at ``now_ns``."""
        with self._lock:
            self.inputs += 1
            self.last_stamp_ns = int(stamp_ns)
            self._arrivals.append(int(now_ns))

    def processed(self, duration: float, now_ns: int, refusal: str = '') -> None:
        """One request or input took ``duration`` seconds; ``refusal`` says why it was
        refused ('' when it succeeded)."""
        with self._lock:
            self.processed_count += 1
            self.last_duration = float(duration)
            if refusal:
                self.refused_count += 1
                self.last_refusal = refusal
                self._refused_at = int(now_ns)

    def failed(self, reason: str, now_ns: int) -> None:
        """A callback raised ``reason`` unexpectedly (the node survived it)."""
        with self._lock:
            self.failed_count += 1
            self.last_failure = reason
            self._failed_at = int(now_ns)

    def rate(self, now_ns: int) -> float:
        """Inputs per second over the last ``window`` seconds (0 with fewer than two)."""
        start = now_ns - int(self.window * 1e9)
        with self._lock:
            times = [t for t in self._arrivals if t >= start]
        if len(times) < 2 or times[-1] <= times[0]:
            return 0.0
        return (len(times) - 1) / ((times[-1] - times[0]) * 1e-9)

    def input_age(self, now_ns: int) -> Optional[float]:
        """Seconds since the latest input's stamp (None before the first, or unstamped)."""
        if not self.last_stamp_ns:
            return None
        return (now_ns - self.last_stamp_ns) * 1e-9

    def report(self, now_ns: int) -> HealthReport:
        """The current level, message and values; see the module docstring."""
        rate = self.rate(now_ns)
        age = self.input_age(now_ns)
        level, message = OK, f'{self.input_name} input fresh'
        if self.last_refusal and self._is_recent(self._refused_at, now_ns):
            level, message = WARN, f'last refusal: {self.last_refusal}'
        if self.inputs == 0:
            level, message = STALE, f'no {self.input_name} received yet'
        elif age is None:
            level, message = STALE, f'latest {self.input_name} has no stamp'
        elif age > self.stale_after:
            level, message = STALE, (f'latest {self.input_name} is {age:.1f} s old '
                                     f'(stale after {self.stale_after:g} s)')
        if self._is_recent(self._failed_at, now_ns):
            level, message = ERROR, f'callback failed: {self.last_failure}'
        values = (
            (f'{self.input_name} rate (Hz)', f'{rate:.2f}'),
            (f'{self.input_name} age (s)', 'none' if age is None else f'{age:.3f}'),
            (f'{self.input_name}s received', str(self.inputs)),
            ('stale after (s)', f'{self.stale_after:g}'),
            ('processed', str(self.processed_count)),
            ('refused', str(self.refused_count)),
            ('failed', str(self.failed_count)),
            ('last processing time (ms)', 'none' if self.last_duration is None
             else f'{1e3 * self.last_duration:.1f}'),
            ('last refusal', self.last_refusal or 'none'),
            ('last failure', self.last_failure or 'none'),
        )
        return HealthReport(level, message, values)

    def _is_recent(self, at_ns: Optional[int], now_ns: int) -> bool:
        return at_ns is not None and (now_ns - at_ns) * 1e-9 <= self.recent
