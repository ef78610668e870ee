"""Push planning: limits checked before moving, the path follows the push line."""

from dataclasses import replace

import numpy as np
from push_core.frames import invert_transform, transform_points
import pybullet
import pytest
from yumi_motion.cell_layout import CellLayout, check_layout
from yumi_motion.push_motion import check_push, PHASES, plan_push, PushRefused
from yumi_motion.yumi import YumiKinematics

LAYOUT = CellLayout()


def distance_to_segment(points, a, b):
    d = b - a
    s = np.clip((points - a) @ d / (d @ d), 0.0, 1.0)
    return np.linalg.norm(points - (a + s[:, None] * d), axis=1)


@pytest.mark.parametrize('start,end', [([-0.05, 0.0, 0.015], [0.05, 0.0, 0.015]),
                                       ([0.15, -0.1, 0.02], [0.08, 0.05, 0.02]),
                                       ([-0.15, 0.1, 0.015], [-0.05, 0.1, 0.015])])
def test_plan_is_within_limits_and_on_the_line(kin, start, end):
    plan = plan_push(kin, LAYOUT, start, end)
    assert kin.within_limits(plan.q)
    assert np.all(np.diff(plan.t) > 0)
    # Joint speeds never exceed the scaled limits.
    speed = np.abs(np.diff(plan.q, axis=0)) / np.diff(plan.t)[:, None]
    assert np.all(speed <= kin.speed * LAYOUT.joint_speed_scale * 1.001)
    idx = plan.push_indices()
    assert len(idx) >= 10
    # Independent FK of every push waypoint, mapped into the bin frame.
    bin_T_world = invert_transform(kin.world_T_bin)
    tcp = np.array([kin.fk(plan.arm, q)[0] for q in plan.q[idx]])
    tcp_bin = transform_points(bin_T_world, tcp)
    assert np.max(distance_to_segment(tcp_bin, np.array(start), np.array(end))) < 0.002
    np.testing.assert_allclose(tcp_bin[-1], end, atol=0.002)
    assert set(plan.phase.tolist()) == set(range(len(PHASES)))
    # Joint moves (not Cartesian) keep the fingertip above the bin walls and heap.
    moves = np.isin(plan.phase, [PHASES.index('move'), PHASES.index('home')])
    moves[0] = False
    tcp_moves = transform_points(bin_T_world, np.array([kin.fk(plan.arm, q)[0]
                                                        for q in plan.q[moves]]))
    assert tcp_moves[:, 2].min() >= LAYOUT.min_transit_height - 1e-3
    np.testing.assert_allclose(plan.tcp_bin[moves], tcp_moves, atol=1e-9)
    cart = np.linalg.norm(np.diff(tcp_bin, axis=0), axis=1) / np.diff(plan.t[idx])
    assert np.max(cart) <= LAYOUT.push_speed * 1.01


@pytest.mark.parametrize('start,end,speed,match', [
    ([0, 0, -0.01], [0.05, 0, -0.01], None, 'below the bin floor'),
    ([0, 0, 0.015], [0.05, 0, 0.03], None, 'same height'),
    ([0, 0, 0.2], [0.05, 0, 0.2], None, 'push height'),
    ([0, 0, 0.015], [0.30, 0, 0.015], None, 'outside the workspace'),
    ([0, 0.2, 0.015], [0.0, 0.1, 0.015], None, 'outside the workspace'),
    ([0, 0, 0.015], [0.0, 0.0, 0.015], None, 'push length'),
    ([0, 0, 0.015], [0.1, 0.0, 0.015], 1.0, 'push speed'),
    ([0, np.nan, 0.015], [0.1, 0.0, 0.015], None, 'finite'),
    ([0, 0.015], [0.1, 0.0, 0.015], None, 'shape'),
])
def test_limits_refuse(start, end, speed, match):
    with pytest.raises(PushRefused, match=match):
        check_push(start, end, LAYOUT, speed)


def test_unreachable_bin_is_refused(tmp_path):
    far = check_layout(replace(LAYOUT, base_to_bin=(0.95, 0.0, 0.01, 0, 0, 0.70710678,
                                                    0.70710678)))
    client = pybullet.connect(pybullet.DIRECT)
    try:
        kin = YumiKinematics(client, (0, 0, 0, 0, 0, 0, 1), str(tmp_path),
                             world_T_bin=far.base_T_bin())
        with pytest.raises(PushRefused, match='not reachable'):
            plan_push(kin, far, [-0.05, 0, 0.015], [0.05, 0, 0.015])
    finally:
        pybullet.disconnect(client)


def test_layout_validation():
    with pytest.raises(ValueError, match='workspace_min < workspace_max'):
        check_layout(CellLayout(workspace_min=(0, 0, 0), workspace_max=(0, 1, 1)))
    with pytest.raises(ValueError, match='max_push_speed'):
        check_layout(CellLayout(max_push_speed=0.0))
    with pytest.raises(ValueError, match='min_transit_height'):
        check_layout(CellLayout(min_transit_height=0.05))
    with pytest.raises(ValueError, match="arm 'auto'"):
        check_layout(CellLayout(arm='both'))
    with pytest.raises(ValueError, match='place_min < place_max'):
        check_layout(CellLayout(place_min=(0, 0, 0.3), place_max=(1, 1, 0.2)))
    # NaN compares false both ways: a NaN bound is refused, never a box that holds nothing.
    nan = float('nan')
    with pytest.raises(ValueError, match='workspace_min < workspace_max'):
        check_layout(CellLayout(workspace_max=(0.19, nan, 0.25)))
    with pytest.raises(ValueError, match='place_min < place_max'):
        check_layout(CellLayout(place_min=(nan, -0.35, 0.05)))
    with pytest.raises(ValueError, match='workspace_min < workspace_max'):
        check_layout(CellLayout(workspace_min=(-float('inf'), -0.14, 0.0)))
