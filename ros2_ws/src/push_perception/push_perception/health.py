"""Input health bookkeeping for a node's /diagnostics (no rclpy, no message types).

A node feeds :class:`InputHealth` with what happens to its inputs (received, processed,
skipped) and, about once a second, turns :meth:`InputHealth.status` into a
``diagnostic_msgs/DiagnosticStatus``. Levels follow the ROS convention of
``diagnostic_msgs/DiagnosticStatus``:

- ``OK`` (0): the last input was processed and inputs keep arriving (or the node
  started less than ``stale_after`` ago and waits for its first input);
- ``WARN`` (1): the last input was skipped or refused (the reason is the message);
- ``ERROR`` (2): the last ``error_after`` inputs in a row were all skipped;
- ``STALE`` (3): no input for more than ``stale_after`` seconds (or none yet).

:class:`CauseLatch` says whether a cause is new, so that a node warns once per cause
(until the cause changes or clears) instead of once per input.

All times are seconds on one monotonic clock chosen by the caller.
"""

from collections import deque
from dataclasses import dataclass, field

OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}


@dataclass(frozen=True)
class HealthStatus:
    """One report: level, one-line message and key -> value strings."""

    level: int
    message: str
    values: dict[str, str]


@dataclass
class InputHealth:
    """Rate, age, processing time and the last skip reason of one input stream.

    Parameters
    ----------
    stale_after : float, seconds
        No input for longer than this: ``STALE``.
    error_after : int
        This many skipped inputs in a row: ``ERROR``.
    rate_window : float, seconds
        Input rate = inputs received in the last ``rate_window`` seconds / window.
    """

    stale_after: float = 5.0
    error_after: int = 5
    rate_window: float = 10.0
    started: float | None = None
    last_input: float | None = None
    last_age: float | None = None
    last_processing: float | None = None
    last_reason: str | None = None
    skipped_in_row: int = 0
    received: int = 0
    processed: int = 0
    skipped: int = 0
    _arrivals: deque = field(default_factory=deque)

    def __post_init__(self) -> None:
        if not self.stale_after > 0:
            raise ValueError(f'expected stale_after > 0 s, got {self.stale_after}')
        if self.error_after < 1:
            raise ValueError(f'expected error_after >= 1, got {self.error_after}')
        if not self.rate_window > 0:
            raise ValueError(f'expected rate_window > 0 s, got {self.rate_window}')

    def start(self, now: float) -> None:
        """The node is up at ``now`` (STALE counts from here until a first input)."""
        self.started = now

    def on_input(self, now: float, age: float | None = None) -> None:
        """An input arrived at ``now``; ``age`` = now minus its stamp (s), if known."""
        self.received += 1
        self.last_input = now
        self.last_age = age
        self._arrivals.append(now)
        self._trim(now)

    def on_processed(self, seconds: float) -> None:
        """The last input was processed in ``seconds`` (a result was published)."""
        self.processed += 1
        self.last_processing = seconds
        self.skipped_in_row = 0
        self.last_reason = None

    def on_skipped(self, reason: str, seconds: float | None = None) -> None:
        """The last input was skipped or refused, for ``reason``."""
        self.skipped += 1
        self.skipped_in_row += 1
        self.last_reason = reason
        if seconds is not None:
            self.last_processing = seconds

    def rate(self, now: float) -> float:
        """Inputs per second over the last ``rate_window`` seconds."""
        self._trim(now)
        span = self.rate_window
        if self.started is not None:
            span = min(span, max(now - self.started, 1e-9))
        return len(self._arrivals) / span

    def status(self, now: float) -> HealthStatus:
        """The level and message at ``now``, with the figures as strings."""
        since = self.last_input if self.last_input is not None else self.started
        silent = None if since is None else now - since
        values = {
            'input rate (Hz)': f'{self.rate(now):.2f}',
            'seconds since last input': '' if self.last_input is None
            else f'{now - self.last_input:.2f}',
            'age of last input at arrival (s)': '' if self.last_age is None
            else f'{self.last_age:.3f}',
            'last processing time (s)': '' if self.last_processing is None
            else f'{self.last_processing:.4f}',
            'last skip reason': self.last_reason or '',
            'inputs received': str(self.received),
            'inputs processed': str(self.processed),
            'inputs skipped': str(self.skipped),
        }
        if silent is None or silent > self.stale_after:
            what = 'no input yet' if self.last_input is None else \
                f'no input for {silent:.1f} s'
            return HealthStatus(STALE, f'{what} (stale after {self.stale_after:g} s)', values)
        if self.last_input is None:
            return HealthStatus(OK, 'waiting for the first input', values)
        if self.skipped_in_row >= self.error_after:
            return HealthStatus(ERROR, f'last {self.skipped_in_row} inputs skipped: '
                                f'{self.last_reason}', values)
        if self.skipped_in_row:
            return HealthStatus(WARN, f'last input skipped: {self.last_reason}', values)
        return HealthStatus(OK, 'inputs processed', values)

    def _trim(self, now: float) -> None:
        while self._arrivals and self._arrivals[0] < now - self.rate_window:
            self._arrivals.popleft()


class CauseLatch:
    """Report a cause once, until it changes or clears.

    >>> latch = CauseLatch()
    >>> latch.report('units'), latch.report('units'), latch.report('frame')
    (True, False, True)
    >>> latch.clear(); latch.report('frame')
    True
    """

    def __init__(self) -> None:
        self.cause: str | None = None

    def report(self, cause: str) -> bool:
        """True when ``cause`` differs from the current one (then it becomes current)."""
        if cause == self.cause:
            return False
        self.cause = cause
        return True

    def clear(self) -> bool:
        """The input is fine again; True if a cause was active."""
        was, self.cause = self.cause, None
        return was is not None
