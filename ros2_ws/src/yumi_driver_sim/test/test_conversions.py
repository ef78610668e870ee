"""Message conversions of the driver node, built directly (no graph)."""

import numpy as np
from push_perception.cloud import xyz_from_cloud
from push_sim.sim_cell import SimCell, SimConfig
import pybullet
import pytest
from yumi_driver_sim import conversions
from yumi_driver_sim.driver_params import default_controller_joints
from yumi_driver_sim.trajectory import trajectory_from_plan
from yumi_motion.cell_layout import CellLayout
from yumi_motion.push_motion import plan_push
from yumi_motion.yumi import YumiKinematics


def test_organised_cloud_round_trip_keeps_nan():
    pts = np.arange(4 * 5 * 3, dtype=np.float32).reshape(4, 5, 3) / 100
    pts[1, 2] = np.nan
    msg = conversions.cloud_msg_from_organised(pts, 'phoxi_camera')
    assert (msg.height, msg.width, msg.point_step, msg.row_step) == (4, 5, 12, 60)
    assert msg.is_dense is False and msg.header.frame_id == 'phoxi_camera'
    assert [f.name for f in msg.fields] == ['x', 'y', 'z']
    back = conversions.organised_from_cloud_msg(msg)
    np.testing.assert_array_equal(back, pts)
    with pytest.raises(ValueError, match=r'expected \(h, w, 3\)'):
        conversions.cloud_msg_from_organised(pts.reshape(-1, 3), 'x')


def test_cloud_is_read_by_perception_as_organised():
    pts = np.random.default_rng(0).normal(size=(6, 7, 3)).astype(np.float32)
    pts[0, 0] = np.nan
    msg = conversions.cloud_msg_from_organised(pts, 'phoxi_camera')
    np.testing.assert_array_equal(xyz_from_cloud(msg, organised=True), pts)


def test_trajectory_message_names_every_controller_joint(tmp_path):
    layout = CellLayout()
    client = pybullet.connect(pybullet.DIRECT)
    try:
        kin = YumiKinematics(client, (0, 0, 0, 0, 0, 0, 1), str(tmp_path),
                             world_T_bin=layout.base_T_bin())
        plan = plan_push(kin, layout, [0.05, -0.05, 0.015], [0.12, -0.05, 0.015])
    finally:
        pybullet.disconnect(client)
    names = default_controller_joints('cell_')
    start = np.linspace(-0.5, 0.5, 14)
    traj = trajectory_from_plan(plan, names, start, prefix='cell_', start_delay=0.5)
    msg = conversions.trajectory_msg_from_controller(traj)
    assert msg.joint_names == list(names) and len(msg.points) == len(plan.q) - 1
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (0, 0)
    got_names, q, t = conversions.positions_from_trajectory_msg(msg)
    assert got_names == list(names)
    np.testing.assert_allclose(q, traj.positions)
    np.testing.assert_allclose(t, plan.t[1:] + 0.5, atol=1e-9)
    # Joint 7 (the elbow) is third along the chain but seventh of its arm in the message.
    offset = 0 if plan.arm == 'left' else 7
    assert msg.points[0].positions[offset + 6] == pytest.approx(plan.q[1][2])
    other = slice(7, 14) if plan.arm == 'left' else slice(0, 7)
    np.testing.assert_array_equal(q[:, other], np.repeat(start[None, other], len(q), 0))


def test_ground_truth_scene_message():
    with SimCell(SimConfig(with_robot=False)) as cell:
        cell.load_heap(1, 3)
        truth = cell.ground_truth()
    visible = {truth[0].id: np.array([[0.0, 0.0, 0.01], [0.02, 0.0, 0.03]])}
    msg = conversions.scene_msg_from_ground_truth(truth, visible, 'bin')
    assert msg.header.frame_id == 'bin' and len(msg.objects) == len(truth)
    first = msg.objects[0]
    assert (first.centroid.x, first.centroid.z) == pytest.approx((0.01, 0.02))
    assert first.num_points == 2 and first.points.width == 2
    second = msg.objects[1]
    assert second.num_points == 0
    assert second.centroid.x == pytest.approx(truth[1].com[0])
    assert second.height == pytest.approx(truth[1].height)
    assert len(second.footprint.points) == len(truth[1].footprint)


def test_duration_message():
    d = conversions.duration_msg(2.25)
    assert (d.sec, d.nanosec) == (2, 250_000_000)


def test_image_message():
    rgb = np.zeros((2, 3, 3), dtype=np.uint8)
    rgb[1, 2] = (10, 20, 30)
    msg = conversions.image_msg_from_rgb(rgb, 'phoxi_camera')
    assert (msg.height, msg.width, msg.step, msg.encoding) == (2, 3, 9, 'rgb8')
    assert bytes(msg.data)[-3:] == bytes([10, 20, 30])
    with pytest.raises(ValueError, match=r'expected \(h, w, 3\) rgb'):
        conversions.image_msg_from_rgb(rgb[..., 0], 'x')
