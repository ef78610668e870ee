"""Whole graph: cloud_replay_node or the PhoXi stand-in -> segmentation_node, real DDS.

The recordings under tests/data carry their ground truth (docs/CONVENTIONS.md).
Separated objects must come out one cluster each (count exact) with a centroid
within 5 mm of the ground truth; touching objects may merge. The recordings are in
frame ``phoxi_camera`` (the node's default is the PhoXi driver's
``phoxi_camera_sensor``), so their tests pass the recording's frame.

The stand-in (tests/standins/phoxi_standin.py) publishes as the PhoXi ROS 2 driver
does, from its own process with no Fast DDS profile; segmentation_node is started
with its installed config and nothing else.
"""

import json
import os
import pathlib
import subprocess
import sys

from conftest import INSTALL
from graph_utils import spin_until
import numpy as np
from push_ros.conversions import stamp_ns_from_msg
import pytest

pytestmark = pytest.mark.ros_graph

DATA = pathlib.Path(__file__).resolve().parent / 'data'
STANDIN = pathlib.Path(__file__).resolve().parent / 'standins' / 'phoxi_standin.py'
CONFIG = INSTALL / 'push_perception' / 'share' / 'push_perception' / 'config'
TOLERANCE_M = 0.005
PROFILE_VARS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def _truth(name):
    return json.loads((DATA / f'{name}.json').read_text())


def _collect_scenes(node, count, timeout):
    from push_interfaces.msg import SegmentedScene
    scenes = {}
    sub = node.create_subscription(
        SegmentedScene, '/perception/objects',
        lambda m: scenes.setdefault(stamp_ns_from_msg(m.header.stamp), m), 10)
    try:
        spin_until(node, lambda: len(scenes) >= count, timeout)
    finally:
        node.destroy_subscription(sub)
    return scenes


def _check_scene(scene, frame):
    """Every separated object: exactly one cluster, centroid within 5 mm."""
    got = np.array([[o.centroid.x, o.centroid.y, o.centroid.z] for o in scene.objects])
    separated = [o for o in frame['objects'] if not o['touches']]
    for obj in separated:
        dist = np.linalg.norm(got - np.array(obj['centroid']), axis=1)
        assert (dist < 0.02).sum() == 1, (obj, got)
        assert dist.min() < TOLERANCE_M, (obj, dist.min())
    n_touching = len(frame['objects']) - len(separated)
    # A touching pair is one or two clusters; nothing else may appear.
    assert len(separated) + n_touching // 2 <= len(scene.objects)
    assert len(scene.objects) <= len(frame['objects'])


@pytest.mark.parametrize('name', ['separated_3', 'clutter_6'])
def test_replay_segments_against_ground_truth(name, start_node, rclpy_node):
    truth = _truth(name)
    start_node('push_perception', 'segmentation_node',
               params={'sensor_to_bin': truth['sensor_to_bin'],
                       'bin_size': truth['bin_size'], 'sensor_frame': truth['frame_id']})
    start_node('push_perception', 'cloud_replay_node',
               params={'bag': str(DATA / name), 'rate': 5.0, 'loop': True})
    frames = {f['stamp_ns']: f for f in truth['frames']}
    scenes = _collect_scenes(rclpy_node, len(frames), timeout=60.0)
    assert set(scenes) == set(frames)
    for stamp, scene in scenes.items():
        assert scene.header.frame_id == 'bin'
        _check_scene(scene, frames[stamp])
        if name == 'separated_3':
            assert len(scene.objects) == len(frames[stamp]['objects'])


def test_replay_sqlite3_recording(start_node, rclpy_node, tmp_path):
    """The sqlite3 storage path, on a recording written for this test."""
    from push_perception import record_synthetic as rs
    bag = rs.record_scene(tmp_path, 'sep', 3, 0, 'xyz', frames=2, seed=11, storage='sqlite3')
    assert list(bag.glob('*.db3'))
    truth = json.loads((tmp_path / 'sep.json').read_text())
    start_node('push_perception', 'segmentation_node',
               params={'sensor_frame': truth['frame_id']})
    # rate 0: the recorded timing (frames 0.5 s apart).
    start_node('push_perception', 'cloud_replay_node',
               params={'bag': str(bag), 'rate': 0.0, 'loop': True})
    frames = {f['stamp_ns']: f for f in truth['frames']}
    scenes = _collect_scenes(rclpy_node, len(frames), timeout=60.0)
    assert set(scenes) == set(frames)
    for stamp, scene in scenes.items():
        _check_scene(scene, frames[stamp])
        assert len(scene.objects) == 3


def test_segmentation_node_survives_bad_cloud(start_node, rclpy_node, ros_env):
    """A malformed and an unknown-frame cloud are skipped; the next good one is served."""
    from push_perception.bag import read_messages
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import PointCloud2
    truth = _truth('separated_3')
    seg = start_node('push_perception', 'segmentation_node',
                     params={'sensor_frame': truth['frame_id']})
    good = deserialize_message(next(read_messages(DATA / 'separated_3')).data, PointCloud2)
    truncated = deserialize_message(next(read_messages(DATA / 'separated_3')).data,
                                    PointCloud2)
    truncated.data = bytes(truncated.data[:-100])
    truncated.header.stamp.sec = 1
    unknown = deserialize_message(next(read_messages(DATA / 'separated_3')).data, PointCloud2)
    unknown.header.frame_id = 'somewhere_else'
    unknown.header.stamp.sec = 2
    pub = rclpy_node.create_publisher(PointCloud2, '/camera/points', 10)
    scenes = {}
    from push_interfaces.msg import SegmentedScene
    rclpy_node.create_subscription(
        SegmentedScene, '/perception/objects',
        lambda m: scenes.setdefault(stamp_ns_from_msg(m.header.stamp), m), 10)
    assert spin_until(rclpy_node, lambda: pub.get_subscription_count() > 0, 30.0)

    # Best-effort delivery of megabyte clouds may drop one: resend until it is seen.
    bad = [(truncated, 'malformed cloud: expected len(data) == row_step * height'),
           (unknown, "cloud in unknown frame 'somewhere_else'")]
    for msg, warning in bad:
        assert spin_until(rclpy_node, lambda: pub.publish(msg) or warning in ros_env.log_text(
            seg), 30.0, step=0.3), warning
    assert seg.poll() is None, 'segmentation_node died'

    good_ns = stamp_ns_from_msg(good.header.stamp)
    assert spin_until(rclpy_node, lambda: pub.publish(good) or good_ns in scenes, 30.0,
                      step=0.3)
    assert seg.poll() is None, 'segmentation_node died'
    assert set(scenes) == {good_ns}  # nothing was published for the bad clouds
    _check_scene(scenes[good_ns], truth['frames'][0])


def test_replay_missing_bag_exits_nonzero(start_node, tmp_path, ros_env):
    proc = start_node('push_perception', 'cloud_replay_node',
                      params={'bag': str(tmp_path / 'no_such_bag')})
    assert proc.wait(timeout=30) == 1
    assert 'cannot replay: expected a rosbag2 folder' in ros_env.log_text(proc)


def test_replay_wrong_topic_exits_nonzero(start_node, ros_env):
    proc = start_node('push_perception', 'cloud_replay_node',
                      params={'bag': str(DATA / 'separated_3'), 'topic': '/nope'})
    assert proc.wait(timeout=30) == 1
    assert "topic '/nope' not in" in ros_env.log_text(proc)


def test_replay_once_publishes_every_frame_and_exits_zero(start_node, rclpy_node):
    from sensor_msgs.msg import PointCloud2
    stamps = []
    rclpy_node.create_subscription(
        PointCloud2, '/camera/points',
        lambda m: stamps.append(stamp_ns_from_msg(m.header.stamp)), 10)
    proc = start_node('push_perception', 'cloud_replay_node',
                      params={'bag': str(DATA / 'touching_pair'), 'rate': 10.0})
    assert spin_until(rclpy_node, lambda: proc.poll() is not None, 60.0)
    assert proc.returncode == 0
    spin_until(rclpy_node, lambda: len(stamps) >= 3, 2.0)
    assert stamps == [f['stamp_ns'] for f in _truth('touching_pair')['frames']]


# ---- The PhoXi stand-in: the real driver's conventions, from another process ----

def _plain(ros_env):
    """No Fast DDS profile in any process of this graph: what a new user's shell has."""
    for name in PROFILE_VARS:
        ros_env.env.pop(name, None)


def _start_standin(ros_env, *args):
    """The PhoXi stand-in in its own process (stopped at teardown with the graph)."""
    log = open(ros_env.log_dir / f'phoxi_standin-{len(ros_env.processes)}.log', 'w')
    proc = subprocess.Popen([sys.executable, str(STANDIN), *args], env=ros_env.env,
                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    proc.log_file, proc.log_path = log, log.name
    ros_env.processes.append(proc)
    return proc


def _start_installed_segmentation(start_node, *extra):
    return start_node('push_perception', 'segmentation_node', '--params-file',
                      str(CONFIG / 'segmentation.yaml'), *extra)


def _diagnostics(node, out):
    from diagnostic_msgs.msg import DiagnosticArray

    def keep(msg):
        for status in msg.status:
            if status.name == 'segmentation_node: /camera/points':
                out.append(status)
    return node.create_subscription(DiagnosticArray, '/diagnostics', keep, 10)


def _scenes(node, out):
    from push_interfaces.msg import SegmentedScene
    return node.create_subscription(SegmentedScene, '/perception/objects', out.append, 10)


def _values(status):
    return {kv.key: kv.value for kv in status.values}


@pytest.mark.parametrize('width,height,fields', [(1032, 772, 'combined'), (2064, 1544, 'xyz')])
def test_full_phoxi_frames_from_a_plain_reliable_publisher_are_segmented(
        width, height, fields, ros_env, start_node, rclpy_node):
    """Issue 11: full frames, (0, 0, 0) invalid, extra fields, driver QoS, no profile."""
    _plain(ros_env)
    seg = _start_installed_segmentation(start_node)
    _start_standin(ros_env, '--width', str(width), '--height', str(height), '--fields',
                   fields, '--rate', '1', '--objects', '3')
    scenes = []
    _scenes(rclpy_node, scenes)
    assert spin_until(rclpy_node, lambda: len(scenes) >= 2, 90.0), 'no scene from full frames'
    assert seg.poll() is None
    for scene in scenes:
        assert scene.header.frame_id == 'bin' and len(scene.objects) == 3
        heights = sorted(round(o.height, 2) for o in scene.objects)
        assert heights == [0.02, 0.02, 0.06], heights  # the stand-in's scene (seed 0)
    log = ros_env.log_text(seg)
    # The node applied the package's profile itself; nothing was exported by hand.
    assert "from frame 'phoxi_camera_sensor'" in log
    assert 'Fast DDS profile ' + str(CONFIG / 'fastdds_large_clouds.xml') in log \
        or 'fastdds_large_clouds.xml' in log
    assert 'WARN' not in log


@pytest.mark.parametrize('fault,args,expected', [
    ('millimetres', ('--units', 'mm'),
     'the cloud is evidently in millimetres; expected metres; frame skipped'),
    ('frame', ('--frame-id', 'phoxi_camera'),
     "cloud in unknown frame 'phoxi_camera', expected sensor_frame 'phoxi_camera_sensor'"),
])
def test_a_faulty_camera_is_named_once_and_publishes_nothing(
        fault, args, expected, ros_env, start_node, rclpy_node):
    _plain(ros_env)
    seg = _start_installed_segmentation(start_node)
    _start_standin(ros_env, '--width', '256', '--height', '192', '--rate', '5', *args)
    scenes, diags = [], []
    _scenes(rclpy_node, scenes)
    _diagnostics(rclpy_node, diags)

    def received(n):
        return diags and int(_values(diags[-1])['inputs received'] or 0) >= n
    assert spin_until(rclpy_node, lambda: received(5), 90.0), 'no cloud reached the node'
    log = ros_env.log_text(seg)
    assert log.count(expected) == 1, log  # once, not once per frame
    assert scenes == []  # nothing published as objects, no empty bin either
    last = diags[-1]
    assert last.level in (bytes([1]), bytes([2]))  # WARN, then ERROR after 5 in a row
    assert expected.split(';')[0] in last.message
    assert seg.poll() is None


def test_frozen_camera_goes_stale_and_a_bad_parameter_is_refused(
        ros_env, start_node, rclpy_node):
    """Issue 13: stand-in stops publishing -> STALE, no new scene; voxel_size 1e-12 refused."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from graph_utils import call_service
    _plain(ros_env)
    seg = _start_installed_segmentation(start_node, '-p', 'stale_after:=1.5')
    # 20 frames (5 s) counted from the node's subscription, whatever discovery takes.
    standin = _start_standin(ros_env, '--width', '256', '--height', '192', '--rate', '4',
                             '--stop-after', '20', '--wait-for-subscriber')
    scenes, diags = [], []
    _scenes(rclpy_node, scenes)
    _diagnostics(rclpy_node, diags)
    assert spin_until(rclpy_node, lambda: scenes and diags and diags[-1].level == bytes([0]),
                      90.0), 'no scene and OK diagnostics from the live camera'
    assert len(scenes[-1].objects) == 3
    # Frozen: the stand-in is alive with its publisher up but sends nothing more.
    assert spin_until(rclpy_node, lambda: diags[-1].level == bytes([3]), 30.0)
    assert standin.poll() is None
    stale = diags[-1]
    assert stale.message.startswith('no input for ') and 'stale after 1.5 s' in stale.message
    n_scenes = len(scenes)
    spin_until(rclpy_node, lambda: False, 2.0)
    assert len(scenes) == n_scenes and diags[-1].level == bytes([3])
    # A parameter out of range is refused with the reason; the node keeps running.
    value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=1e-12)
    reply = call_service(rclpy_node, SetParameters, '/segmentation_node/set_parameters',
                         SetParameters.Request(parameters=[Parameter(name='voxel_size',
                                                                     value=value)]))
    assert not reply.results[0].successful
    assert reply.results[0].reason == ('refused: expected voxel_size 0 (off) or >= 0.0005 m, '
                                       'got 1e-12')
    spin_until(rclpy_node, lambda: False, 1.5)
    assert seg.poll() is None
    assert 'refused: expected voxel_size' in _values(diags[-1])['last refusal']


def test_replay_of_a_corrupted_bag_is_one_error_line_and_exit_1(
        start_node, tmp_path, ros_env):
    from push_perception import record_synthetic as rs
    bag = rs.record_scene(tmp_path, 'sep', 3, 0, 'xyz', frames=3, seed=5)
    mcap = next(bag.glob('*.mcap'))
    data = bytearray(mcap.read_bytes())
    data[len(data) // 3:len(data) // 3 + 4096] = os.urandom(4096)  # inside the chunk
    mcap.write_bytes(bytes(data))
    truncated = tmp_path / 'truncated.mcap'
    truncated.write_bytes(bytes(data[:len(data) // 2]))
    for path, problem in ((bag, 'Chunk checksum mismatch'), (truncated, 'cannot read')):
        proc = start_node('push_perception', 'cloud_replay_node', params={'bag': str(path)})
        assert proc.wait(timeout=60) == 1
        lines = [ln for ln in ros_env.log_text(proc).splitlines() if ln.strip()]
        assert len(lines) == 1, lines  # one line, no traceback
        assert 'cannot replay: ' in lines[0] and problem in lines[0]


def test_a_parameter_out_of_range_at_start_is_one_line_and_exit_2(start_node, ros_env):
    proc = start_node('push_perception', 'segmentation_node', params={'voxel_size': 1e-12})
    assert proc.wait(timeout=30) == 2
    lines = [ln for ln in ros_env.log_text(proc).splitlines() if ln.strip()]
    assert lines == ['segmentation_node: cannot start: expected voxel_size 0 (off) or '
                     '>= 0.0005 m, got 1e-12'], lines
