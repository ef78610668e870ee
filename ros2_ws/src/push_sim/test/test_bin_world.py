"""The project's bin: inner faces where docs/CONVENTIONS.md puts them."""

import numpy as np
from push_sim import bin_world
from push_sim.bin_world import BinParams
import pybullet
import pytest


def test_inner_faces_match_bin_size():
    boxes = bin_world.bin_boxes((0.40, 0.30, 0.10), 0.01)
    floor_half, floor_c = boxes[0]
    assert floor_c[2] + floor_half[2] == pytest.approx(0.0)
    inner = [(c - h, c + h) for h, c in boxes[1:]]
    assert inner[0][1][0] == pytest.approx(-0.20)
    assert inner[1][0][0] == pytest.approx(0.20)
    assert inner[2][1][1] == pytest.approx(-0.15)
    assert inner[3][0][1] == pytest.approx(0.15)
    assert all(hi[2] == pytest.approx(0.10) for _, hi in inner)


def test_a_ray_hits_the_floor_at_zero_and_the_wall_top_at_height():
    client = bin_world.connect()
    try:
        params = BinParams()
        bin_world.reset_world(client, params)
        body = bin_world.create_bin(client, params, 0.5)
        hits = pybullet.rayTestBatch([[0, 0, 1], [0.205, 0, 1]], [[0, 0, -1], [0.205, 0, -1]],
                                     physicsClientId=client)
        assert hits[0][0] == body and hits[1][0] == body
        assert hits[0][3][2] == pytest.approx(0.0, abs=1e-6)
        assert hits[1][3][2] == pytest.approx(0.10, abs=1e-6)
        assert pybullet.getDynamicsInfo(body, -1, physicsClientId=client)[1] == pytest.approx(0.5)
    finally:
        pybullet.disconnect(client)


def test_validation():
    with pytest.raises(ValueError, match='expected bin_size'):
        bin_world.check_bin_size([0.4, 0.3])
    with pytest.raises(ValueError, match='expected bin_size'):
        bin_world.check_bin_size([0.4, -0.3, 0.1])
    with pytest.raises(ValueError, match='wall thickness'):
        bin_world.bin_boxes([0.4, 0.3, 0.1], 0.0)
    with pytest.raises(ValueError, match='friction_range'):
        bin_world.sample_friction(np.random.default_rng(0), BinParams(friction_range=(0.8, 0.4)))
    f = bin_world.sample_friction(np.random.default_rng(0), BinParams(friction_range=(0.4, 0.8)))
    assert 0.4 <= f <= 0.8
