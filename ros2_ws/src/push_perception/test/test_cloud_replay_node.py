"""cloud_replay_node: bag checks (the publishing itself is in tests/test_perception_graph.py)."""

from push_perception.cloud_replay_node import check_bag, ReplayParams
import pytest


def test_check_bag(recordings):
    assert check_bag(ReplayParams(bag=str(recordings / 'clutter_6'))) is None
    mcap = next((recordings / 'clutter_6').glob('*.mcap'))
    assert check_bag(ReplayParams(bag=str(mcap))) is None
    assert 'parameter bag is empty' in check_bag(ReplayParams())
    assert 'expected a rosbag2 folder' in check_bag(ReplayParams(bag='/nonexistent'))
    msg = check_bag(ReplayParams(bag=str(recordings / 'clutter_6'), topic='/points'))
    assert "topic '/points' not in" in msg and "['/camera/points']" in msg
    assert 'expected rate >= 0 Hz' in check_bag(ReplayParams(bag=str(recordings / 'clutter_6'),
                                                             rate=-1.0))


def test_check_bag_rejects_a_topic_that_is_not_pointcloud2(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from push_perception.bag import typestore
    store = typestore()
    with Writer(tmp_path / 'rec', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection('/camera/points', 'std_msgs/msg/String', typestore=store)
        msg = store.types['std_msgs/msg/String'](data='hello')
        w.write(conn, 1, store.serialize_cdr(msg, 'std_msgs/msg/String'))
    msg = check_bag(ReplayParams(bag=str(tmp_path / 'rec')))
    assert msg == ("topic '/camera/points' is std_msgs/msg/String, expected "
                   'sensor_msgs/msg/PointCloud2')


@pytest.mark.ros_graph
def test_node_integer_rate_and_missing_bag(recordings, ros_domain_id):
    import rclpy
    from rclpy.parameter import Parameter
    from push_perception.cloud_replay_node import CloudReplayNode
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    try:
        node = CloudReplayNode(context=context, parameter_overrides=[
            Parameter('bag', value=str(recordings / 'clutter_6')), Parameter('rate', value=5)])
        assert node.error is None and node.params.rate == 5.0
        res = node.set_parameters([Parameter('rate', value=-3.0)])
        assert not res[0].successful and res[0].reason.startswith(
            "refused: cloud_replay_node reads ['rate'] once at start")
        assert node.params.rate == 5.0
        node.destroy_node()
        node = CloudReplayNode(context=context, parameter_overrides=[
            Parameter('bag', value='/nonexistent')])
        assert 'expected a rosbag2 folder' in node.error
        assert node.state() == 'failed'
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_replay_health():
    """OK with the state while it replays; ERROR with the error; published count."""
    from push_core.health import ERROR, HealthMonitor, OK
    from push_perception.cloud_replay_node import replay_health
    health = HealthMonitor('cloud', float('inf'), stale_from='arrival')
    health.start(0)
    for k in range(6):
        health.input(k * 200_000_000, k * 200_000_000)
    ok = replay_health(health.report(10**9), 'replaying', 6, None)
    values = dict(ok.values)
    assert (ok.level, ok.message) == (OK, 'replaying')
    assert values['cloud rate (Hz)'] == '5.00' and values['published'] == '6'
    assert values['last error'] == 'none' and values['state'] == 'replaying'
    failed = replay_health(health.report(10**9), 'failed', 6, 'no message on /x')
    assert (failed.level, failed.message) == (ERROR, 'cannot replay: no message on /x')
    assert dict(failed.values)['last error'] == 'no message on /x'


def _recording(tmp_path):
    import numpy as np
    from push_perception.bag import CloudBagWriter
    from push_perception.cloud import pack_xyz
    with CloudBagWriter(tmp_path / 'rec') as w:
        for k in range(3):
            w.write_cloud(pack_xyz(np.ones((20, 30, 3), np.float32)), 'phoxi_camera_sensor',
                          10**9 + k)
    return tmp_path / 'rec'


def test_check_bag_reads_every_message_before_the_replay(tmp_path):
    rec = _recording(tmp_path)
    assert check_bag(ReplayParams(bag=str(rec))) is None
    mcap = next(rec.glob('*.mcap'))
    assert check_bag(ReplayParams(bag=str(mcap))) is None  # the storage file alone
    (rec / 'metadata.yaml').unlink()
    assert check_bag(ReplayParams(bag=str(rec))) is None  # one storage file, no yaml
    data = bytearray(mcap.read_bytes())
    data[300:300 + 4096] = bytes(4096)
    mcap.write_bytes(bytes(data))
    msg = check_bag(ReplayParams(bag=str(rec)))
    assert msg.startswith(f'cannot read recording {mcap}: Chunk checksum mismatch.')
    mcap.write_bytes(bytes(data[:len(data) // 3]))
    assert check_bag(ReplayParams(bag=str(mcap))).startswith(f'cannot read recording {mcap}')


def test_a_message_that_is_not_a_cloud_is_refused_before_the_replay(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from push_perception.bag import typestore
    with Writer(tmp_path / 'rec', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection('/camera/points', 'sensor_msgs/msg/PointCloud2',
                                typestore=typestore())
        w.write(conn, 5, b'\x00\x01\x00\x00' + bytes(40))  # CDR of nothing sensible
    msg = check_bag(ReplayParams(bag=str(tmp_path / 'rec')))
    assert msg.startswith("message 1 of '/camera/points' in ") and 'recorded at 5 ns' in msg
    assert 'is not a valid PointCloud2' in msg
