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
  (by its stamp; the input stopped). With ``stale_from='arrival'`` the silence since
  the latest input *arrived* counts instead, and after :meth:`~HealthMonitor.start`
  the node is ``OK`` (waiting for its first input) for ``stale_after`` seconds;
- ``ERROR``: with ``error_after`` set, the last ``error_after`` inputs in a row were
  all refused;
- ``WARN``: a request or input was refused in the last ``recent`` seconds (with
  ``recent=None``: the last one was refused, until one is processed again);
- ``OK``.

:class:`CauseLatch` says whether a cause is new, so that a node warns once per cause
(until the cause changes or clears) instead of once per input.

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
        Seconds a refusal (WARN) or a failure (ERROR) stays in the level;
        None: a refusal stays until the next input is processed.
    window : float
        Seconds of arrivals the input rate is computed over.
    error_after : int, optional
        This many refusals in a row: ``ERROR`` (None: never for refusals).
    stale_from : str
        ``'stamp'`` (the latest input's stamp) or ``'arrival'`` (when it arrived).
    """

    def __init__(self, input_name: str, stale_after: float, recent: Optional[float] = 10.0,
                 window: float = 5.0, error_after: Optional[int] = None,
                 stale_from: str = 'stamp') -> None:
        if not stale_after > 0:
            raise ValueError(f'expected stale_after > 0 s, got {stale_after}')
        if error_after is not None and error_after < 1:
            raise ValueError(f'expected error_after >= 1, got {error_after}')
        if not window > 0:
            raise ValueError(f'expected window > 0 s, got {window}')
        if stale_from not in ('stamp', 'arrival'):
            raise ValueError(f"expected stale_from 'stamp' or 'arrival', got {stale_from!r}")
        self.input_name = input_name
        self.stale_after = float(stale_after)
        self.recent = None if recent is None else float(recent)
        self.window = float(window)
        self.error_after = error_after
        self.stale_from = stale_from
        self.started_ns: Optional[int] = None
        self.refused_in_row = 0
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

    def start(self, now_ns: int) -> None:
        """The node is up at ``now_ns`` (with ``stale_from='arrival'``: OK while it waits
        up to ``stale_after`` for a first input)."""
        self.started_ns = int(now_ns)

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
            if not refusal:
                self.refused_in_row = 0
                if self.recent is None:
                    self.last_refusal = ''
            else:
                self.refused_count += 1
                self.refused_in_row += 1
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
        level, message = OK, (f'{self.input_name}s processed' if self.stale_from == 'arrival'
                              else f'{self.input_name} input fresh')
        if self.recent is None:
            if self.refused_in_row:
                level, message = WARN, f'last {self.input_name} skipped: {self.last_refusal}'
        elif self.last_refusal and self._is_recent(self._refused_at, now_ns):
            level, message = WARN, f'last refusal: {self.last_refusal}'
        if self.error_after is not None and self.refused_in_row >= self.error_after:
            level, message = ERROR, (f'last {self.refused_in_row} {self.input_name}s '
                                     f'skipped: {self.last_refusal}')
        stale = (self._stale_by_arrival(now_ns) if self.stale_from == 'arrival'
                 else self._stale_by_stamp(age))
        if stale is not None:
            level, message = stale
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

    def _stale_by_stamp(self, age: Optional[float]) -> Optional[tuple]:
        if self.inputs == 0:
            return STALE, f'no {self.input_name} received yet'
        if age is None:
            return STALE, f'latest {self.input_name} has no stamp'
        if age > self.stale_after:
            return STALE, (f'latest {self.input_name} is {age:.1f} s old '
                           f'(stale after {self.stale_after:g} s)')
        return None

    def _stale_by_arrival(self, now_ns: int) -> Optional[tuple]:
        with self._lock:
            last = self._arrivals[-1] if self._arrivals else None
        since = last if last is not None else self.started_ns
        silent = None if since is None else (now_ns - since) * 1e-9
        if silent is not None and silent <= self.stale_after:
            return None if last is not None else (OK, f'waiting for the first '
                                                      f'{self.input_name}')
        what = (f'no {self.input_name} yet' if last is None
                else f'no {self.input_name} for {silent:.1f} s')
        return STALE, f'{what} (stale after {self.stale_after:g} s)'

    def _is_recent(self, at_ns: Optional[int], now_ns: int) -> bool:
        return at_ns is not None and (now_ns - at_ns) * 1e-9 <= self.recent


class CauseLatch:
    """Report a cause once, until it changes or clears; with ``hold``, a cause at most
    once per ``hold`` seconds however causes alternate.

    >>> latch = CauseLatch()
    >>> latch.report('units'), latch.report('units'), latch.report('frame')
    (True, False, True)
    >>> latch.clear(); latch.report('frame')
    True
    >>> held = CauseLatch(hold=10.0)
    >>> [held.report(c, t * 10**8) for t, c in enumerate('abab')]
    [True, True, False, False]

    Parameters
    ----------
    hold : float, optional
        Seconds during which a cause said once is not said again, even after another
        cause or a :meth:`clear` came between (then pass ``now_ns`` to :meth:`report`).
        :meth:`clear` returns True only when something was said since the last clear,
        so an "all well again" line is rate-limited with the warnings.
    """

    #: Causes whose last saying is remembered (the oldest is forgotten first).
    MEMORY = 64

    def __init__(self, hold: Optional[float] = None) -> None:
        self.cause: Optional[str] = None
        self.hold = None if hold is None else float(hold)
        self.suppressed = 0  # reports not said since the last one said
        self._said: dict = {}
        self._spoke = False

    def report(self, cause: str, now_ns: Optional[int] = None) -> bool:
        """True when ``cause`` is to be said now (then it becomes current)."""
        if cause == self.cause:
            self.suppressed += 1
            return False
        self.cause = cause
        if self.hold is not None and now_ns is not None:
            last = self._said.get(cause)
            if last is not None and (now_ns - last) * 1e-9 < self.hold:
                self.suppressed += 1
                return False
            self._said.pop(cause, None)
            self._said[cause] = int(now_ns)
            if len(self._said) > self.MEMORY:
                self._said.pop(next(iter(self._said)))
        self._spoke = True
        return True

    def take_suppressed(self) -> int:
        """Reports not said since the last call (and reset to 0)."""
        count, self.suppressed = self.suppressed, 0
        return count

    def clear(self) -> bool:
        """The input is fine again; True if a cause was active and said since the last
        clear."""
        was, self.cause = self.cause, None
        spoke, self._spoke = self._spoke, False
        return was is not None and spoke
