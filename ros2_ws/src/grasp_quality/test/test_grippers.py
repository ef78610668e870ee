from dataclasses import replace

from grasp_quality import grippers
from grasp_quality.grippers import Uncertainty
import push_core.gripper
import pytest


def test_the_gripper_is_push_cores():
    # One definition of the cell's gripper: grasp_quality re-exports push_core's.
    assert grippers.ParallelJawGripper is push_core.gripper.ParallelJawGripper
    assert grippers.SuctionGripper is push_core.gripper.SuctionGripper


def test_bad_uncertainty_is_rejected():
    with pytest.raises(ValueError, match='expected friction_sd >= 0'):
        Uncertainty(friction_sd=-0.1)
    assert replace(Uncertainty(), grasp_translation=0.0).grasp_translation == 0.0
