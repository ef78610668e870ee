"""grasp_quality.boosted and .jaw_rerank: the trees, their fit, and the rerank in evaluation."""

from dataclasses import replace
import json
import pathlib

from grasp_quality import boosted, jaw_rerank
from grasp_quality.calibration import roc_auc
from grasp_quality.evaluate import evaluate_observed_scene, QualityParams
from grasp_quality.observed import Candidates
from grasp_quality.scene import ObservedObject
import numpy as np
import pytest

RESULTS = pathlib.Path(__file__).resolve().parents[4] / 'docs' / 'results'
FIT_ROWS = RESULTS / 'grasp_calibration_points10' / 'diagnosis' / 'fit_grasps_2760_3059_cone20.csv'


def xor_rows(n=2000, seed=0):
    """Outcomes that only an interaction explains: success when x0 and x1 agree in sign."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, 3))
    y = (rng.random(n) < np.where(x[:, 0] * x[:, 1] > 0, 0.9, 0.1)).astype(int)
    return x, y


def reference_log_odds(model, row):
    """One row down every tree by hand (the slow reading of the model's dict)."""
    bins = [0 if np.isnan(v) else 1 + int(np.searchsorted(model['edges'][j], v, 'left'))
            for j, v in enumerate(row)]
    total = model['base']
    for feats, cuts, leaves in zip(model['feature'], model['cut'], model['leaf']):
        node = 0
        for _ in range(model['depth']):
            node = 2 * node + 1 + int(bins[feats[node]] > cuts[node])
        total += leaves[node - (2 ** model['depth'] - 1)]
    return total


def test_trees_learn_an_interaction_a_single_feature_cannot_rank():
    x, y = xor_rows()
    model = boosted.fit(x[:1500], y[:1500], ('a', 'b', 'c'), rounds=100)
    p = boosted.probability(model, x[1500:])
    assert roc_auc(p, y[1500:]) > 0.85
    squashed = 1 / (1 + np.exp(-x[1500:]))
    assert max(max(roc_auc(squashed[:, j], y[1500:]), 1 - roc_auc(squashed[:, j], y[1500:]))
               for j in range(3)) < 0.6
    assert ((p > 0) & (p < 1)).all()


def test_the_vectorised_trees_read_the_model_as_written_nan_going_left():
    x, y = xor_rows(600, seed=1)
    x[::7, 1] = np.nan
    model = boosted.fit(x, y, ('a', 'b', 'c'), rounds=20, depth=3)
    rows = np.vstack([x[:25], [[np.nan, np.nan, np.nan], [1e9, -1e9, 0.0]]])
    got = boosted.log_odds(model, rows)
    assert got == pytest.approx([reference_log_odds(model, r) for r in rows], abs=1e-12)
    # The model is plain JSON and reads back to the same predictions.
    again = json.loads(json.dumps(model))
    assert boosted.log_odds(again, rows) == pytest.approx(got, abs=0)
    assert boosted.log_odds(boosted.prepared(model), rows) == pytest.approx(got, abs=0)


def test_same_rows_same_trees():
    x, y = xor_rows(500)
    names = ('a', 'b', 'c')
    assert boosted.fit(x, y, names, rounds=10) == boosted.fit(x, y, names, rounds=10)


@pytest.mark.parametrize('x, y, match', [
    (np.zeros((4, 2)), [0, 1, 0, 1], 'expected x'),
    (np.zeros((4, 3)), [0, 1, 0], 'expected x'),
    (np.zeros((4, 3)), [1, 1, 1, 1], 'both present'),
    (np.zeros((4, 3)), [0, 2, 0, 1], 'both present'),
])
def test_fit_refuses_rows_it_cannot_learn_from(x, y, match):
    with pytest.raises(ValueError, match=match):
        boosted.fit(x, y, ('a', 'b', 'c'))


def test_predicting_with_the_wrong_number_of_inputs_is_refused():
    x, y = xor_rows(200)
    model = boosted.fit(x, y, ('a', 'b', 'c'), rounds=2)
    with pytest.raises(ValueError, match=r'\(n, 3\)'):
        boosted.probability(model, np.zeros((2, 4)))


def test_the_committed_model_is_what_the_fit_makes_from_the_committed_rows(tmp_path):
    out = tmp_path / 'model.json'
    assert jaw_rerank.main(['fit', '--csv', str(FIT_ROWS), '--out', str(out)]) == 0
    served = json.loads(jaw_rerank.MODEL_PATH.read_text())
    assert json.loads(out.read_text()) == served
    # make study writes the model into its results folder; the package serves this copy.
    assert json.loads((RESULTS / 'grasp_calibration_points12' / 'jaw_rerank.json'
                       ).read_text()) == served
    assert tuple(jaw_rerank.default_model()['features']) == jaw_rerank.INPUTS


def test_a_model_over_other_inputs_is_refused():
    with pytest.raises(ValueError, match='jaw rerank model'):
        jaw_rerank.check_model({'features': ['quality']})


def top(cx, cy, sx, sy, z, spacing=0.001):
    x, y = np.meshgrid(np.arange(cx - sx / 2 + 1e-4, cx + sx / 2, spacing),
                       np.arange(cy - sy / 2 + 1e-4, cy + sy / 2, spacing))
    return np.column_stack([x.ravel(), y.ravel(), np.full(x.size, z)])


SCENE = [ObservedObject(top(-0.08, 0.0, 0.03, 0.04, 0.04), 3),
         ObservedObject(top(0.06, 0.05, 0.02, 0.06, 0.03), 5)]


def test_the_best_jaw_grasp_is_the_refined_candidate_the_trees_rate_highest():
    from grasp_quality.evaluate import observed_object_grasps
    from grasp_quality.heightmap import HeightMap
    p = replace(QualityParams(), jaw_rerank=True)
    on = evaluate_observed_scene(SCENE, None, params=p, rng=np.random.default_rng(4))
    off = evaluate_observed_scene(SCENE, None, params=replace(p, jaw_rerank=False),
                                  rng=np.random.default_rng(4))
    # Same candidates and robust qualities (the same streams); by hand for each object:
    hm = HeightMap([o.points for o in SCENE], None, (0.4, 0.3, 0.1), p.heightmap)
    masses, coms = hm.mass_properties(2, p.density)
    streams = np.random.default_rng(4).spawn(2)
    for k, (obj, stream) in enumerate(zip(SCENE, streams)):
        jaw, q, *_ = observed_object_grasps(hm, k, masses[k], coms[k], p, stream)
        rows, prob = jaw_rerank.rerank(hm, k, jaw, q, p.refine_count, p.jaw, masses[k],
                                       coms[k], jaw_rerank.default_model())
        assert 0 < len(rows) <= p.refine_count and (q[rows] > 0).all()
        assert set(rows) == set(np.flatnonzero(q > 0))
        best = next(g for g in on.best_grasps
                    if g.kind == 'parallel_jaw' and g.object_id == obj.object_id)
        i = rows[int(np.argmax(prob))]
        assert best.quality == pytest.approx(prob.max(), abs=1e-12)
        assert best.position == pytest.approx(jaw.positions[i], abs=0)
        assert on.objects[k].q_jaw == pytest.approx(prob.max(), abs=1e-12)
    # On by default (points13); suction is untouched either way.
    assert QualityParams().jaw_rerank
    cups = [(g.object_id, g.quality) for g in on.best_grasps if g.kind == 'suction']
    assert cups == [(g.object_id, g.quality) for g in off.best_grasps if g.kind == 'suction']


def test_rerank_of_no_candidate_above_zero_is_empty():
    c = Candidates(np.zeros((3, 3)), np.tile(np.eye(3), (3, 1, 1)), np.zeros(3))
    rows, prob = jaw_rerank.rerank(None, 0, c, np.zeros(3), 5, None, 0.1, np.zeros(3),
                                   jaw_rerank.default_model())
    assert len(rows) == 0 and len(prob) == 0
