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
