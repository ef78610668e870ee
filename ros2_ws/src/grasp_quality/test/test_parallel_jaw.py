from grasp_quality import parallel_jaw as pj
from grasp_quality.force_closure import force_closure_soft_pairs
from grasp_quality.geometry import frames_from_axis_approach
from grasp_quality.grippers import Uncertainty
from grasp_quality.scene import body_from_mesh_object, MeshObject
import numpy as np
from push_core.gripper import ParallelJawGripper
import pytest
from scipy.stats import norm
import trimesh

GRIPPER = ParallelJawGripper()
#: The Dex-Net-style noise of the known answer below (the pre-calibration defaults).
DEX_NET_STYLE = Uncertainty(0.005, 0.001, 0.001, 0.01, 0.1, 0.0025)


def _cube(size=0.03):
    return body_from_mesh_object(MeshObject(
        trimesh.creation.box((size,) * 3),
        trimesh.transformations.translation_matrix((0, 0, size / 2))), 0)


def _grasp(centre, axis=(1.0, 0, 0)):
    frames = frames_from_axis_approach(np.array([axis]), np.array([[0, 0, -1.0]]))
    return pj.JawGrasps(np.array([centre], float), frames, np.array([0.03]))


def test_close_jaws_finds_the_faces_and_rejects_off_centre():
    body = _cube()
    g = _grasp((0.0, 0.002, 0.02))
    p1, n1, p2, n2, width, ok = pj.close_jaws(body, g.centres, g.frames, GRIPPER)
    assert ok.tolist() == [True] and width[0] == pytest.approx(0.03)
    np.testing.assert_allclose(p1[0], [-0.015, 0.002, 0.02], atol=1e-12)
    np.testing.assert_allclose(n2[0], [1, 0, 0])
    # Jaw centre 12 mm off along the axis: the 50 mm open finger lands on the cube.
    off = _grasp((0.012, 0.0, 0.02))
    assert pj.close_jaws(body, off.centres, off.frames, GRIPPER)[-1].tolist() == [False]


def test_sampled_grasps_are_antipodal_top_down_and_fit():
    body = _cube()
    grasps = pj.sample_antipodal_grasps(body, GRIPPER, 0.5, 100, np.random.default_rng(0))
    assert len(grasps) == 100
    approach = grasps.frames[:, :, 2]
    angle = np.arccos(np.clip(approach @ [0, 0, -1.0], -1, 1))
    assert angle.max() <= GRIPPER.max_approach_angle + 1e-9
    assert np.all(grasps.widths <= GRIPPER.max_width)
    p1, n1, p2, n2, width, ok = pj.close_jaws(body, grasps.centres, grasps.frames, GRIPPER)
    assert ok.mean() > 0.95
    assert force_closure_soft_pairs(p1, n1, p2, n2, 0.5, 0.005)[ok].mean() > 0.95


def test_too_wide_object_has_no_grasp():
    grasps = pj.sample_antipodal_grasps(_cube(0.08), GRIPPER, 0.5, 100,
                                        np.random.default_rng(0))
    assert len(grasps) == 0
    assert pj.robust_jaw_quality(_cube(0.08), grasps, GRIPPER, 0.5, Uncertainty(), 8,
                                 np.random.default_rng(0)).shape == (0,)


def test_robust_quality_converges_and_is_seeded():
    body = _cube()
    g = _grasp((0.0, 0.0, 0.02))
    q = [pj.robust_jaw_quality(body, g, GRIPPER, 0.5, DEX_NET_STYLE, n,
                               np.random.default_rng(n))[0] for n in (250, 1000, 4000)]
    # Known answer: with the jaws open to 50 mm a finger lands on the 30 mm cube once the
    # relative error along the jaw axis exceeds 10 mm; that error is N(0, s^2) with
    # s^2 = 5 mm^2 + 1 mm^2 (grasp and object noise), so P <= 2 Phi(10 / s) - 1 = 0.950;
    # the other perturbations cost little more. Standard error at 4000: 0.0035.
    upper = 2.0 * norm.cdf(0.01 / np.hypot(0.005, 0.001)) - 1.0
    assert upper - 0.02 < q[2] < upper + 0.01
    # Standard error sqrt(q (1 - q) / n): 0.016 at 250, 0.008 at 1000 samples.
    assert abs(q[0] - q[2]) < 0.05 and abs(q[1] - q[2]) < 0.025
    again = [pj.robust_jaw_quality(body, g, GRIPPER, 0.5, DEX_NET_STYLE, 250,
                                   np.random.default_rng(250))[0] for _ in range(2)]
    assert again == [q[0], q[0]]
    # No uncertainty: a centred box grasp always closes.
    exact = pj.robust_jaw_quality(body, g, GRIPPER, 0.5, Uncertainty(0, 0, 0, 0, 0, 0), 16,
                                  np.random.default_rng(0))
    assert exact.tolist() == [1.0]


def test_low_friction_lowers_quality_of_a_tilted_grasp():
    body = _cube()
    tilt = 0.2  # rad from the face normal, inside atan(0.5) = 0.46, outside atan(0.1)
    g = _grasp((0.0, 0.0, 0.02), axis=(np.cos(tilt), np.sin(tilt), 0.0))
    u = Uncertainty(0, 0, 0, 0, 0, 0)
    high = pj.robust_jaw_quality(body, g, GRIPPER, 0.5, u, 8, np.random.default_rng(0))
    low = pj.robust_jaw_quality(body, g, GRIPPER, 0.1, u, 8, np.random.default_rng(0))
    assert (high[0], low[0]) == (1.0, 0.0)
