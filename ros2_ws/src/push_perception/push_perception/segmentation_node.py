"""segmentation_node: ``/camera/points`` (PointCloud2) -> ``/perception/objects``.

Subscribes the sensor cloud (reliable, keep last 1: :data:`CLOUD_QOS`, chosen by
measurement, see the package README) as serialized bytes (a raw subscription:
:func:`push_perception.cloud.raw_cloud_from_cdr` views the points in the received
buffer, where rclpy's deserialization would copy a 25 MB frame twice), runs
:func:`push_perception.pipeline.segment_cloud`, publishes a SegmentedScene in
``bin_frame`` stamped with the cloud's stamp, RViz markers on ``/perception/markers``
and its state on ``/diagnostics`` (about 1 Hz).

Before ``rclpy.init``, :func:`apply_transport_defaults` points Fast DDS at the
package's large-cloud profile unless the user chose a profile.

Bad input never stops the node, and a frame that does not show the bin is never
published as an empty bin. A skipped frame publishes nothing on ``/perception/objects``
and a ``FrameRejection`` (its header, cause, reason) on ``/perception/rejected``; each
cause is logged once until it changes, and at most once per ``warn_period`` however
causes alternate. Causes: more than ``max_points`` points, a frame_id other than
``sensor_frame``, a malformed cloud (missing x/y/z, non-float32 x/y/z, point_step
or row_step too small, data length not ``row_step * height``), an empty cloud, no
valid point, implausible coordinates or a wrong ``is_bigendian``, a cloud in
millimetres, an organised cloud whose pixels are not a depth image (noise), points
seen through the bin floor, and, when no object is found, no evidence of an empty
floor (:func:`push_perception.sanity.empty_bin_problem`: fewer than
``min_floor_points`` floor points, the floor seen over less than
``min_floor_coverage`` of the bin, too few points on it, or too far from its plane;
:func:`push_perception.sanity.floor_hole`: in an organised cloud, a patch of invalid
pixels enclosed by the floor and ``min_floor_hole`` wide;
:func:`push_perception.sanity.raised_patch`: a patch of the floor that wide standing
more than ``min_thin_height`` above it, an object thinner than ``floor_margin``).
An *empty scene* is published only for a valid cloud that shows the empty bin floor.
"""

from dataclasses import dataclass, fields, replace
import math
import os
import sys
import time
from typing import Any, Sequence

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from push_core.constants import DEFAULT_BIN_FRAME, DEFAULT_SENSOR_FRAME
from push_core.health import CauseLatch, HealthMonitor
from push_core.scene_check import cloud_stamp_problem
from push_interfaces.msg import FrameRejection, SegmentedScene
from push_perception import cloud, conversions, sanity
from push_perception.objects import SegmentedObject
from push_perception.pipeline import segment_cloud, SegmentationConfig
from push_ros.conversions import diagnostic_array_from_report, stamp_ns_from_msg
from push_ros.node_runner import run_node
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

CONFIG_PARAMS = ('bin_size', 'sensor_to_bin', 'voxel_size', 'cluster_tolerance',
                 'min_cluster_size', 'max_cluster_size', 'floor_margin', 'wall_margin',
                 'refit_floor', 'floor_band', 'max_points', 'segmentation_method',
                 'depth_jump', 'crease_angle')
NODE_PARAMS = ('bin_frame', 'sensor_frame', 'publish_markers', 'min_floor_points',
               'stale_after', 'min_floor_coverage', 'min_floor_hole', 'min_thin_height',
               'warn_period')

#: The cloud subscription: reliable (a reliable publisher such as the PhoXi driver
#: repairs a lost fragment instead of losing the whole sample), keep last 1 (never
#: queue old frames behind a slow callback), volatile. Decided by
#: benchmarks/bench_cloud_transport.py (package README, "Transport").
CLOUD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)

#: Accepted range of every numeric parameter, inclusive (docs: package README).
RANGES = {
    'voxel_size': (0.0, 0.05),  # and 0 (off) or at least MIN_VOXEL_SIZE
    'cluster_tolerance': (0.001, 0.1),
    'min_cluster_size': (1, 10_000_000),
    'max_cluster_size': (1, 100_000_000),
    'floor_margin': (0.0, 0.05),
    'wall_margin': (0.0, 0.1),
    'floor_band': (0.001, 0.1),
    'max_points': (1, 20_000_000),
    'depth_jump': (0.001, 0.2),
    'crease_angle': (0.0, 1.5),
    'min_floor_points': (1, 10_000_000),
    'stale_after': (0.1, 3600.0),
    'min_floor_coverage': (0.05, 1.0),
    'min_floor_hole': (0.0, 0.1),
    'min_thin_height': (0.0, 0.05),
    'warn_period': (0.0, 3600.0),
}
MIN_VOXEL_SIZE = 0.0005
#: cluster_tolerance at most this many voxel sizes (bounds the clustering's neighbour box).
MAX_TOLERANCE_VOXELS = 10.0
BIN_SIZE_RANGE = (0.01, 5.0)
MAX_SENSOR_DISTANCE = 10.0


def large_clouds_profile() -> str:
    """Path of the installed Fast DDS profile config/fastdds_large_clouds.xml."""
    from ament_index_python.packages import get_package_share_directory
    return os.path.join(get_package_share_directory('push_perception'), 'config',
                        'fastdds_large_clouds.xml')


def apply_transport_defaults(environ: dict | None = None) -> str | None:
    """Use the large-cloud Fast DDS profile in this process unless one is chosen.

    Sets ``FASTRTPS_DEFAULT_PROFILES_FILE`` (read by Fast DDS 2.x when rclpy creates
    the participant, so call this before ``rclpy.init``) when the RMW is Fast DDS and
    neither it nor ``FASTDDS_DEFAULT_PROFILES_FILE`` is set. The profile enlarges the
    shared-memory port queue of this process, the receiving side of a full frame; the
    publisher needs nothing. Returns the path set, or None.
    """
    env = os.environ if environ is None else environ
    if env.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp') not in ('rmw_fastrtps_cpp', ''):
        return None
    if env.get('FASTRTPS_DEFAULT_PROFILES_FILE') or env.get('FASTDDS_DEFAULT_PROFILES_FILE'):
        return None
    try:
        path = large_clouds_profile()
    except Exception:  # not installed (a source checkout): keep Fast DDS defaults
        return None
    if not os.path.isfile(path):
        return None
    env['FASTRTPS_DEFAULT_PROFILES_FILE'] = path
    return path


_EMPTY = sanity.EmptyRule()


@dataclass(frozen=True)
class SegmentationNodeParams:
    """The node's parameters, read once (and on every accepted change)."""

    bin_frame: str = DEFAULT_BIN_FRAME
    sensor_frame: str = DEFAULT_SENSOR_FRAME  # '' accepts a cloud in any frame
    publish_markers: bool = True
    # What an empty scene needs (sanity.EmptyRule's defaults, which the studies read):
    min_floor_points: int = _EMPTY.min_floor_points  # this many bin-floor points
    stale_after: float = 5.0  # s without a cloud: /diagnostics STALE
    min_floor_coverage: float = _EMPTY.min_floor_coverage  # the floor seen over this share
    min_floor_hole: float = _EMPTY.min_floor_hole  # m: no enclosed unseen patch this wide (0 off)
    min_thin_height: float = _EMPTY.min_thin_height  # m: nor floor that wide this high (0 off)
    warn_period: float = 10.0  # s: a skip cause is logged at most once per this period
    config: SegmentationConfig = SegmentationConfig()


@dataclass(frozen=True)
class Outcome:
    """What one cloud gave: a scene to publish (or None = skip) and a warning.

    ``cause`` names why a frame was skipped (one warning per cause, see
    :class:`push_core.health.CauseLatch`); None when a scene is published.
    """

    scene: SegmentedScene | None
    objects: list[SegmentedObject]
    warning: str | None
    cause: str | None = None


@dataclass(frozen=True)
class CloudView:
    """A PointCloud2's attributes over a serialized buffer (what process_cloud reads)."""

    header: Header
    fields: Sequence[cloud.Field]
    data: Any
    width: int
    height: int
    point_step: int
    row_step: int
    is_bigendian: bool
    is_dense: bool


def cloud_from_serialized(data: bytes) -> CloudView | PointCloud2:
    """A serialized PointCloud2 as a zero-copy :class:`CloudView`.

    An encoding :func:`push_perception.cloud.raw_cloud_from_cdr` does not parse
    goes through rclpy's deserialization instead (same content, slower).

    Raises
    ------
    ValueError
        Neither can parse ``data`` (truncated or not a PointCloud2).
    """
    try:
        raw, head = cloud.raw_cloud_from_cdr(data)
    except ValueError as err:
        try:
            return deserialize_message(data, PointCloud2)
        except Exception:  # rclpy's RMWError and friends
            raise ValueError(f'malformed serialized PointCloud2: {err}') from None
    header = Header(frame_id=head.frame_id, stamp=Time(sec=head.sec, nanosec=head.nanosec))
    return CloudView(header, raw.fields, raw.data, raw.width, raw.height, raw.point_step,
                     raw.row_step, raw.is_bigendian, raw.is_dense)


def _skip(cause: str, message: str) -> Outcome:
    return Outcome(None, [], f'{message}; frame skipped', cause)


def process_cloud(msg: PointCloud2 | CloudView, params: SegmentationNodeParams) -> Outcome:
    """The node's callback logic, without a node: one cloud in, one outcome out."""
    cfg = params.config
    n = int(msg.width) * int(msg.height)
    frame = msg.header.frame_id
    if n > cfg.max_points:
        return _skip('max_points', f'cloud of {n} points exceeds max_points = '
                     f'{cfg.max_points}')
    if params.sensor_frame and frame != params.sensor_frame:
        return _skip(f'frame:{frame}', f'cloud in unknown frame {frame!r}, expected '
                     f'sensor_frame {params.sensor_frame!r} (set sensor_frame to the '
                     "camera driver's frame_id, or '' to accept any frame)")
    if n == 0:
        return _skip('empty', 'empty cloud (width x height = 0)')
    try:
        columns = cloud.xyz_columns(msg)  # zero-copy views; validates the layout
    except ValueError as err:
        return _skip('malformed', f'malformed cloud: {err}')
    # Sample checks first (well under a millisecond): a garbage frame is rejected before
    # the segmentation runs, so it costs less than a valid one.
    sample = sanity.sample_points(columns)
    problem = sanity.scale_problem(sample, cfg.sensor_to_bin, msg.is_bigendian)
    if problem is not None:
        return _skip(*problem)
    sample_bin = sanity.bin_frame_sample(sample, cfg.sensor_to_bin)
    if sample_bin.shape[0] == 0:
        what = (f'{n} points' if n <= sample.shape[0]
                else f'{sample.shape[0]} sampled of {n} points')
        return _skip('no_valid', f'no valid point in the cloud ({what}, all NaN or '
                     '(0, 0, 0))')
    problem = (sanity.coherence_problem(columns)
               or sanity.geometry_problem(sample_bin, cfg.bin_size, cfg.floor_band,
                                          cfg.wall_margin))
    if problem is not None:
        return _skip(*problem)
    objects = segment_cloud(columns, cfg)
    if objects:
        return Outcome(conversions.scene_msg_from_objects(objects, params.bin_frame,
                                                          msg.header.stamp), objects, None)
    # An empty scene says "the bin is clear": only on evidence of the empty floor.
    problem, evidence = sanity.empty_scene_problem(
        columns, cfg.sensor_to_bin, cfg.bin_size, cfg.floor_band, cfg.wall_margin,
        cfg.refit_floor, sanity.EmptyRule(params.min_floor_points, params.min_floor_coverage,
                                          params.min_floor_hole, params.min_thin_height),
        sample_bin)
    if problem is not None:
        cause, message = problem
        return _skip(cause, f'{message}; no scene published, an empty scene would claim '
                     'the bin is clear')
    scene = conversions.scene_msg_from_objects([], params.bin_frame, msg.header.stamp)
    return Outcome(scene, [], f'no object found in the bin ({evidence.points} floor points, '
                   f'{100 * evidence.coverage:.0f} % of the floor seen, '
                   f'{1e3 * evidence.rms:.1f} mm RMS from its plane); empty scene published')


def _coerce(name: str, value, default):
    """Value of a parameter as the type of its default (YAML and -p give 1 for 1.0)."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ValueError(f'expected a bool for {name}, got {value!r}')
        return value
    if isinstance(default, str):
        return str(value)
    if isinstance(default, tuple):
        return tuple(float(v) for v in value)
    if isinstance(default, int):
        if isinstance(value, bool) or float(value) != int(value):
            raise ValueError(f'expected an integer for {name}, got {value!r}')
        return int(value)
    if isinstance(value, bool):
        raise ValueError(f'expected a number for {name}, got {value!r}')
    return float(value)


def check_params(params: SegmentationNodeParams) -> None:
    """Raise ValueError naming the first parameter outside its documented range."""
    cfg = params.config
    for name, (lo, hi) in RANGES.items():
        value = getattr(params, name) if name in NODE_PARAMS else getattr(cfg, name)
        if not lo <= value <= hi:  # False for NaN
            raise ValueError(f'expected {name} in [{lo:g}, {hi:g}], got {value!r}')
    if 0 < cfg.voxel_size < MIN_VOXEL_SIZE:
        raise ValueError(f'expected voxel_size 0 (off) or >= {MIN_VOXEL_SIZE:g} m, got '
                         f'{cfg.voxel_size!r}')
    if cfg.voxel_size > 0 and cfg.cluster_tolerance > MAX_TOLERANCE_VOXELS * cfg.voxel_size:
        raise ValueError(f'expected cluster_tolerance <= {MAX_TOLERANCE_VOXELS:g} * voxel_size'
                         f' = {MAX_TOLERANCE_VOXELS * cfg.voxel_size:g} m, got '
                         f'{cfg.cluster_tolerance!r} (set both in one call to change both)')
    if cfg.max_cluster_size < cfg.min_cluster_size:
        raise ValueError(f'expected max_cluster_size >= min_cluster_size = '
                         f'{cfg.min_cluster_size}, got {cfg.max_cluster_size}')
    lo, hi = BIN_SIZE_RANGE
    if not all(lo <= v <= hi for v in cfg.bin_size):
        raise ValueError(f'expected every bin_size entry in [{lo:g}, {hi:g}] m, got '
                         f'{list(cfg.bin_size)}')
    if not math.dist(cfg.sensor_to_bin[:3], (0, 0, 0)) <= MAX_SENSOR_DISTANCE:
        raise ValueError(f'expected the sensor_to_bin translation within '
                         f'{MAX_SENSOR_DISTANCE:g} m of the bin, got {list(cfg.sensor_to_bin)}')


def params_from_values(values: dict, base: SegmentationNodeParams) -> SegmentationNodeParams:
    """New params from a name -> value dict; ValueError if the result is invalid.

    Numbers are coerced to the type of the default (an integer-valued YAML list for
    ``sensor_to_bin`` or ``-p voxel_size:=0`` are accepted); the result is checked
    against :data:`RANGES` (:func:`check_params`).
    """
    node_fields = {f.name for f in fields(SegmentationNodeParams)} - {'config'}
    unknown = set(values) - node_fields - set(CONFIG_PARAMS)
    if unknown:
        raise ValueError(f'expected parameters of segmentation_node, got {sorted(unknown)}')
    try:
        cfg_values = {k: _coerce(k, v, getattr(base.config, k))
                      for k, v in values.items() if k in CONFIG_PARAMS}
        node_values = {k: _coerce(k, v, getattr(base, k))
                       for k, v in values.items() if k in node_fields}
        new = replace(base, config=replace(base.config, **cfg_values), **node_values)
    except (TypeError, OverflowError) as err:
        raise ValueError(f'expected parameter values of the documented types: {err}') from err
    check_params(new)
    return new


class SegmentationNode(Node):
    """Thin shell around :func:`process_cloud`."""

    def __init__(self, **node_kwargs) -> None:
        super().__init__('segmentation_node', **node_kwargs)
        defaults = SegmentationNodeParams()
        # Dynamic typing: a YAML [0, 0, 1, 0, 0, 0, 1] or -p voxel_size:=0 is an
        # integer to rclpy; params_from_values coerces and validates instead.
        loose = ParameterDescriptor(dynamic_typing=True)
        for name in ('bin_frame', 'sensor_frame', 'publish_markers'):
            self.declare_parameter(name, getattr(defaults, name))
        for name in NODE_PARAMS[3:]:
            self.declare_parameter(name, getattr(defaults, name), loose)
        for name in CONFIG_PARAMS:
            value = getattr(defaults.config, name)
            self.declare_parameter(name, list(value) if isinstance(value, tuple) else value,
                                   loose)
        self.params = params_from_values(
            {n: self.get_parameter(n).value for n in NODE_PARAMS + CONFIG_PARAMS}, defaults)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.latch = CauseLatch(hold=self.params.warn_period)
        self.health = HealthMonitor('input', self.params.stale_after, recent=None,
                                    window=10.0, error_after=5, stale_from='arrival')
        self.health.start(self.get_clock().now().nanoseconds)
        self.scene_pub = self.create_publisher(SegmentedScene, '/perception/objects', 10)
        self.marker_pub = self.create_publisher(MarkerArray, '/perception/markers', 10)
        self.rejected_pub = self.create_publisher(FrameRejection, '/perception/rejected', 10)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        sub = self.create_subscription(PointCloud2, '/camera/points', self.on_cloud,
                                       CLOUD_QOS, raw=True)
        self.create_timer(1.0, self.publish_diagnostics)
        profile = os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE') or os.environ.get(
            'FASTDDS_DEFAULT_PROFILES_FILE') or 'none'
        self.get_logger().info(
            f'segmenting {sub.topic_name} (reliable, keep last 1; Fast DDS profile '
            f'{profile}) from frame {self.params.sensor_frame or "<any>"!r} into '
            f'{self.params.bin_frame!r}: {self.params.config}')

    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        try:
            new = params_from_values({p.name: p.value for p in changes}, self.params)
        except Exception as err:  # any refusal is a reason, never a crash
            reason = f'refused: {err}'
            self.get_logger().warning(f'parameter change {[p.name for p in changes]} {reason}')
            self.health.last_refusal = reason
            return SetParametersResult(successful=False, reason=reason)
        self.params = new  # all-or-nothing: validated as a whole before it is used
        self.health.stale_after = new.stale_after
        self.latch.hold = new.warn_period
        return SetParametersResult(successful=True)

    def on_cloud(self, msg: PointCloud2 | bytes) -> None:
        start = time.perf_counter()
        now_ns = self.get_clock().now().nanoseconds
        self.health.input(0, now_ns)
        try:
            if isinstance(msg, bytes):  # the raw subscription
                msg = cloud_from_serialized(msg)
            self.health.last_stamp_ns = stamp_ns_from_msg(msg.header.stamp)
            problem = cloud_stamp_problem(self.health.last_stamp_ns, now_ns)
            outcome = _skip('stamp', problem) if problem else process_cloud(msg, self.params)
        except ValueError as err:  # a core check this shell did not anticipate
            outcome = _skip('rejected', f'cloud rejected: {err}')
        except Exception as err:  # noqa: B902 - no input may end the process
            outcome = _skip(f'error:{type(err).__name__}',
                            f'cloud processing failed ({type(err).__name__}: {err})')
        seconds = time.perf_counter() - start
        if outcome.scene is None:
            self.health.processed(seconds, now_ns, outcome.warning)
            self._publish_rejection(msg, outcome)
            if self.latch.report(outcome.cause, now_ns):
                skipped = self.latch.take_suppressed()
                unsaid = f'; {skipped} skipped frames unsaid before it' if skipped else ''
                self.get_logger().warning(
                    f'{outcome.warning} (said once until the cause changes, each cause at '
                    f'most once per {self.params.warn_period:g} s{unsaid})')
            return
        if self.latch.clear():
            self.get_logger().info('clouds are segmented again')
        try:
            self.scene_pub.publish(outcome.scene)
            if self.params.publish_markers:
                self.marker_pub.publish(conversions.marker_array_from_objects(
                    outcome.objects, self.params.bin_frame, msg.header.stamp))
        except Exception as err:  # noqa: B902
            self.get_logger().error(f'publishing the scene failed: {err}')
        seconds = time.perf_counter() - start
        self.health.processed(seconds, now_ns)
        if outcome.warning:
            self.get_logger().info(outcome.warning)
        self.get_logger().debug(f'{msg.width * msg.height} points -> '
                                f'{len(outcome.objects)} objects published in '
                                f'{1e3 * seconds:.1f} ms')

    def _publish_rejection(self, msg, outcome: Outcome) -> None:
        """Say on /perception/rejected which cloud was skipped and why."""
        try:
            header = msg.header if isinstance(getattr(msg, 'header', None), Header) \
                else Header()
            self.rejected_pub.publish(FrameRejection(header=header, cause=outcome.cause or '',
                                                     message=outcome.warning or ''))
        except Exception as err:  # noqa: B902 - a report must not end the process
            self.get_logger().error(f'publishing the rejection failed: {err}')

    def publish_diagnostics(self) -> None:
        status = self.health.report(self.get_clock().now().nanoseconds)
        self.diag_pub.publish(diagnostic_array_from_report(
            status, f'{self.get_name()}: /camera/points', self.params.sensor_frame,
            self.get_clock().now().to_msg()))


def main(args: list[str] | None = None) -> int:
    # apply_transport_defaults before rclpy.init: Fast DDS reads it for the participant.
    return run_node(SegmentationNode, args, name='segmentation_node',
                    before_init=apply_transport_defaults)


if __name__ == '__main__':
    sys.exit(main())
