"""Whole graph: cloud_replay_node -> segmentation_node -> this test, over real DDS.

The recordings under tests/data carry their ground truth (docs/CONVENTIONS.md).
Separated objects must come out one cluster each (count exact) with a centroid
within 5 mm of the ground truth; touching objects may merge.
"""

import json
import pathlib

from graph_utils import spin_until
import numpy as np
import pytest

DATA = pathlib.Path(__file__).resolve().parent / 'data'
TOLERANCE_M = 0.005


def _truth(name):
    return json.loads((DATA / f'{name}.json').read_text())


def _stamp_ns(stamp):
    return stamp.sec * 10**9 + stamp.nanosec


def _collect_scenes(node, count, timeout):
    from push_interfaces.msg import SegmentedScene
    scenes = {}
    sub = node.create_subscription(
        SegmentedScene, '/perception/objects',
        lambda m: scenes.setdefault(_stamp_ns(m.header.stamp), m), 10)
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
        lambda m: scenes.setdefault(_stamp_ns(m.header.stamp), m), 10)
    assert spin_until(rclpy_node, lambda: pub.get_subscription_count() > 0, 30.0)

    # Best-effort delivery of megabyte clouds may drop one: resend until it is seen.
    bad = [(truncated, 'malformed cloud: expected len(data) == row_step * height'),
           (unknown, "cloud in unknown frame 'somewhere_else'")]
    for msg, warning in bad:
        assert spin_until(rclpy_node, lambda: pub.publish(msg) or warning in ros_env.log_text(
            seg), 30.0, step=0.3), warning
    assert seg.poll() is None, 'segmentation_node died'

    good_ns = _stamp_ns(good.header.stamp)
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
        PointCloud2, '/camera/points', lambda m: stamps.append(_stamp_ns(m.header.stamp)), 10)
    proc = start_node('push_perception', 'cloud_replay_node',
                      params={'bag': str(DATA / 'touching_pair'), 'rate': 10.0})
    assert spin_until(rclpy_node, lambda: proc.poll() is not None, 60.0)
    assert proc.returncode == 0
    spin_until(rclpy_node, lambda: len(stamps) >= 3, 2.0)
    assert stamps == [f['stamp_ns'] for f in _truth('touching_pair')['frames']]
