"""cloud_replay_node: publish the PointCloud2 messages of a rosbag2 recording.

Parameters
----------
bag : string (required)
    rosbag2 folder (metadata.yaml + .mcap or .db3) or its storage file.
topic : string, default ``/camera/points``
    Topic read from the bag; the clouds are published on the same name (remap
    with ``--ros-args -r /camera/points:=...``).
rate : double, Hz, default 0.0
    > 0: publish at this fixed rate; 0: keep the recorded timing.
loop : bool, default false
    Start over at the end. Without loop the node exits with status 0 one second
    after the last message.
restamp : bool, default false
    Replace header.stamp by the current time (recorded stamps are kept otherwise,
    so results can be matched to the recording's ground truth).
wait_for_subscribers : bool, default true
    Hold the first message until someone subscribes.

Parameters are read once at start; a change at run time is refused with that reason.

``bag`` may be a rosbag2 folder, or a ``.mcap``/``.db3`` storage file alone (no
metadata.yaml needed). Before the first message is published the whole topic is read
once: every message must be readable (MCAP chunk CRCs are checked where the file
carries them) and parse as a PointCloud2 (:func:`push_perception.cloud.raw_cloud_from_cdr`,
layout checked). A missing, unreadable, truncated or corrupted bag, a topic not in the
bag or not PointCloud2 logs ONE error line ``cannot replay: ...`` and exits with status 1
(no traceback); so does a read error during the replay itself. The raw CDR bytes are
deserialised with ``rclpy.serialization.deserialize_message`` (C speed).

``/diagnostics`` (about 1 Hz, ``cloud_replay_node: <topic>``, hardware id the bag): clouds
published, publish rate (Hz), the latest published stamp's age, the state (waiting for
a subscriber, replaying, finished) and the last error; OK, or ERROR with the error
(sent once more, best effort, just before the node exits with status 1: only a
subscriber that already discovered the node gets it). A replay has no STALE: the
recording, not a live source, sets the timing.
"""

from dataclasses import dataclass
import sys
import time
from typing import Iterator, Optional

from diagnostic_msgs.msg import DiagnosticArray
from push_core.health import ERROR, HealthMonitor, HealthReport, OK
from push_perception import cloud
from push_perception.bag import bag_topics, BagError, BagMessage, POINTCLOUD2, read_messages
from push_ros.conversions import diagnostic_array_from_report
from push_ros.node_runner import run_node
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import PointCloud2


@dataclass(frozen=True)
class ReplayParams:
    """The replay node's parameters."""

    bag: str = ''
    topic: str = '/camera/points'
    rate: float = 0.0
    loop: bool = False
    restamp: bool = False
    wait_for_subscribers: bool = True


def check_bag(params: ReplayParams) -> str | None:
    """None if the bag can be replayed, else a message saying why not."""
    if not params.bag:
        return 'parameter bag is empty; pass -p bag:=<rosbag2 folder>'
    if params.rate < 0:
        return f'expected rate >= 0 Hz, got {params.rate}'
    try:
        topics = bag_topics(params.bag)
    except (FileNotFoundError, BagError) as err:
        return str(err)
    if params.topic not in topics:
        return f'topic {params.topic!r} not in {params.bag}; topics: {sorted(topics)}'
    if topics[params.topic] != POINTCLOUD2:
        return f'topic {params.topic!r} is {topics[params.topic]}, expected {POINTCLOUD2}'
    return verify_messages(params.bag, params.topic)


def verify_messages(bag: str, topic: str) -> str | None:
    """None if every message of ``topic`` reads and parses as a PointCloud2, else why not."""
    count = 0
    try:
        for count, msg in enumerate(read_messages(bag, topic), start=1):
            raw, _ = cloud.raw_cloud_from_cdr(msg.data)
            cloud.xyz_columns(raw)  # layout: fields, steps, data length
    except BagError as err:
        return f'{err} (after {count} good messages)'
    except ValueError as err:
        return (f'message {count} of {topic!r} in {bag} (recorded at {msg.timestamp_ns} ns) '
                f'is not a valid PointCloud2: {err}')
    if count == 0:
        return f'no message on {topic!r} in {bag}'
    return None


def replay_health(report: HealthReport, state: str, published: int,
                  error: Optional[str]) -> HealthReport:
    """The replay's /diagnostics status from its monitor's ``report`` (published clouds
    are its input): ERROR with ``error``, else OK with ``state``."""
    values = report.values + (('published', str(published)), ('state', state),
                              ('last error', error or 'none'))
    if error:
        return HealthReport(ERROR, f'cannot replay: {error}', values)
    return HealthReport(OK, state, values)


class CloudReplayNode(Node):
    """Publishes the recording on a polling timer (recorded or fixed timing)."""

    def __init__(self, **node_kwargs) -> None:
        super().__init__('cloud_replay_node', **node_kwargs)
        defaults = ReplayParams()
        for name, value in vars(defaults).items():
            # rate is dynamically typed so that -p rate:=5 (an integer) works too.
            self.declare_parameter(name, value, ParameterDescriptor(
                dynamic_typing=name == 'rate'))
        values = {n: self.get_parameter(n).value for n in vars(defaults)}
        self.error = None
        try:
            values['rate'] = float(values['rate'])
        except (TypeError, ValueError):
            self.error = f"expected a number for rate (Hz), got {values['rate']!r}"
            values['rate'] = 0.0
        self.params = ReplayParams(**values)
        self.error = self.error or check_bag(self.params)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.done = False
        self.published = 0
        self.health = HealthMonitor('cloud', float('inf'), stale_from='arrival')
        self.health.start(self.get_clock().now().nanoseconds)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(1.0, self.publish_diagnostics)
        if self.error:
            return
        qos = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.create_publisher(PointCloud2, self.params.topic, qos)
        self._messages: Iterator[BagMessage] | None = None
        self._next: BagMessage | None = None
        self._t0_wall = self._t0_bag = 0.0
        self._last_wall = -float('inf')
        self._finished_at: float | None = None
        self.create_timer(0.005, self._guarded_tick)
        self.get_logger().info(f'replaying {self.params.topic} from {self.params.bag} '
                               f'(rate {self.params.rate} Hz, loop {self.params.loop})')

    def state(self) -> str:
        if self.error:
            return 'failed'
        if getattr(self, '_finished_at', None) is not None:
            return f'finished after {self.published} clouds'
        if self.published == 0 and self.params.wait_for_subscribers:
            return 'waiting for a subscriber'
        return 'replaying'

    def publish_diagnostics(self) -> None:
        try:
            now = self.get_clock().now()
            status = replay_health(self.health.report(now.nanoseconds), self.state(),
                                   self.published, self.error)
            self.diagnostics_pub.publish(diagnostic_array_from_report(
                status, f'{self.get_name()}: {self.params.topic}', self.params.bag,
                now.to_msg()))
        except Exception as err:  # noqa: B902 - diagnostics must not end the process
            self.get_logger().error(f'/diagnostics failed: {err!r}')

    def _on_set_parameters(self, changes) -> SetParametersResult:
        names = [p.name for p in changes]
        return SetParametersResult(successful=False, reason=(
            f'refused: cloud_replay_node reads {names} once at start; restart it with the '
            'new values'))

    def _guarded_tick(self) -> None:
        try:
            self._tick()
        except Exception as err:  # noqa: B902 - no input may end the process uncleanly
            self.error = f'replay failed ({type(err).__name__}: {err})'

    def _advance(self) -> None:
        try:
            self._read_next()
        except (BagError, ValueError) as err:  # the file changed after the check
            self.error = str(err)
            self._next = None

    def _read_next(self) -> None:
        if self._messages is None:
            self._messages = read_messages(self.params.bag, self.params.topic)
        self._next = next(self._messages, None)
        if self._next is None and self.params.loop and self.published:
            self._messages = read_messages(self.params.bag, self.params.topic)
            self._next = next(self._messages, None)
            self._t0_wall = None  # recorded timing restarts with the loop

    def _due(self, now: float) -> bool:
        if self.params.rate > 0:
            return now - self._last_wall >= 1.0 / self.params.rate
        if self._t0_wall is None or self.published == 0:
            self._t0_wall, self._t0_bag = now, self._next.timestamp_ns * 1e-9
            return True
        return now - self._t0_wall >= self._next.timestamp_ns * 1e-9 - self._t0_bag

    def _tick(self) -> None:
        now = time.monotonic()
        if self.error:
            return
        if self.params.wait_for_subscribers and self.pub.get_subscription_count() == 0:
            return
        if self._finished_at is not None:
            self.done = now - self._finished_at > 1.0
            return
        if self._next is None:
            self._advance()
            if self.error:
                return
            if self._next is None:
                self._finished_at = now
                self.get_logger().info(f'replay finished after {self.published} messages')
                return
        if not self._due(now):
            return
        try:
            msg = deserialize_message(self._next.data, PointCloud2)
        except Exception as err:  # rclpy's RMWError on bytes that are not a PointCloud2
            self.error = f'message at {self._next.timestamp_ns} ns is not a PointCloud2: {err}'
            return
        if self.params.restamp:
            msg.header.stamp = self.get_clock().now().to_msg()
        self.pub.publish(msg)
        self.published += 1
        self.health.input(int(msg.header.stamp.sec) * 10**9 + int(msg.header.stamp.nanosec),
                          self.get_clock().now().nanoseconds)
        self._last_wall = now
        self._next = None


def replay(executor, node: CloudReplayNode) -> int:
    """Spin until the bag is replayed (status 0) or cannot be (status 1, said once)."""
    status = 0
    try:
        if node.error:
            node.get_logger().error(f'cannot replay: {node.error}')
            status = 1
        while status == 0 and rclpy.ok(context=node.context) and not node.done:
            executor.spin_once(timeout_sec=0.1)
            if node.error:
                node.get_logger().error(f'cannot replay: {node.error}')
                status = 1
        if status:
            node.publish_diagnostics()  # the ERROR, once, for whoever listens already
    except Exception as err:  # noqa: B902 - one line, never a traceback
        print(f'cloud_replay_node: cannot replay: {type(err).__name__}: {err}',
              file=sys.stderr)
        status = 1
    return status


def main(args: list[str] | None = None) -> int:
    # Its timers share the node's default (mutually exclusive) group: ticks and
    # diagnostics still run one at a time, in order.
    return run_node(CloudReplayNode, args, name='cloud_replay_node', spin=replay)


if __name__ == '__main__':
    sys.exit(main())
