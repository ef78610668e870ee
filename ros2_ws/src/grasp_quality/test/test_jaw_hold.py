"""grasp_quality.jaw_hold: the jaws' hold model on observed points."""

from grasp_quality import jaw_hold, observed, observed_features
from grasp_quality.evaluate import QualityParams
from grasp_quality.heightmap import HeightMap
from grasp_quality.jaw_hold import hold_features, hold_probability, JawHoldModel
from grasp_quality.synthetic import height_grid as grid
from grasp_quality.synthetic import lying_cylinder_top as lying_cylinder
import numpy as np
import pytest

JAW = QualityParams().jaw


def test_a_deep_pinch_on_a_box_holds_better_than_one_on_a_cylinders_rim():
    box = HeightMap([grid(lambda x, y: 0.03 + 0 * x)], None, (0.4, 0.3, 0.1))
    cyl = HeightMap([grid(lying_cylinder(0.015))], None, (0.4, 0.3, 0.1))
    axis = np.array([[1.0, 0.0]] * 3)
    centres = np.array([[0.0, 0.0, 0.011], [0.0, 0.0, 0.025], [0.0, 0.1, 0.011]])
    f_box = hold_features(box, 0, centres, axis, JAW)
    # 30 mm of points at any height below the top; 19 and 5 mm below it; off the box.
    assert f_box[:2, 0] == pytest.approx([0.03, 0.03], abs=0.0021)
    assert f_box[:2, 1] == pytest.approx([0.019, 0.005], abs=1e-6)
    assert f_box[:2, 2] == pytest.approx([0.03, 0.03], abs=1e-6)
    assert f_box[2, 0] == 0.0 and np.isnan(f_box[2, 1:]).all()
    f_cyl = hold_features(cyl, 0, centres[1:2], axis[:1], JAW)
    # Above z = 25 mm the lying cylinder's top is 2 sqrt(15^2 - 10^2) mm wide.
    assert f_cyl[0, 0] == pytest.approx(2 * np.sqrt(0.015 ** 2 - 0.01 ** 2), abs=0.0021)
    p = hold_probability([1.0, 1.0, 1.0], f_box)
    assert p[0] > p[1] > 0.0 and p[2] == 0.0
    assert hold_probability([1.0], f_cyl)[0] < p[1]


def test_the_features_are_the_logged_diagnostics():
    pts = grid(lying_cylinder(0.015))
    hm = HeightMap([pts], None, (0.4, 0.3, 0.1))
    rng = np.random.default_rng(3)
    axis = rng.normal(size=(20, 2))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    centres = np.column_stack([rng.uniform(-0.01, 0.01, (20, 2)), rng.uniform(0.011, 0.03, 20)])
    grasps = observed.Candidates(centres, observed.jaw_frames(axis), np.full(20, 0.03))
    logged = observed_features.jaw_features(hm, 0, grasps, JAW, 0.05, np.zeros(3))
    f = hold_features(hm, 0, centres, axis, JAW)
    for k, name in enumerate(jaw_hold.HOLD_FEATURES):
        np.testing.assert_allclose(f[:, k], logged[name], atol=1e-12)


def test_the_probability_rises_with_the_robust_quality_and_no_closure_is_zero():
    f = np.tile([0.03, 0.015, 0.03], (4, 1))
    p = hold_probability([0.0, 0.25, 0.5, 1.0], f)
    assert p[0] == 0.0 and np.all(np.diff(p) > 0.0)
    m = jaw_hold.JAW_HOLD_MODEL
    z = m.intercept + np.dot(m.weights, f[0])
    assert p[3] == pytest.approx(1.0 / (1.0 + np.exp(-z)), abs=1e-12)
    assert p[1] == pytest.approx(1.0 / (1.0 + np.exp(-(z + m.log_quality * np.log(0.25)))))


@pytest.mark.parametrize('kwargs, match', [
    ({'intercept': 0.0, 'log_quality': 1.0, 'weights': (1.0, 2.0)}, '3 weights'),
    ({'intercept': np.nan, 'log_quality': 1.0, 'weights': (1.0, 2.0, 3.0)}, 'finite'),
    ({'intercept': 0.0, 'log_quality': -1.0, 'weights': (1.0, 2.0, 3.0)}, 'log_quality > 0'),
])
def test_bad_models_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        JawHoldModel(**kwargs)


def test_mismatched_centres_and_axes_are_refused():
    hm = HeightMap([grid(lambda x, y: 0.03 + 0 * x)], None, (0.4, 0.3, 0.1))
    with pytest.raises(ValueError, match='an axis per centre, got 1 for 2'):
        hold_features(hm, 0, np.zeros((2, 3)), np.array([[1.0, 0.0]]), JAW)
