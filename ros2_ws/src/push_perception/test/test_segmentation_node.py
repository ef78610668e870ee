"""segmentation_node callback logic on directly built messages (no graph)."""

import json
import os
import pathlib

from builtin_interfaces.msg import Time
import numpy as np
from push_core.frames import matrix_from_pose, transform_points
from push_perception import conversions
from push_perception.bag import read_messages
from push_perception.segmentation_node import (cloud_from_serialized, CloudView, CONFIG_PARAMS,
                                               params_from_values, process_cloud,
                                               SegmentationNodeParams)
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2, PointField

DATA = pathlib.Path(__file__).resolve().parents[4] / 'tests' / 'data'
PARAMS = SegmentationNodeParams()
CELL = (0.0, 0.0, 0.8, 1.0, 0.0, 0.0, 0.0)


def _recorded(name='separated_3', index=0):
    msgs = list(read_messages(DATA / name, '/camera/points'))
    truth = json.loads((DATA / f'{name}.json').read_text())
    msg = deserialize_message(msgs[index].data, PointCloud2)
    # The committed recordings keep the frame they were made in ('phoxi_camera'); here
    # they stand for clouds of today's driver, in the default sensor frame.
    msg.header.frame_id = PARAMS.sensor_frame
    return msg, truth['frames'][index]


def _cloud(points_bin, frame='phoxi_camera_sensor'):
    pts = transform_points(matrix_from_pose(CELL),  # self-inverse
                           np.asarray(points_bin, dtype=np.float64))
    return conversions.cloud_msg_from_points(pts, frame, Time(sec=5))


def test_recorded_frame_gives_ground_truth():
    msg, frame = _recorded()
    out = process_cloud(msg, PARAMS)
    assert out.warning is None
    assert out.scene.header.frame_id == 'bin' and out.scene.header.stamp == msg.header.stamp
    assert len(out.scene.objects) == len(frame['objects'])
    for obj in frame['objects']:
        d = [np.linalg.norm(np.subtract([o.centroid.x, o.centroid.y, o.centroid.z],
                                        obj['centroid'])) for o in out.scene.objects]
        assert min(d) < 0.005


def _assert_skipped(msg, match):
    out = process_cloud(msg, PARAMS)
    assert out.scene is None
    assert out.warning is not None and match in out.warning, out.warning
    assert out.warning.endswith('frame skipped')


def test_empty_cloud():
    _assert_skipped(conversions.cloud_msg_from_points(np.zeros((0, 3)), 'phoxi_camera_sensor'),
                    'empty cloud')


def test_all_invalid():
    pts = np.full((100, 3), np.nan)
    pts[50:] = 0.0
    _assert_skipped(conversions.cloud_msg_from_points(pts, 'phoxi_camera_sensor'),
                    'no valid point in the cloud (100 points')


def test_missing_field():
    msg, _ = _recorded()
    msg.fields = [f for f in msg.fields if f.name != 'y']
    _assert_skipped(msg, 'malformed cloud: expected fields x, y, z')


def test_float64_fields():
    pts = np.random.default_rng(0).normal(size=(10, 3))
    msg = conversions.cloud_msg_from_points(pts, 'phoxi_camera_sensor')
    msg.fields = [PointField(name=n, offset=8 * i, datatype=PointField.FLOAT64, count=1)
                  for i, n in enumerate('xyz')]
    msg.point_step, msg.row_step = 24, 240
    msg.data = pts.tobytes()
    _assert_skipped(msg, "malformed cloud: expected FLOAT32 (datatype 7) for field 'x', "
                         'got FLOAT64')


def test_wrong_point_step():
    msg, _ = _recorded('touching_pair')
    msg.point_step = 8
    _assert_skipped(msg, "malformed cloud: expected field 'z' (offset 8, 4 bytes) inside "
                         'point_step 8')
    msg.point_step = 20  # larger than row_step / width
    _assert_skipped(msg, 'malformed cloud: expected row_step >= width * point_step')


def test_truncated_data():
    msg, _ = _recorded()
    msg.data = bytes(msg.data)[:-1]
    _assert_skipped(msg, 'malformed cloud: expected len(data) == row_step * height')


def test_unknown_frame_and_any_frame():
    msg, _ = _recorded()
    msg.header.frame_id = 'kinect'
    _assert_skipped(msg, "cloud in unknown frame 'kinect', expected sensor_frame "
                         "'phoxi_camera_sensor'")
    anyframe = params_from_values({'sensor_frame': ''}, PARAMS)
    assert process_cloud(msg, anyframe).scene is not None


def test_five_million_points_skipped_before_parsing():
    msg = PointCloud2()
    msg.header.frame_id = 'phoxi_camera_sensor'
    msg.height, msg.width = 2000, 2500  # data never looked at
    _assert_skipped(msg, 'cloud of 5000000 points exceeds max_points = 4000000')


def test_bin_with_no_objects_publishes_empty_scene():
    rng = np.random.default_rng(1)
    floor = np.column_stack([rng.uniform(-0.2, 0.2, (5000, 2)) * [1, 0.75],
                             rng.normal(0, 3e-4, 5000)])
    out = process_cloud(_cloud(floor), PARAMS)
    assert out.scene is not None and out.scene.objects == []
    assert out.scene.header.stamp.sec == 5 and out.scene.header.frame_id == 'bin'
    assert out.warning.startswith('no object found in the bin')


def test_one_object_in_a_corner():
    rng = np.random.default_rng(2)
    top = np.column_stack([rng.uniform(0.16, 0.19, 400), rng.uniform(0.11, 0.14, 400),
                           np.full(400, 0.02)])
    out = process_cloud(_cloud(top), PARAMS)
    assert len(out.scene.objects) == 1
    assert out.scene.objects[0].num_points == 400


def test_params_from_values_validates():
    p = params_from_values({'bin_frame': 'tray', 'voxel_size': 0.005,
                            'sensor_to_bin': [0, 0, 1, 0, 0, 0, 1]}, PARAMS)
    assert p.bin_frame == 'tray' and p.config.voxel_size == 0.005
    assert p.config.sensor_to_bin == (0, 0, 1, 0, 0, 0, 1)
    with pytest.raises(ValueError, match='expected a valid cluster_tolerance'):
        params_from_values({'cluster_tolerance': -1.0}, PARAMS)


class _Recorder:
    def __init__(self):
        self.messages = []

    def publish(self, msg):
        self.messages.append(msg)


def test_node_survives_bad_cloud_and_serves_the_next():
    """The real node object: a bad cloud publishes nothing, the next good one a scene."""
    import rclpy
    from push_perception.segmentation_node import SegmentationNode
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=150 + os.getpid() % 50)
    try:
        node = SegmentationNode(context=context)
        node.scene_pub, node.marker_pub = _Recorder(), _Recorder()
        good, _ = _recorded()
        bad, _ = _recorded()
        bad.data = bytes(bad.data)[:100]
        node.on_cloud(bad)
        node.on_cloud(serialize_message(good)[:300])  # what the raw subscription gives
        assert node.scene_pub.messages == [] and node.marker_pub.messages == []
        node.on_cloud(good)
        node.on_cloud(serialize_message(good))
        assert len(node.scene_pub.messages) == 2
        assert len(node.scene_pub.messages[0].objects) == 3
        assert node.scene_pub.messages[1] == node.scene_pub.messages[0]
        assert len(node.marker_pub.messages) == 2
        # A runtime parameter change is validated as a whole.
        from rclpy.parameter import Parameter
        res = node.set_parameters([Parameter('voxel_size', value=-1.0)])
        assert not res[0].successful and 'voxel_size' in res[0].reason
        res = node.set_parameters([Parameter('bin_frame', value='tray')])
        assert res[0].successful and node.params.bin_frame == 'tray'
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_serialized_cloud_gives_the_same_scene_as_the_message():
    """The raw subscription's path: CDR bytes -> zero-copy view -> the same outcome."""
    msg, _ = _recorded()
    msg.header.stamp = Time(sec=12, nanosec=345)
    view = cloud_from_serialized(serialize_message(msg))
    assert isinstance(view, CloudView) and view.header == msg.header
    a, b = process_cloud(msg, PARAMS), process_cloud(view, PARAMS)
    assert a.warning is None and b.scene == a.scene
    # Bad input through the same path: the same warnings.
    bad = conversions.cloud_msg_from_points(np.full((10, 3), np.nan), 'phoxi_camera_sensor')
    assert (process_cloud(cloud_from_serialized(serialize_message(bad)), PARAMS).warning
            == process_cloud(bad, PARAMS).warning)
    # An encoding our parser does not read goes through rclpy; garbage is a ValueError.
    data = bytearray(serialize_message(msg))
    with pytest.raises(ValueError, match='malformed serialized PointCloud2'):
        cloud_from_serialized(bytes(data[:200]))
    data[1] = 7  # an encapsulation id we do not parse: rclpy's deserialization reads it
    fallback = cloud_from_serialized(bytes(data))
    assert isinstance(fallback, PointCloud2) and fallback == msg


def test_config_yaml_matches_the_defaults():
    """config/segmentation.yaml states the node's defaults; they must not drift apart."""
    import yaml
    path = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'segmentation.yaml'
    values = yaml.safe_load(path.read_text())['segmentation_node']['ros__parameters']
    assert params_from_values(values, PARAMS) == PARAMS
    assert set(values) == {'bin_frame', 'sensor_frame', 'publish_markers', *CONFIG_PARAMS}


def test_params_coerce_yaml_numbers_and_reject_wrong_types():
    p = params_from_values({'sensor_to_bin': [0, 0, 1, 0, 0, 0, 1], 'voxel_size': 0,
                            'min_cluster_size': 5.0, 'refit_floor': True}, PARAMS)
    assert p.config.sensor_to_bin == (0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    assert p.config.voxel_size == 0.0 and isinstance(p.config.voxel_size, float)
    assert p.config.min_cluster_size == 5 and isinstance(p.config.min_cluster_size, int)
    with pytest.raises(ValueError, match='expected an integer for min_cluster_size'):
        params_from_values({'min_cluster_size': 2.5}, PARAMS)
    with pytest.raises(ValueError, match='expected a bool for refit_floor'):
        params_from_values({'refit_floor': 1}, PARAMS)
    with pytest.raises(ValueError, match='expected a number for voxel_size'):
        params_from_values({'voxel_size': True}, PARAMS)
    with pytest.raises(ValueError, match='expected parameters of segmentation_node, got '
                                         r"\['voxel'\]"):
        params_from_values({'voxel': 0.1}, PARAMS)
    with pytest.raises(ValueError):
        params_from_values({'cluster_tolerance': 'wide'}, PARAMS)


def test_node_accepts_integer_typed_overrides():
    import rclpy
    from rclpy.parameter import Parameter
    from push_perception.segmentation_node import SegmentationNode
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=150 + os.getpid() % 50)
    try:
        node = SegmentationNode(context=context, parameter_overrides=[
            Parameter('sensor_to_bin', value=[0, 0, 1, 0, 0, 0, 1]),
            Parameter('voxel_size', value=0)])
        assert node.params.config.sensor_to_bin == (0, 0, 1, 0, 0, 0, 1)
        assert node.params.config.voxel_size == 0.0
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
