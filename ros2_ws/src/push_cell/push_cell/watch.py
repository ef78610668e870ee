"""Are the nodes the cycle calls alive, and are they the ones it started with? (no rclpy)

Every node of the graph publishes ``/diagnostics`` at about 1 Hz, a status named
``<node>: <input>`` whose values end with ``session`` (the process's start id,
``push_ros.conversions.SESSION``); the sim driver adds ``world`` (the pybullet world the
goals run in, new on each heap load and each start). :class:`ServerWatch` keeps, per
node, when it was last heard and those two ids; the cycle asks it before and while it
waits on a node:

- ``lost``: heard before, silent for more than ``timeout`` s (killed, hung, or the
  network is gone): the cycle holds and waits for it (WARN on ``/diagnostics``);
- a new ``session``: the node restarted; a request or goal it had is lost;
- a new ``world``: the driver's world was reset (its heap is not the one the run was
  clearing).

A node never heard (one that publishes no diagnostics) is ``unknown``: the cycle then
relies on service availability and its timeouts alone, as before.

:class:`Degraded` holds what is degraded now (waiting on a node, frames rejected,
retrying), each kept ``recent`` s after it cleared so a 1 Hz reader sees it.
"""

from dataclasses import dataclass
import threading
from typing import Callable, Optional

from push_cell.step import StepError

#: The node behind each interface the cycle uses (the node names of the graph).
SERVERS = {
    '/evaluate_grasps': 'grasp_quality_node',
    '/plan_push': 'planner_node',
    '/execute_grasp': 'driver_node',
    '/execute_push': 'driver_node',
    '/capture': 'driver_node',
}


def node_of_status(name: str) -> str:
    """The node a ``/diagnostics`` status name ``'<node>: <input>'`` belongs to."""
    return name.split(':', 1)[0].strip().lstrip('/')


@dataclass(frozen=True)
class Heard:
    """The last status of one node: when (monotonic s) and its identities."""

    at: float
    session: str = ''
    world: str = ''
    stamp_ns: int = 0  # the status's header stamp (the node's clock when it sent it)
    hardware_id: str = ''  # the status's hardware_id (driver_node: 'yumi (real)' or 'yumi (sim)')


class ServerWatch:
    """Liveness and identity of the graph's nodes from their ``/diagnostics``.

    Parameters
    ----------
    timeout : float
        Seconds of silence after which a node heard before is ``lost`` (its diagnostics
        come at about 1 Hz, so 2 s notices a dead node within 2 s).
    """

    def __init__(self, timeout: float = 2.0) -> None:
        if not timeout > 0:
            raise ValueError(f'expected timeout > 0 s, got {timeout}')
        self.timeout = float(timeout)
        self._heard: dict = {}
        self._after_ns: Optional[int] = None
        self._first_after: dict = {}
        self._lock = threading.Lock()

    def heard(self, node: str, now: float, session: str = '', world: str = '',
              stamp_ns: int = 0, hardware_id: str = '') -> None:
        """A status of ``node`` stamped ``stamp_ns`` arrived at monotonic ``now``."""
        with self._lock:
            status = Heard(float(now), session, world, int(stamp_ns), str(hardware_id))
            self._heard[node] = status
            if (self._after_ns is not None and status.stamp_ns >= self._after_ns
                    and node not in self._first_after):
                self._first_after[node] = status

    def mark(self, after_ns: Optional[int]) -> None:
        """From now on keep each node's first status stamped at or after ``after_ns``
        (:meth:`first_after`), as it arrives; None: keep none."""
        with self._lock:
            self._after_ns = None if after_ns is None else int(after_ns)
            self._first_after = {}

    def first_after(self, node: str) -> Optional[Heard]:
        """The first status of ``node`` stamped at or after the last :meth:`mark`
        (None: none yet)."""
        with self._lock:
            return self._first_after.get(node)

    def last(self, node: str) -> Optional[Heard]:
        """What was last heard of ``node`` (None: never)."""
        with self._lock:
            return self._heard.get(node)

    def silent_for(self, node: str, now: float) -> Optional[float]:
        """Seconds since ``node`` was last heard (None: never heard)."""
        last = self.last(node)
        return None if last is None else now - last.at

    def state(self, node: str, now: float) -> str:
        """``'unknown'`` (never heard), ``'alive'`` or ``'lost'``."""
        silent = self.silent_for(node, now)
        if silent is None:
            return 'unknown'
        return 'lost' if silent > self.timeout else 'alive'


def identity_change(before: Optional[Heard], after: Optional[Heard]) -> Optional[str]:
    """How ``after`` differs from ``before`` for the cycle, or None.

    ``'world'``: the node reports another world (the sim driver reset its heap: a new
    heap or a restart); ``'session'``: the node restarted, its world (if it has one) the
    same. None when either is unknown or nothing changed.
    """
    if before is None or after is None:
        return None
    if before.world and after.world and before.world != after.world:
        return 'world'
    if before.session and after.session and before.session != after.session:
        return 'session'
    return None


#: driver_node's diagnostics hardware_id in sim mode: its motions never leave an arm in the
#: bin (the sim's gripper is not in the camera's view after a grasp or push, whatever its
#: outcome).
SIM_DRIVER = 'yumi (sim)'
#: How a driver answers a goal it refused before anything moved.
REFUSED = ('grasp refused:', 'push refused:')


def arm_may_be_away(driver: Optional[Heard], ok: bool, message: str) -> bool:
    """After a motion goal's result: may the arm be anywhere but home?

    A failed goal of the real driver ended where the arm was held (a fault, a stall, a
    cancel), at the grasp pose after a failed close, at the place pose after a failed
    release (yumi_driver_sim README): the next capture would see the arm, the next plan
    start in the bin. Only a success, a refusal (nothing moved) or the sim driver's
    failure leave it home; a driver never heard (no ``hardware_id``) counts as real.
    """
    if ok or str(message).startswith(REFUSED):
        return False
    return driver is None or driver.hardware_id != SIM_DRIVER


class NodeTrouble(StepError):
    """A node the cycle called was lost or restarted while it waited on it.

    ``fatal``: the cycle must stop (the node did not come back, or the driver's world
    was reset); otherwise it goes on with a fresh scene.
    """

    def __init__(self, message: str, fatal: bool) -> None:
        super().__init__(message)
        self.fatal = fatal


class NodeRetries:
    """Steps in a row retried after a non-fatal :class:`NodeTrouble`, at most ``limit``:
    a node that fails on this heap every time (a crash, a respawn) would otherwise keep
    the cycle retrying without ever counting an action."""

    def __init__(self, limit: int) -> None:
        self.limit, self.count = int(limit), 0

    def failed(self, trouble: NodeTrouble) -> None:
        """One more step interrupted; StepError once ``limit`` are in a row."""
        self.count += 1
        if self.count >= self.limit:
            raise StepError(f'{self.count} steps in a row interrupted by a lost or '
                            f'restarted node, the last: {trouble}')

    def succeeded(self) -> None:
        self.count = 0


class Degraded:
    """What is degraded now, by key, each kept ``recent`` s after it cleared.

    >>> d = Degraded(recent=10.0)
    >>> d.set('wait:planner_node', 'waiting on planner_node', 0.0)
    >>> d.clear('wait:planner_node', 1.0); d.messages(5.0), d.messages(12.0)
    (['waiting on planner_node (until 4.0 s ago)'], [])
    """

    def __init__(self, recent: float = 10.0) -> None:
        self.recent = float(recent)
        self._active: dict = {}
        self._cleared: dict = {}
        self._lock = threading.Lock()

    def set(self, key: str, message: str, now: float) -> None:
        with self._lock:
            self._active[key] = message
            self._cleared.pop(key, None)

    def clear(self, key: str, now: float) -> None:
        with self._lock:
            message = self._active.pop(key, None)
            if message is not None:
                self._cleared[key] = (message, float(now))

    def drop(self, key: str) -> None:
        """Forget ``key`` at once (superseded by another condition)."""
        with self._lock:
            self._active.pop(key, None)
            self._cleared.pop(key, None)

    def clear_all(self) -> None:
        with self._lock:
            self._active.clear()
            self._cleared.clear()

    def active(self, key: str) -> bool:
        with self._lock:
            return key in self._active

    def messages(self, now: float) -> list:
        """Active conditions, then those cleared within ``recent`` s (with how long ago)."""
        with self._lock:
            out = list(self._active.values())
            for key, (message, at) in list(self._cleared.items()):
                if now - at > self.recent:
                    del self._cleared[key]
                else:
                    out.append(f'{message} (until {now - at:.1f} s ago)')
        return out


class NodeGuard:
    """What the cycle does about the nodes it waits on (no rclpy; the node's clock).

    Parameters
    ----------
    watch : ServerWatch
    degraded : Degraded
        Gets ``wait:<node>`` while a node is lost.
    node_wait : float
        Seconds the cycle holds for a lost node before the trouble is fatal.
    say : callable(level, text)
        The log (``level`` 'info' or 'warning').
    """

    def __init__(self, watch: ServerWatch, degraded: Degraded, node_wait: float,
                 say: Callable[[str, str], None]) -> None:
        self.watch, self.degraded, self.node_wait, self.say = watch, degraded, node_wait, say
        self.known: dict = {}  # node -> Heard: the identity the run has seen it with
        self._after_ns: Optional[int] = None  # the run's start (node clock, ns)
        self._settled: set = set()  # nodes heard since the start

    def start_run(self, nodes, after_ns: Optional[int] = None) -> None:
        """A run starts: the nodes' identities now are the run's.

        With ``after_ns`` (the node clock at the start), a node's statuses up to and
        including its first one stamped at or after it (kept as it arrives,
        :meth:`ServerWatch.first_after`) may still change its world within the same
        session without that being a reset: the status the cycle last heard before the
        start can show a world the client replaced just before starting (make demo loads
        a heap, then starts), and one stamped before the start can arrive after it. A
        change after that first status is a reset, however late the cycle looks. A new
        session is a restart whenever it shows.
        """
        self.known = {node: self.watch.last(node) for node in nodes}
        self._after_ns = after_ns
        self._settled: set = set()
        self.watch.mark(after_ns)

    def check(self, node: Optional[str], doing: str, now: float,
              in_flight: bool = True) -> bool:
        """True while ``node`` is lost (the caller holds); NodeTrouble when it restarted
        while it had something of the cycle's (``in_flight``; fatal when its world was
        reset, whatever it had) or stayed lost for ``node_wait`` s. ``doing`` says what
        the cycle was doing (``'during /plan_push'``). None: no check."""
        if node is None:
            return False
        self._identity(node, doing, in_flight)
        return self._lost(node, doing, now)

    def notice(self, nodes, now: float) -> bool:
        """Whatever the cycle is doing: a lost node is degraded (``lost:<node>``) and
        logged once, and its return too. True when a loss was noticed just now."""
        new = False
        for node in nodes:
            key = f'lost:{node}'
            lost = self.watch.state(node, now) == 'lost'
            if lost and not self.degraded.active(f'wait:{node}'):
                silent = self.watch.silent_for(node, now)
                if not self.degraded.active(key):
                    new = True
                    self.say('warning', f'{node} not heard for {silent:.1f} s')
                self.degraded.set(key, f'{node} not heard for {silent:.1f} s', now)
            elif self.degraded.active(key):
                self.degraded.clear(key, now)
                if not lost:
                    self.say('info', f'{node} is heard again')
        return new

    def _identity(self, node: str, doing: str, in_flight: bool) -> None:
        before, heard = self.known.get(node), self.watch.last(node)
        if self._after_ns is not None and node not in self._settled and heard is not None:
            # The run's identity: the first status stamped after the start (kept as it
            # arrived), or until there is one the latest; a later change is a reset.
            first = self.watch.first_after(node)
            if first is not None:
                self._settled.add(node)
            base = heard if first is None else first
            if before is None or before.session == base.session:
                self.known[node] = before = base
        change = identity_change(before, heard)
        if heard is not None:
            self.known[node] = heard
        if change is None:
            return
        what = (f'{node} restarted {doing} (session {before.session} -> {heard.session})'
                if before.session != heard.session else f'{node} loaded another heap {doing}')
        if change == 'world':
            raise NodeTrouble(f'{what} and its world was reset (world {before.world} -> '
                              f'{heard.world}): the heap this run was clearing is gone; '
                              'start a new run', fatal=True)
        if not in_flight:
            self.say('warning', f'{what}; nothing of the cycle was in flight there')
            return
        raise NodeTrouble(f'{what}: what it was doing for the cycle is lost', fatal=False)

    def _lost(self, node: str, doing: str, now: float) -> bool:
        key = f'wait:{node}'
        silent = self.watch.silent_for(node, now)
        if self.watch.state(node, now) != 'lost':
            if self.degraded.active(key):
                self.degraded.clear(key, now)
                self.say('info', f'{node} is heard again; the cycle goes on')
            return False
        if not self.degraded.active(key):
            self.say('warning', f'{node} not heard for {silent:.1f} s {doing}: the cycle '
                     f'holds for it (node_wait {self.node_wait:g} s)')
        self.degraded.drop(f'lost:{node}')
        self.degraded.set(key, f'waiting on {node}: not heard for {silent:.1f} s {doing}', now)
        if silent > self.node_wait:
            raise NodeTrouble(f'{node} lost {doing}: not heard for {silent:.0f} s (node_wait '
                              f'{self.node_wait:g} s)', fatal=True)
        return True
