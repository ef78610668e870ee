"""The lookahead policies (push_lookahead.policies), served through push_planner's registry."""

import numpy as np
from push_lookahead import policies
from push_lookahead.forward_model import prism_hulls
from push_planner.candidates import PlanContext
from push_planner.clearance import translation_clearance
from push_planner.policies import plan_push, PushPlan
from push_planner.registry import GROUP, installed_policies, load_policy
from push_planner.scene import BinGeometry, object_from_mesh, PlannerConfig, Scene, SceneObject
import pytest
import trimesh

BIN = BinGeometry((0.40, 0.30, 0.10))
CONFIG = PlannerConfig()


def prism_box(obj_id, x, y, half=0.02, height=0.04):
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    return SceneObject(id=obj_id, centroid=[x, y, height / 2], footprint=corners + [x, y],
                       height=height)


def sphere(obj_id, x, y, radius=0.015):
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=radius)
    mesh.apply_translation([x, y, radius])
    return object_from_mesh(obj_id, mesh)


def touching_three():
    """Three 48 mm balls in an L, 0.5 mm apart: no suction seal on a ball's curve, and
    the 50 mm jaws barely fit around one, worse next to a neighbour (predicted Q_o* 0.75
    with the calibrated noise; 30 mm balls are graspable among neighbours, 0.875, and
    every push would predict the same), so the candidate pushes predict different
    qualities (0.75 or 0.8125)."""
    r, gap = 0.024, 0.0485
    return Scene((sphere(0, 0.0, 0.0, r), sphere(1, gap, 0.0, r), sphere(2, 0.0, gap, r)), BIN)


def _best_first(values):
    """Index of the first maximum (the policies keep the first of equal predictions)."""
    values = np.asarray(values)
    return int(np.flatnonzero(values >= values.max() - 1e-12)[0])


def test_declared_as_plugins_of_push_planner():
    entries = {e.name: e.value for e in policies_entry_points()}
    assert entries == {'sim_lookahead': 'push_lookahead.policies:sim_lookahead',
                       'quality_lookahead': 'push_lookahead.policies:quality_lookahead'}
    assert {'sim_lookahead', 'quality_lookahead'} <= set(installed_policies())
    assert load_policy('sim_lookahead') is policies.sim_lookahead
    assert load_policy('quality_lookahead') is policies.quality_lookahead


def policies_entry_points():
    from importlib import metadata
    return [e for e in metadata.entry_points(group=GROUP)
            if e.dist.name.replace('-', '_') == 'push_lookahead']


@pytest.mark.slow_physics
def test_sim_lookahead_keeps_the_candidate_with_the_best_mean_predicted_quality():
    scene = touching_three()
    push = plan_push(scene, 'sim_lookahead', CONFIG, np.random.default_rng(0))
    assert isinstance(push, PushPlan) and push.policy == 'sim_lookahead'
    assert np.all(np.abs(push.end[:2]) <= BIN.half_extents)
    # Every candidate (same rng: quasi_random draws the same push), predicted again by
    # the same model over the friction ensemble: the push is the first best of them,
    # to the last bit (predictions are deterministic).
    candidates = policies.lookahead_candidates(
        PlanContext(scene, CONFIG), np.random.default_rng(0), policies.SIM_LOOKAHEAD_POLICIES,
        policies.SIM_LOOKAHEAD_TOP)
    model = policies.shared_forward_model()
    model.load(scene, CONFIG.pusher)
    means = [np.mean([policies.simulated_quality(scene, model.predict(c.start, c.end, mu))
                      for mu in policies.SIM_LOOKAHEAD_FRICTIONS]) for c in candidates]
    assert len(set(means)) > 1                      # the choice matters
    best = candidates[_best_first(means)]
    np.testing.assert_array_equal(push.start, best.start)
    np.testing.assert_array_equal(push.end, best.end)
    assert push.object_id == best.object_id
    assert push.score == max(means)
    # The pieces a study reuses are that computation: the same pool, scores and choice.
    pool = policies.sim_lookahead_candidates(PlanContext(scene, CONFIG),
                                             np.random.default_rng(0))
    assert [(p.start.tolist(), p.end.tolist()) for p in pool] == \
        [(c.start.tolist(), c.end.tolist()) for c in candidates]
    scores = policies.sim_lookahead_scores(scene, CONFIG.pusher, pool)
    assert scores == [float(m) for m in means]
    assert policies.best_index(scores) == _best_first(means)
    # The scene as it is predicts worse than the chosen push: the push is worth making.
    still = policies.simulated_quality(scene, np.tile(np.eye(4), (3, 1, 1)))
    assert push.score > still


def test_sim_lookahead_plans_on_segmented_objects_without_meshes():
    scene = Scene((prism_box(0, 0.0, 0.0), prism_box(1, 0.041, 0.0)), BIN)
    push = plan_push(scene, 'sim_lookahead', CONFIG, np.random.default_rng(0))
    assert isinstance(push, PushPlan) and push.object_id in (0, 1)
    assert 0.0 <= push.score <= 1.0


def test_quality_lookahead_picks_the_push_with_the_best_predicted_quality():
    scene = touching_three()
    push = plan_push(scene, 'quality_lookahead', CONFIG, np.random.default_rng(0))
    assert isinstance(push, PushPlan) and push.policy == 'quality_lookahead'
    assert np.all(np.abs(push.end[:2]) <= scene.bin.half_extents)
    # Its prediction: the target alone, translated along the push by its travel (the
    # push less the approach) or until contact, whichever is shorter.
    candidates = policies.lookahead_candidates(
        PlanContext(scene, CONFIG), np.random.default_rng(0), policies.LOOKAHEAD_POLICIES,
        policies.LOOKAHEAD_TOP)
    footprints = [o.footprint for o in scene.objects]
    predicted = []
    for c in candidates:
        row = scene.ids.index(c.object_id)
        room = translation_clearance(footprints, row, BIN.half_extents, c.direction[None])[0]
        travel = np.linalg.norm(c.end[:2] - c.start[:2]) - CONFIG.approach_clearance
        predicted.append(policies.predicted_quality(scene, row,
                                                    c.direction * min(room, travel)))
    assert len(set(predicted)) > 1                  # the choice matters
    best = candidates[_best_first(predicted)]
    np.testing.assert_array_equal(push.start, best.start)
    np.testing.assert_array_equal(push.end, best.end)
    # The known answers of touching_three (grasps within the driver's 10 deg): the best push
    # predicts 0.75 and the policy reports it; the scene as it is (no object moved) 0.625.
    assert max(predicted) == pytest.approx(0.75, abs=1e-9)
    assert push.score == pytest.approx(0.75, abs=1e-9)
    assert policies.predicted_quality(scene, 0, np.zeros(2)) == pytest.approx(0.625, abs=1e-9)


def test_quality_lookahead_plans_on_segmented_objects_as_footprint_prisms():
    # What planner_node receives from segmentation: footprints and heights, no meshes.
    flat = Scene((prism_box(0, 0.0, 0.0), prism_box(1, 0.041, 0.0)), BIN)
    push = plan_push(flat, 'quality_lookahead', CONFIG, np.random.default_rng(0))
    assert isinstance(push, PushPlan) and push.policy == 'quality_lookahead'
    assert push.object_id in (0, 1) and 0.0 <= push.score <= 1.0
    # Its prediction is the prisms' Q_o* with the target moved, as sim_lookahead's meshes.
    hulls = prism_hulls(flat)
    row = flat.ids.index(push.object_id)
    moved = np.repeat(np.eye(4)[None], 2, axis=0)
    shift = np.array([0.01, 0.0])
    moved[row, :2, 3] = shift
    assert policies.predicted_quality(flat, row, shift, hulls=hulls) == pytest.approx(
        policies.simulated_quality(flat, moved, hulls=hulls), abs=1e-9)


class _Clock:
    """time.monotonic for the lookahead: one second per call."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        self.now += 1.0
        return self.now


def test_a_lookahead_out_of_budget_keeps_what_it_predicted_and_says_so(monkeypatch):
    """sim_lookahead with a 4.5 s budget on a clock that moves 1 s per look: the first
    candidate's three frictions are predicted, the rest are left out; the plan is the
    first candidate's and its note says 1 of n; with 0.5 s nothing is predicted: a
    failure naming the budget."""
    from dataclasses import replace
    scene = Scene((prism_box(0, 0.0, 0.0), prism_box(1, 0.041, 0.0)), BIN)
    config = replace(CONFIG, lookahead_budget=4.5)
    plans = policies.sim_lookahead_candidates(PlanContext(scene, config),
                                              np.random.default_rng(0))
    assert len(plans) > 1
    monkeypatch.setattr(policies.time, 'monotonic', _Clock())
    push = plan_push(scene, 'sim_lookahead', config, np.random.default_rng(0))
    assert isinstance(push, PushPlan)
    np.testing.assert_array_equal(push.start, plans[0].start)
    assert push.note == (f'1 of {len(plans)} candidates predicted within lookahead_budget '
                         '4.5 s')
    monkeypatch.setattr(policies.time, 'monotonic', _Clock())
    failure = plan_push(scene, 'sim_lookahead', replace(CONFIG, lookahead_budget=0.5),
                        np.random.default_rng(0))
    assert failure.reason == (f'sim_lookahead: no candidate predicted within '
                              f'lookahead_budget 0.5 s ({len(plans)} candidates, 2 objects)')
    # quality_lookahead: one look per candidate (budget from 1 s: looks at 2 and 3 s run).
    monkeypatch.setattr(policies.time, 'monotonic', _Clock())
    push = plan_push(scene, 'quality_lookahead', replace(CONFIG, lookahead_budget=2.5),
                     np.random.default_rng(0))
    assert isinstance(push, PushPlan) and push.note.startswith('2 of ')
    # No budget (the studies'): every candidate, no note.
    assert plan_push(scene, 'sim_lookahead', CONFIG, np.random.default_rng(0)).note == ''
    with pytest.raises(ValueError, match='lookahead_budget > 0'):
        replace(CONFIG, lookahead_budget=0.0)
