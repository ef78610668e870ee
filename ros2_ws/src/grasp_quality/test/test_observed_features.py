"""grasp_quality.observed_features: the diagnostics' known answers on synthetic points."""

from grasp_quality import observed, observed_features
from grasp_quality.evaluate import QualityParams
from grasp_quality.heightmap import HeightMap
from grasp_quality.synthetic import height_grid as grid
from grasp_quality.synthetic import lying_cylinder_top as lying_cylinder
import numpy as np
import pytest

JAW, CUP = QualityParams().jaw, QualityParams().suction


def test_a_box_has_vertical_sides_and_a_lying_cylinder_a_rounded_top():
    box = grid(lambda x, y: 0.03 + 0 * x)
    cyl = grid(lying_cylinder(0.015))
    across = observed.Candidates(np.array([[0.0, 0.0, 0.015]]),
                                 observed.jaw_frames(np.array([[1.0, 0.0]])), np.array([0.03]))
    out = {}
    for name, pts in (('box', box), ('cylinder', cyl)):
        hm = HeightMap([pts], None, (0.4, 0.3, 0.1))
        out[name] = observed_features.jaw_features(hm, 0, across, JAW, 0.05, np.zeros(3))
    # The box's points above the pad centre span its 30 mm; its edges are as high as
    # its top. The cylinder's outermost points are far below its top.
    assert out['box']['seen_width_centre'][0] == pytest.approx(0.03, abs=0.003)
    assert out['box']['edge_fraction'][0] == pytest.approx(1.0, abs=0.05)
    assert out['cylinder']['edge_fraction'][0] < 0.8
    assert out['box']['depth_below_top'][0] == pytest.approx(0.015, abs=0.001)


@pytest.mark.parametrize('height, expected', [
    (lambda x, y: 0.03 + 0 * x, 0.0),
    (lambda x, y: 0.03 - x ** 2 / 0.02, 0.0075 ** 2 / (4 * 0.01)),   # cylinder R 10 mm
])
def test_the_quadric_ring_flatness_of_a_flat_and_a_curved_patch(height, expected):
    pts = grid(height)
    down = observed.cup_frames(np.array([[0.0, 0.0, -1.0]]))
    flat, rough = observed_features.quadric_ring_flatness(
        pts, np.array([[0.0, 0.0, 0.03]]), down, 0.0075, 0.011)
    assert flat[0] == pytest.approx(expected, abs=5e-5)
    assert rough[0] < 1e-6


def test_too_few_points_give_nan():
    flat, rough = observed_features.quadric_ring_flatness(
        np.zeros((5, 3)), np.zeros((1, 3)), np.eye(3)[None], 0.0075, 0.011)
    assert np.isnan(flat[0]) and np.isnan(rough[0])
