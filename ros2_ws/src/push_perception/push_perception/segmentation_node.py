"""segmentation_node: ``/camera/points`` (PointCloud2) -> ``/perception/objects``.

Subscribes the sensor cloud with sensor-data QoS as serialized bytes (a raw
subscription: :func:`push_perception.cloud.raw_cloud_from_cdr` views the points in
the received buffer, where rclpy's deserialization would copy a 25 MB frame twice
into an ``array.array``), runs
:func:`push_perception.pipeline.segment_cloud`, publishes a SegmentedScene in
``bin_frame`` stamped with the cloud's stamp, and RViz markers on
``/perception/markers``.

Bad input never stops the node. Each bad frame logs one warning naming the
problem and then:

- *skipped* (nothing published: the sensor did not observe the bin, so an empty
  scene would wrongly claim the bin is empty): more than ``max_points`` points,
  a frame_id other than ``sensor_frame``, a malformed cloud (missing x/y/z,
  non-float32 x/y/z such as float64, point_step or row_step too small, data
  length not ``row_step * height``), an empty cloud, a cloud with no valid point;
- *empty scene published*: a valid cloud in which no object is found (the bin
  is empty, or everything is floor and walls).
"""

from dataclasses import dataclass, fields, replace
import time
from typing import Any, Sequence

from builtin_interfaces.msg import Time
import numpy as np
from push_interfaces.msg import SegmentedScene
from push_perception import cloud, conversions
from push_perception.objects import SegmentedObject
from push_perception.pipeline import segment_cloud, SegmentationConfig
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

CONFIG_PARAMS = ('bin_size', 'sensor_to_bin', 'voxel_size', 'cluster_tolerance',
                 'min_cluster_size', 'max_cluster_size', 'floor_margin', 'wall_margin',
                 'refit_floor', 'floor_band', 'max_points')


@dataclass(frozen=True)
class SegmentationNodeParams:
    """The node's parameters, read once (and on every accepted change)."""

    bin_frame: str = 'bin'
    sensor_frame: str = 'phoxi_camera_sensor'  # the PhoXi driver's; '' accepts any frame
    publish_markers: bool = True
    config: SegmentationConfig = SegmentationConfig()


@dataclass(frozen=True)
class Outcome:
    """What one cloud gave: a scene to publish (or None = skip) and a warning."""

    scene: SegmentedScene | None
    objects: list[SegmentedObject]
    warning: str | None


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
        except RuntimeError:  # rclpy's RMWError
            raise ValueError(f'malformed serialized PointCloud2: {err}') from None
    header = Header(frame_id=head.frame_id, stamp=Time(sec=head.sec, nanosec=head.nanosec))
    return CloudView(header, raw.fields, raw.data, raw.width, raw.height, raw.point_step,
                     raw.row_step, raw.is_bigendian, raw.is_dense)


def process_cloud(msg: PointCloud2 | CloudView, params: SegmentationNodeParams) -> Outcome:
    """The node's callback logic, without a node: one cloud in, one outcome out."""
    cfg = params.config
    n = int(msg.width) * int(msg.height)
    frame = msg.header.frame_id
    if n > cfg.max_points:
        return Outcome(None, [], f'cloud of {n} points exceeds max_points = '
                       f'{cfg.max_points}; frame skipped')
    if params.sensor_frame and frame != params.sensor_frame:
        return Outcome(None, [], f'cloud in unknown frame {frame!r}, expected '
                       f'sensor_frame {params.sensor_frame!r}; frame skipped')
    if n == 0:
        return Outcome(None, [], 'empty cloud (width x height = 0); frame skipped')
    try:
        columns = cloud.xyz_columns(msg)  # zero-copy views; validates the layout
    except ValueError as err:
        return Outcome(None, [], f'malformed cloud: {err}; frame skipped')
    objects = segment_cloud(columns, cfg)
    if not objects and not cloud.valid_mask(np.stack(columns, axis=-1)).any():
        return Outcome(None, [], f'no valid point in the cloud ({n} points, all NaN or '
                       '(0, 0, 0)); frame skipped')
    scene = conversions.scene_msg_from_objects(objects, params.bin_frame, msg.header.stamp)
    warning = None if objects else ('no object found in the bin (only floor and walls); '
                                    'empty scene published')
    return Outcome(scene, objects, warning)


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


def params_from_values(values: dict, base: SegmentationNodeParams) -> SegmentationNodeParams:
    """New params from a name -> value dict; ValueError if the result is invalid.

    Numbers are coerced to the type of the default (an integer-valued YAML list for
    ``sensor_to_bin`` or ``-p voxel_size:=0`` are accepted).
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
    except TypeError as err:
        raise ValueError(f'expected parameter values of the documented types: {err}') from err
    return replace(base, config=replace(base.config, **cfg_values), **node_values)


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
        for name in CONFIG_PARAMS:
            value = getattr(defaults.config, name)
            self.declare_parameter(name, list(value) if isinstance(value, tuple) else value,
                                   loose)
        names = ('bin_frame', 'sensor_frame', 'publish_markers') + CONFIG_PARAMS
        self.params = params_from_values(
            {n: self.get_parameter(n).value for n in names}, defaults)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.scene_pub = self.create_publisher(SegmentedScene, '/perception/objects', 10)
        self.marker_pub = self.create_publisher(MarkerArray, '/perception/markers', 10)
        sub = self.create_subscription(PointCloud2, '/camera/points', self.on_cloud,
                                       qos_profile_sensor_data, raw=True)
        self.get_logger().info(f'segmenting {sub.topic_name} into {self.params.bin_frame!r}: '
                               f'{self.params.config}')

    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        try:
            new = params_from_values({p.name: p.value for p in changes}, self.params)
        except (ValueError, TypeError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        self.params = new  # all-or-nothing: validated as a whole before it is used
        return SetParametersResult(successful=True)

    def on_cloud(self, msg: PointCloud2 | bytes) -> None:
        start = time.perf_counter()
        try:
            if isinstance(msg, bytes):  # the raw subscription
                msg = cloud_from_serialized(msg)
            outcome = process_cloud(msg, self.params)
        except ValueError as err:  # a core check this shell did not anticipate
            outcome = Outcome(None, [], f'cloud rejected: {err}; frame skipped')
        if outcome.warning:
            self.get_logger().warning(outcome.warning)
        if outcome.scene is None:
            return
        self.scene_pub.publish(outcome.scene)
        self.get_logger().debug(f'{msg.width * msg.height} points -> '
                                f'{len(outcome.objects)} objects published in '
                                f'{1e3 * (time.perf_counter() - start):.1f} ms')
        if self.params.publish_markers:
            self.marker_pub.publish(conversions.marker_array_from_objects(
                outcome.objects, self.params.bin_frame, msg.header.stamp))


def main(args: list[str] | None = None) -> None:
    rclpy.init(args=args)
    node = None
    try:
        node = SegmentationNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
