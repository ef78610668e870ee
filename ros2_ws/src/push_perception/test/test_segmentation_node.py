"""segmentation_node callback logic on directly built messages (no graph)."""

import json
import os
import pathlib
import re

from builtin_interfaces.msg import Time
import numpy as np
from push_core.frames import matrix_from_pose, transform_points
from push_perception import conversions
from push_perception.bag import read_messages
from push_perception.segmentation_node import (cloud_from_serialized, CloudView, CONFIG_PARAMS,
                                               NODE_PARAMS, params_from_values,
                                               process_cloud, SegmentationNodeParams)
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2, PointField

DEFAULTS = SegmentationNodeParams()
PARAMS = SegmentationNodeParams(sensor_frame='phoxi_camera')  # the recordings' frame
CELL = (0.0, 0.0, 0.8, 1.0, 0.0, 0.0, 0.0)


def _recorded(data, name='separated_3', index=0):
    msgs = list(read_messages(data / name, '/camera/points'))
    truth = json.loads((data / f'{name}.json').read_text())
    return deserialize_message(msgs[index].data, PointCloud2), truth['frames'][index]


def _cloud(points_bin, frame='phoxi_camera'):
    pts = transform_points(matrix_from_pose(CELL),  # self-inverse
                           np.asarray(points_bin, dtype=np.float64))
    return conversions.cloud_msg_from_points(pts, frame, Time(sec=5))


def test_recorded_frame_gives_ground_truth(recordings):
    msg, frame = _recorded(recordings)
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
    _assert_skipped(conversions.cloud_msg_from_points(np.zeros((0, 3)), 'phoxi_camera'),
                    'empty cloud')


def test_all_invalid():
    pts = np.full((100, 3), np.nan)
    pts[50:] = 0.0
    _assert_skipped(conversions.cloud_msg_from_points(pts, 'phoxi_camera'),
                    'no valid point in the cloud (100 points')


def test_missing_field(recordings):
    msg, _ = _recorded(recordings)
    msg.fields = [f for f in msg.fields if f.name != 'y']
    _assert_skipped(msg, 'malformed cloud: expected fields x, y, z')


def test_float64_fields():
    pts = np.random.default_rng(0).normal(size=(10, 3))
    msg = conversions.cloud_msg_from_points(pts, 'phoxi_camera')
    msg.fields = [PointField(name=n, offset=8 * i, datatype=PointField.FLOAT64, count=1)
                  for i, n in enumerate('xyz')]
    msg.point_step, msg.row_step = 24, 240
    msg.data = pts.tobytes()
    _assert_skipped(msg, "malformed cloud: expected FLOAT32 (datatype 7) for field 'x', "
                         'got FLOAT64')


def test_wrong_point_step(recordings):
    msg, _ = _recorded(recordings, 'touching_pair')
    msg.point_step = 8
    _assert_skipped(msg, "malformed cloud: expected field 'z' (offset 8, 4 bytes) inside "
                         'point_step 8')
    msg.point_step = 20  # larger than row_step / width
    _assert_skipped(msg, 'malformed cloud: expected row_step >= width * point_step')


def test_truncated_data(recordings):
    msg, _ = _recorded(recordings)
    msg.data = bytes(msg.data)[:-1]
    _assert_skipped(msg, 'malformed cloud: expected len(data) == row_step * height')


def test_unknown_frame_and_any_frame(recordings):
    msg, _ = _recorded(recordings)
    msg.header.frame_id = 'kinect'
    _assert_skipped(msg, "cloud in unknown frame 'kinect', expected sensor_frame "
                         "'phoxi_camera'")
    assert process_cloud(msg, PARAMS).cause == 'frame:kinect'
    anyframe = params_from_values({'sensor_frame': ''}, PARAMS)
    assert process_cloud(msg, anyframe).scene is not None


def test_five_million_points_skipped_before_parsing():
    msg = PointCloud2()
    msg.header.frame_id = 'phoxi_camera'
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


def test_segmentation_method_parameter():
    assert PARAMS.config.segmentation_method == 'edges'  # it wins docs/results/segmentation
    p = params_from_values({'segmentation_method': 'euclidean', 'depth_jump': 0.02,
                            'crease_angle': 0.3}, PARAMS)
    assert (p.config.segmentation_method, p.config.depth_jump, p.config.crease_angle) == (
        'euclidean', 0.02, 0.3)
    with pytest.raises(ValueError, match='expected segmentation_method one of'):
        params_from_values({'segmentation_method': 'lccp'}, PARAMS)
    with pytest.raises(ValueError, match=r'expected depth_jump in \[0.001, 0.2\], got 0.5'):
        params_from_values({'depth_jump': 0.5}, PARAMS)
    with pytest.raises(ValueError, match=r'expected crease_angle in \[0, 1.5\], got 2.0'):
        params_from_values({'crease_angle': 2}, PARAMS)


class _Recorder:
    def __init__(self):
        self.messages = []

    def publish(self, msg):
        self.messages.append(msg)


@pytest.mark.ros_graph
def test_node_survives_bad_cloud_and_serves_the_next(recordings, ros_domain_id):
    """The real node object: a bad cloud publishes nothing, the next good one a scene."""
    import rclpy
    from rclpy.parameter import Parameter
    from push_perception.segmentation_node import SegmentationNode
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    try:
        node = SegmentationNode(context=context, parameter_overrides=[
            Parameter('sensor_frame', value='phoxi_camera')])
        node.scene_pub, node.marker_pub = _Recorder(), _Recorder()
        good, _ = _recorded(recordings)
        bad, _ = _recorded(recordings)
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
        res = node.set_parameters([Parameter('voxel_size', value=-1.0)])
        assert not res[0].successful and 'voxel_size' in res[0].reason
        res = node.set_parameters([Parameter('bin_frame', value='tray')])
        assert res[0].successful and node.params.bin_frame == 'tray'
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_serialized_cloud_gives_the_same_scene_as_the_message(recordings):
    """The raw subscription's path: CDR bytes -> zero-copy view -> the same outcome."""
    msg, _ = _recorded(recordings)
    msg.header.stamp = Time(sec=12, nanosec=345)
    view = cloud_from_serialized(serialize_message(msg))
    assert isinstance(view, CloudView) and view.header == msg.header
    a, b = process_cloud(msg, PARAMS), process_cloud(view, PARAMS)
    assert a.warning is None and b.scene == a.scene
    # Bad input through the same path: the same warnings.
    bad = conversions.cloud_msg_from_points(np.full((10, 3), np.nan), 'phoxi_camera')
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
    assert params_from_values(values, DEFAULTS) == DEFAULTS
    assert DEFAULTS.sensor_frame == 'phoxi_camera_sensor'  # the PhoXi ROS 2 driver's
    assert set(values) == {*NODE_PARAMS, *CONFIG_PARAMS}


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


@pytest.mark.ros_graph
def test_node_accepts_integer_typed_overrides(ros_domain_id):
    import rclpy
    from rclpy.parameter import Parameter
    from push_perception.segmentation_node import SegmentationNode
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    try:
        node = SegmentationNode(context=context, parameter_overrides=[
            Parameter('sensor_to_bin', value=[0, 0, 1, 0, 0, 0, 1]),
            Parameter('voxel_size', value=0)])
        assert node.params.config.sensor_to_bin == (0, 0, 1, 0, 0, 0, 1)
        assert node.params.config.voxel_size == 0.0
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_cloud_in_millimetres_is_skipped_with_the_reason(recordings):
    msg, _ = _recorded(recordings)
    xyz = np.asarray(conversions.points_from_cloud_msg(msg)) * 1000.0
    mm = conversions.cloud_msg_from_points(xyz, 'phoxi_camera', Time(sec=3))
    out = process_cloud(mm, PARAMS)
    assert out.scene is None and out.objects == [] and out.cause == 'units'
    assert 'the cloud is evidently in millimetres; expected metres' in out.warning


def test_wrong_is_bigendian_is_skipped_with_the_reason(recordings):
    msg, _ = _recorded(recordings, 'touching_pair')
    msg.is_bigendian = True  # the data is little-endian
    out = process_cloud(msg, PARAMS)
    assert out.scene is None and out.cause == 'byte_order'
    assert out.warning.endswith('is_bigendian = True is probably wrong; frame skipped')


def test_a_frame_without_the_bin_floor_is_not_an_empty_bin():
    rng = np.random.default_rng(3)
    # A wall 2 m away beside the bin (camera turned away): metric, valid, no bin floor.
    far = np.column_stack([rng.uniform(0.5, 1.5, (5000, 2)), np.full(5000, 2.0)])
    out = process_cloud(conversions.cloud_msg_from_points(far, 'phoxi_camera'), PARAMS)
    assert out.scene is None and out.cause == 'out_of_view'
    assert out.warning.startswith('no object and only 0 points on the bin floor '
                                  '(min_floor_points = 1000)')
    # The same wall where the bin should be: seen through its floor, not a view of it.
    far[:, :2] -= 1.0
    out = process_cloud(conversions.cloud_msg_from_points(far, 'phoxi_camera'), PARAMS)
    assert out.scene is None and out.cause == 'below_floor'
    assert re.match(r'100 % of the \d+ sampled points inside the bin walls lie more than '
                    r'floor_band = 0.01 m below the bin floor', out.warning), out.warning
    # A sparse floor below the threshold is not enough either; at the threshold it is.
    floor = np.column_stack([rng.uniform(-0.14, 0.14, (999, 2)), np.zeros(999)])
    assert process_cloud(_cloud(floor), PARAMS).cause == 'out_of_view'
    out = process_cloud(_cloud(np.vstack([floor, [[0.0, 0.0, 0.001]]])), PARAMS)
    assert out.scene is not None and out.scene.objects == []
    assert out.warning.startswith('no object found in the bin (1000 floor points')


@pytest.mark.parametrize('name,value,match', [
    ('voxel_size', 1e-12, r'expected voxel_size 0 \(off\) or >= 0.0005 m, got 1e-12'),
    ('voxel_size', 0.2, r'expected voxel_size in \[0, 0.05\], got 0.2'),
    ('voxel_size', float('nan'), r'expected a valid voxel_size .*, got nan'),
    ('cluster_tolerance', 0.05, r'expected cluster_tolerance <= 10 \* voxel_size = 0.03 m'),
    ('max_points', 10**9, r'expected max_points in \[1, 2e\+07\], got 1000000000'),
    ('min_floor_points', 0, r'expected min_floor_points in \[1, 1e\+07\], got 0'),
    ('stale_after', 0.0, r'expected stale_after in \[0.1, 3600\], got 0.0'),
    ('floor_margin', 1.0, r'expected floor_margin in \[0, 0.05\], got 1.0'),
    ('bin_size', [0.4, 0.3, 50.0], r'expected every bin_size entry in \[0.01, 5\] m'),
    ('sensor_to_bin', [0, 0, 800.0, 1, 0, 0, 0], 'expected the sensor_to_bin translation '
                                                 'within 10 m of the bin'),
    ('min_cluster_size', 1e300, 'expected'),
])
def test_parameters_out_of_range_are_refused(name, value, match):
    with pytest.raises(ValueError, match=match):
        params_from_values({name: value}, PARAMS)


def test_transport_defaults_are_applied_only_when_the_user_chose_none():
    from push_perception.segmentation_node import apply_transport_defaults
    env = {}
    path = apply_transport_defaults(env)
    assert path is not None and path.endswith('share/push_perception/config/'
                                              'fastdds_large_clouds.xml')
    assert env == {'FASTRTPS_DEFAULT_PROFILES_FILE': path} and os.path.isfile(path)
    for mine in ({'FASTRTPS_DEFAULT_PROFILES_FILE': '/my.xml'},
                 {'FASTDDS_DEFAULT_PROFILES_FILE': '/my.xml'},
                 {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}):
        env = dict(mine)
        assert apply_transport_defaults(env) is None and env == mine


class _Logger:
    def __init__(self):
        self.lines = []

    def __getattr__(self, level):
        return lambda text: self.lines.append((level, text))


@pytest.mark.ros_graph
def test_node_warns_once_per_cause_survives_any_error_and_reports_diagnostics(
        recordings, monkeypatch, ros_domain_id):
    import rclpy
    from rclpy.parameter import Parameter
    from push_perception import segmentation_node as sn
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    try:
        node = sn.SegmentationNode(context=context)
        assert node.params.sensor_frame == 'phoxi_camera_sensor'
        log = _Logger()
        node.get_logger = lambda: log
        node.scene_pub, node.marker_pub, node.diag_pub = _Recorder(), _Recorder(), _Recorder()
        msg, _ = _recorded(recordings)  # frame 'phoxi_camera'
        for _ in range(3):
            node.on_cloud(msg)
        frame_warnings = [t for lvl, t in log.lines if lvl == 'warning']
        assert frame_warnings == [
            "cloud in unknown frame 'phoxi_camera', expected sensor_frame "
            "'phoxi_camera_sensor' (set sensor_frame to the camera driver's frame_id, or '' "
            'to accept any frame); frame skipped (said once until the cause changes, each '
            'cause at most once per 10 s)']
        node.publish_diagnostics()
        status = node.diag_pub.messages[-1].status[0]
        assert status.level == bytes([1]) and status.name == 'segmentation_node: /camera/points'
        assert status.message.startswith('last input skipped: cloud in unknown frame')
        values = {kv.key: kv.value for kv in status.values}
        assert values['inputs received'] == '3' and values['refused'] == '3'
        # Any exception in the core is logged and the cloud skipped; the node lives on.
        res = node.set_parameters([Parameter('sensor_frame', value='phoxi_camera')])
        assert res[0].successful

        def boom(*args):
            raise OverflowError('cannot convert float infinity to integer')
        monkeypatch.setattr(sn, 'process_cloud', boom)
        node.on_cloud(msg)
        node.on_cloud(msg)
        errors = [t for lvl, t in log.lines if 'OverflowError' in t]
        assert errors == ['cloud processing failed (OverflowError: cannot convert float '
                          'infinity to integer); frame skipped (said once until the cause '
                          'changes, each cause at most once per 10 s; 2 skipped frames unsaid '
                          'before it)']
        monkeypatch.undo()
        node.on_cloud(msg)
        assert len(node.scene_pub.messages) == 1 and ('info', 'clouds are segmented again') \
            in log.lines
        node.publish_diagnostics()
        status = node.diag_pub.messages[-1].status[0]
        assert status.level == bytes([0]) and status.message == 'inputs processed'
        # voxel_size 1e-12 (issue 13) is refused with the reason; the node keeps its value.
        res = node.set_parameters([Parameter('voxel_size', value=1e-12)])
        assert not res[0].successful
        assert res[0].reason == 'refused: expected voxel_size 0 (off) or >= 0.0005 m, got 1e-12'
        assert node.params.config.voxel_size == 0.003
        node.on_cloud(msg)
        assert len(node.scene_pub.messages) == 2
        # Causes alternating with valid frames at the input rate: each said once per
        # warn_period, and "segmented again" only after something was said.
        log.lines.clear()
        mm = conversions.cloud_msg_from_points(   # stamped: a zero stamp is skipped first
            np.asarray(conversions.points_from_cloud_msg(msg)) * 1000.0, 'phoxi_camera',
            msg.header.stamp)
        nan = conversions.cloud_msg_from_points(np.full((50, 3), np.nan), 'phoxi_camera',
                                                msg.header.stamp)
        for _ in range(10):
            for cloud_msg in (mm, nan, msg):
                node.on_cloud(cloud_msg)
        warnings = [t for lvl, t in log.lines if lvl == 'warning']
        assert len(warnings) == 2 and 'millimetres' in warnings[0]
        assert 'no valid point' in warnings[1]
        assert [t for _, t in log.lines].count('clouds are segmented again') == 1
        assert len(node.scene_pub.messages) == 12
        # A cloud stamped 0 has no age: skipped (cause 'stamp'), no scene.
        log.lines.clear()
        node.on_cloud(conversions.cloud_msg_from_points(
            np.asarray(conversions.points_from_cloud_msg(msg)), 'phoxi_camera'))
        assert [t for lvl, t in log.lines if lvl == 'warning'][0].startswith(
            'cloud stamped 0 (its age is unknown')
        assert len(node.scene_pub.messages) == 12
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def _organised(img, frame='phoxi_camera'):
    """A PhoXi-like organised cloud (float32 x, y, z) of an (h, w, 3) sensor-frame image."""
    from push_perception import cloud
    msg = cloud.pack_xyz(np.asarray(img, dtype=np.float32))
    header = conversions.cloud_msg_from_points(np.zeros((1, 3)), frame, Time(sec=7)).header
    out = PointCloud2(header=header, height=msg.height, width=msg.width, fields=msg.fields,
                      is_bigendian=False, point_step=msg.point_step, row_step=msg.row_step,
                      data=bytes(msg.data), is_dense=False)
    return out


def empty_bin_image(h=772, w=1032, seed=0):
    """An empty bin's floor seen from 0.8 m, (h, w, 3) sensor frame, 0.5 mm noise."""
    rng = np.random.default_rng(seed)
    u, v = np.meshgrid(np.linspace(-0.25, 0.25, w), np.linspace(-0.19, 0.19, h))
    return np.stack([u, -v, 0.8 + rng.normal(0, 5e-4, u.shape)], axis=-1)


def garbage_frames(h=772, w=1032, seed=0):
    """The issue's burst: all NaN, uniform noise, noise with inf pixels (h, w, 3)."""
    rng = np.random.default_rng(seed)
    noise = rng.uniform(-1.0, 1.0, (h, w, 3)) + [0.0, 0.0, 1.0]
    inf = noise.copy()
    inf[rng.random((h, w)) < 0.1] = np.inf
    return {'nan': np.full((h, w, 3), np.nan), 'noise': noise, 'noise_inf': inf}


def test_garbage_frames_are_never_an_empty_bin_and_each_names_its_cause():
    out = process_cloud(_organised(empty_bin_image()), PARAMS)
    assert out.scene is not None and out.scene.objects == []
    assert re.match(r'no object found in the bin \(\d+ floor points, 100 % of the floor '
                    r'seen, 0\.5 mm RMS from its plane\)', out.warning), out.warning
    causes = {name: process_cloud(_organised(img), PARAMS)
              for name, img in garbage_frames().items()}
    assert all(o.scene is None for o in causes.values())
    assert causes['nan'].cause == 'no_valid'
    assert causes['nan'].warning.startswith('no valid point in the cloud (3588 sampled of '
                                            '796704 points')
    assert causes['noise'].cause == causes['noise_inf'].cause == 'incoherent'


def test_a_dark_object_on_the_empty_floor_is_not_an_empty_bin():
    """A 3 cm patch of the floor returning no points (an object that reflects no light)
    keeps the node from publishing the empty scene; the clear floor publishes it."""
    from push_perception import record_synthetic as rs
    from push_perception.cloud import pack_fields
    camera = rs.Camera()
    depth, _ = rs.render([], camera)
    xyz, _ = rs.noisy_frame(depth, camera, np.random.default_rng(4))
    pose = np.asarray(rs.SENSOR_TO_BIN)
    p = transform_points(matrix_from_pose(pose), rs.sensor_points(depth, camera).reshape(-1, 3))
    dark = ((np.abs(p[:, 0] + 0.08) < 0.015) & (np.abs(p[:, 1] - 0.04) < 0.015)).reshape(
        depth.shape)

    def frame(img):
        cols = {'x': img[..., 0], 'y': img[..., 1], 'z': img[..., 2]}
        return conversions.cloud_msg_from_raw(pack_fields(cols, point_step=16),
                                              'phoxi_camera', Time(sec=5))

    out = process_cloud(frame(xyz), PARAMS)
    assert out.scene is not None and out.scene.objects == [], out.warning
    out = process_cloud(frame(np.where(dark[..., None], np.float32(np.nan), xyz)), PARAMS)
    assert out.scene is None and out.cause == 'floor_hole'
    assert 'returned no points' in out.warning and out.warning.endswith('frame skipped')
    off = SegmentationNodeParams(sensor_frame='phoxi_camera', min_floor_hole=0.0)
    out = process_cloud(frame(np.where(dark[..., None], np.float32(np.nan), xyz)), off)
    assert out.scene is not None and out.scene.objects == []


def test_a_plate_thinner_than_floor_margin_is_not_an_empty_bin():
    """A 4 mm plate is floor to the segmentation (floor_margin 5 mm): no object, but no
    empty scene either; with min_thin_height 0 (the rule off) the bin is called clear."""
    from push_perception import record_synthetic as rs
    from push_perception.cloud import pack_fields
    camera = rs.Camera()
    depth, _ = rs.render([rs.Shape('box', (-0.06, 0.03), (0.07, 0.05, 0.004), 0.5)], camera)
    xyz, _ = rs.noisy_frame(depth, camera, np.random.default_rng(5))
    cols = {'x': xyz[..., 0], 'y': xyz[..., 1], 'z': xyz[..., 2]}
    msg = conversions.cloud_msg_from_raw(pack_fields(cols, point_step=16), 'phoxi_camera',
                                         Time(sec=5))
    out = process_cloud(msg, PARAMS)
    assert out.scene is None and out.cause == 'floor_raised', out.warning
    assert 'stands 4.' in out.warning and out.warning.endswith('frame skipped')
    off = SegmentationNodeParams(sensor_frame='phoxi_camera', min_thin_height=0.0)
    out = process_cloud(msg, off)
    assert out.scene is not None and out.scene.objects == []
