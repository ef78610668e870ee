"""The cell's gripper geometry: the YuMi SmartGripper defaults and their validation."""

import numpy as np
from push_core.gripper import ParallelJawGripper, SuctionGripper
import pytest


def test_yumi_defaults():
    jaw, cup = ParallelJawGripper(), SuctionGripper()
    assert (jaw.max_width, jaw.finger_radius, jaw.grip_force) == (0.05, 0.01, 20.0)
    assert cup.cup_radius == 0.0075 and cup.max_strain == 0.1
    # Vacuum force from 70 kPa on the 15 mm cup; bending limit pi r kappa = V r.
    assert cup.vacuum_force == pytest.approx(70e3 * np.pi * 0.0075 ** 2)
    assert np.pi * cup.cup_radius * cup.elastic_limit == pytest.approx(
        cup.vacuum_force * cup.cup_radius)


def test_bad_values_are_rejected():
    with pytest.raises(ValueError, match='expected max_width > 0'):
        ParallelJawGripper(max_width=0.0)
    with pytest.raises(ValueError, match='expected min_width < max_width'):
        ParallelJawGripper(min_width=0.06)
    with pytest.raises(ValueError, match='expected 3 positive palm_size'):
        ParallelJawGripper(palm_size=(0.07, 0.04))
    with pytest.raises(ValueError, match='expected num_perimeter >= 3'):
        SuctionGripper(num_perimeter=2)


def test_one_approach_limit_the_real_drivers():
    from push_core.gripper import check_approach_angle, MAX_APPROACH_TILT
    assert MAX_APPROACH_TILT == pytest.approx(np.deg2rad(20.0), abs=1e-15)
    # The jaws sample a narrower cone than the driver executes; the cup all of it.
    assert ParallelJawGripper().max_approach_angle == pytest.approx(np.deg2rad(10.0))
    assert SuctionGripper().max_approach_angle == pytest.approx(np.deg2rad(20.0))
    assert SuctionGripper(max_approach_angle=MAX_APPROACH_TILT).max_approach_angle \
        == MAX_APPROACH_TILT
    assert check_approach_angle(MAX_APPROACH_TILT) == MAX_APPROACH_TILT
    with pytest.raises(ValueError, match=r'expected max_approach_angle in \(0, 0.349066\]'):
        ParallelJawGripper(max_approach_angle=np.deg2rad(30.0))
    with pytest.raises(ValueError, match='within 20 deg of straight down'):
        SuctionGripper(max_approach_angle=0.36)


def test_approach_tilt_is_measured_from_straight_down():
    from push_core.gripper import approach_tilt_deg
    assert approach_tilt_deg([0.0, 0.0, -2.0]) == 0.0
    a = np.deg2rad(20.0)
    assert approach_tilt_deg([np.sin(a), 0.0, -np.cos(a)]) == pytest.approx(20.0)
    assert approach_tilt_deg([0.0, 1.0, 0.0]) == pytest.approx(90.0)
    for bad in ([0.0, 0.0, 0.0], [np.nan, 0.0, -1.0], [0.0, -1.0]):
        with pytest.raises(ValueError, match='expected a finite non-zero approach'):
            approach_tilt_deg(bad)


def test_smart_gripper_targets_stay_within_its_range():
    from push_core.gripper import sg_target_from_opening, SG_MAX_TARGET_MM
    assert sg_target_from_opening(0.04) == pytest.approx(20.0)         # one finger
    assert sg_target_from_opening(0.05) == pytest.approx(SG_MAX_TARGET_MM)
    assert sg_target_from_opening(0.02, target_is_gap=True) == pytest.approx(20.0)
    assert sg_target_from_opening(0.0) == 0.0
    with pytest.raises(ValueError, match=r'expected a jaw opening in \[0, 50\] mm .* got 51.0'):
        sg_target_from_opening(0.051)
    with pytest.raises(ValueError, match=r'in \[0, 25\] mm .*the gap.* got 30.0 mm'):
        sg_target_from_opening(0.03, target_is_gap=True)
    with pytest.raises(ValueError, match='got nan'):
        sg_target_from_opening(float('nan'))
