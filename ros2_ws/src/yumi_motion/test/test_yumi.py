"""The YuMi stand-in: the URDF follows the abb_ros2 IRB 14000 description; IK by FK."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from yumi_motion import yumi
from yumi_motion.yumi import IkError


def test_urdf_joints_order_and_limits():
    root = ET.fromstring(yumi.yumi_urdf())
    joints = {j.get('name'): j for j in root.iter('joint')}
    for arm, pre in (('left', 'robl_'), ('right', 'robr_')):
        revolute = [j for j in root.iter('joint')
                    if j.get('type') == 'revolute' and j.get('name').startswith(pre)]
        assert [j.get('name') for j in revolute] == [
            f'{pre}joint_{n}' for n in (1, 2, 7, 3, 4, 5, 6)]
        for j in revolute:
            n = int(j.get('name')[-1])
            limit = j.find('limit')
            lo, hi = yumi.JOINT_LIMITS_DEG[n]
            assert float(limit.get('lower')) == pytest.approx(math.radians(lo), abs=1e-6)
            assert float(limit.get('upper')) == pytest.approx(math.radians(hi), abs=1e-6)
            assert float(limit.get('velocity')) == pytest.approx(
                math.radians(yumi.JOINT_SPEED_DEG[n]), abs=1e-6)
        for side in 'rl':
            finger = joints[f'{pre}finger_joint_{side}']
            assert finger.get('type') == 'prismatic'
            assert float(finger.find('limit').get('upper')) == pytest.approx(0.025)
            assert float(finger.find('limit').get('lower')) == 0.0
    assert yumi.joint_name('left', 7, 'cell_') == 'cell_robl_joint_7'
    with pytest.raises(ValueError, match='expected arm'):
        yumi.joint_name('middle', 1)
    with pytest.raises(ValueError, match='joint number'):
        yumi.joint_name('left', 8)


def test_zero_pose_matches_published_geometry(kin):
    # With all joints at zero the abb_ros2 arm points forward; fingertip position is
    # a pure consequence of the joint origins (guards against typos in the table).
    pos, _ = kin.fk('right', np.zeros(7))
    pos_l, _ = kin.fk('left', np.zeros(7))
    np.testing.assert_allclose(pos[[0, 2]], pos_l[[0, 2]], atol=2e-3)
    assert pos[1] == pytest.approx(-pos_l[1], abs=2e-3)
    assert 0.5 < pos[0] < 0.8


@pytest.mark.parametrize('arm,target', [('right', [0.35, -0.1, 0.03]),
                                        ('left', [0.3, 0.12, 0.1])])
def test_ik_is_verified_by_fk(kin, arm, target):
    q = kin.solve(arm, target, 0.3, kin.ready(arm))
    assert kin.within_limits(q)
    pos, rot = kin.fk(arm, q)
    np.testing.assert_allclose(pos, target, atol=1e-3)
    assert rot[2, 2] == pytest.approx(-1.0, abs=1e-3)


@pytest.mark.parametrize('arm,target,tilt_axis', [('right', [0.35, -0.1, 0.03], [1, 0, 0]),
                                                  ('left', [0.3, 0.12, 0.05], [0, 1, 0]),
                                                  ('right', [0.28, -0.05, 0.04], [1, 1, 0])])
def test_ik_tilts_the_tool_to_a_given_orientation(kin, arm, target, tilt_axis):
    from scipy.spatial.transform import Rotation
    axis = np.asarray(tilt_axis, dtype=np.float64) / np.linalg.norm(tilt_axis)
    want = (Rotation.from_rotvec(math.radians(20.0) * axis) * yumi.tool_rotation(0.4)).as_matrix()
    q = kin.solve(arm, target, 0.0, kin.ready(arm), rotation=want)
    pos, rot = kin.fk(arm, q)
    np.testing.assert_allclose(pos, target, atol=1e-3)
    # The tool axis 20 deg from straight down, along the wanted one; the fingers open
    # along the wanted x axis (the yaw about the tool axis is not free).
    assert rot[:, 2] @ want[:, 2] > math.cos(kin.params.angle_tol)
    assert -rot[2, 2] == pytest.approx(math.cos(math.radians(20.0)), abs=0.02)
    assert rot[:, 0] @ want[:, 0] > math.cos(math.radians(3.0))


def test_ik_refuses_a_bad_tool_rotation(kin):
    with pytest.raises(IkError, match='rotation matrix'):
        kin.solve('right', [0.35, -0.1, 0.03], 0.0, kin.ready('right'),
                  rotation=2.0 * np.eye(3))


def test_ik_refuses_out_of_reach(kin):
    with pytest.raises(IkError, match='cannot reach'):
        kin.solve('right', [1.0, -0.1, 0.03], 0.0, kin.ready('right'))


def test_line_following_is_continuous(kin):
    path = kin.follow_line('right', [0.30, -0.15, 0.03], [0.38, -0.05, 0.03], 0.7,
                           kin.ready('right'))
    assert np.max(np.abs(np.diff(path.q, axis=0))) <= kin.params.max_joint_step
    np.testing.assert_allclose(path.tcp[:, 2], 0.03, atol=1e-3)


def test_a_path_held_at_a_rotation_reports_its_yaw(kin):
    from scipy.spatial.transform import Rotation
    want = (Rotation.from_rotvec(math.radians(10.0) * np.array([1.0, 0.0, 0.0]))
            * yumi.tool_rotation(0.4)).as_matrix()
    path = kin.follow_line('right', [0.33, -0.1, 0.06], [0.33, -0.1, 0.03], 0.0,
                           kin.ready('right'), rotation=want)
    assert path.yaw == pytest.approx(yumi.tool_yaw(want))
    assert yumi.tool_yaw(yumi.tool_rotation(0.4).as_matrix()) == pytest.approx(0.4)
