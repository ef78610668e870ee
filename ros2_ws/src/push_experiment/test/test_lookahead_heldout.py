"""The held-out outcome world and the pre-registered sim_lookahead study (issue 14, item 4)."""

import csv
import json
import math

import numpy as np
from push_experiment import lookahead_heldout as lh
from push_experiment.heldout_world import (HeldoutCell, HeldoutDynamics, HeldoutStudyWorld,
                                           object_dynamics)
from push_experiment.rollout import render_points, scene_from_ground_truth, StudyWorld
import pybullet
import pytest
from scipy import stats

TIMING = ('plan_ms_sim_lookahead', 'plan_ms_boundary_shear', 'seconds')


def _dynamics_of(client: int, body: int) -> tuple:
    info = pybullet.getDynamicsInfo(body, -1, physicsClientId=client)
    return info[0], tuple(info[2]), info[1], info[5]        # mass, inertia, friction, rest.


def test_drawn_dynamics_are_applied_per_object_seeded_and_survive_restore():
    world = HeldoutStudyWorld(lh.study_config('state', tiny=True), HeldoutDynamics(seed=11))
    nominal = StudyWorld(lh.study_config('state', tiny=True))
    try:
        cell = world.cell
        assert isinstance(cell, HeldoutCell)
        state = cell.load_heap(5, 5)
        assert len(state.objects) >= 4
        nominal.cell.restore(state)
        masses = []
        for obj in state.objects:
            draw = object_dynamics(HeldoutDynamics(seed=11), state.seed, obj.id)
            assert 0.3 <= draw['friction'] <= 1.0 and 0.0 <= draw['restitution'] <= 0.5
            assert 1 / 3 <= draw['mass_scale'] <= 3.0
            mass, inertia, friction, restitution = _dynamics_of(cell.client,
                                                                cell.bodies[obj.id])
            nom_mass, nom_inertia, nom_friction, nom_rest = _dynamics_of(
                nominal.cell.client, nominal.cell.bodies[obj.id])
            # (the URDF holds the nominal mass to 6 digits)
            assert mass == pytest.approx(max(nom_mass * draw['mass_scale'], 0.005), rel=1e-5)
            assert mass == pytest.approx(cell.drawn[obj.id]['mass'], rel=1e-12)
            assert np.allclose(inertia, np.array(nom_inertia) * mass / nom_mass, rtol=1e-6)
            assert friction == pytest.approx(draw['friction'], abs=1e-12)
            assert restitution == pytest.approx(draw['restitution'], abs=1e-12)
            assert nom_friction == pytest.approx(state.friction) and nom_rest == 0.0
            masses.append(mass)
        drawn = [cell.drawn[o.id] for o in state.objects]
        for key in ('friction', 'mass_scale', 'restitution'):
            assert len({d[key] for d in drawn}) == len(drawn)        # differ per object
        bin_rest = pybullet.getDynamicsInfo(cell.bin_body, -1, physicsClientId=cell.client)[5]
        assert bin_rest == 1.0
        # the study's ground truth (and so its quality metric) sees the drawn masses
        truth = cell.ground_truth(with_touches=False)
        assert [o.mass for o in truth] == pytest.approx(masses, rel=1e-12)
        # the draws are a function of (dynamics seed, heap seed, object id) only
        cell.restore(nominal.cell.state())
        assert cell.drawn == {o.id: d for o, d in zip(state.objects, drawn)}
        other = object_dynamics(HeldoutDynamics(seed=12), state.seed, state.objects[0].id)
        assert other != object_dynamics(HeldoutDynamics(seed=11), state.seed,
                                        state.objects[0].id)
        assert object_dynamics(HeldoutDynamics(seed=11), state.seed + 1, 0) != \
            object_dynamics(HeldoutDynamics(seed=11), state.seed, 0)
    finally:
        world.close()
        nominal.close()


def test_the_planner_and_its_forward_model_do_not_see_the_draws():
    from push_lookahead.forward_model import PushForwardModel
    from push_planner.scene import PusherGeometry
    config = lh.study_config('cloud', tiny=True)
    world = HeldoutStudyWorld(config, HeldoutDynamics(seed=3))
    nominal = StudyWorld(config)
    model_a, model_b = PushForwardModel(), PushForwardModel()
    try:
        state = world.cell.load_heap(8, 5)
        world.cell.restore(state)
        nominal.cell.restore(state)
        held = world.cell.ground_truth(with_touches=False)
        nom = nominal.cell.ground_truth(with_touches=False)
        assert [o.mass for o in held] != pytest.approx([o.mass for o in nom])
        scene_h = scene_from_ground_truth(held, state.bin_size)
        scene_n = scene_from_ground_truth(nom, state.bin_size)
        for a, b in zip(scene_h.objects, scene_n.objects):
            assert a.id == b.id and np.array_equal(a.centroid, b.centroid)
            assert np.array_equal(a.footprint, b.footprint) and a.height == b.height
            assert np.array_equal(a.mesh.vertices, b.mesh.vertices)
        pose = tuple(world.cell.sensor_to_bin)
        assert np.array_equal(render_points(world.cell, pose, config, [1, 2]),
                              render_points(nominal.cell, pose, config, [1, 2]),
                              equal_nan=True)
        model_a.load(scene_h, PusherGeometry())
        model_b.load(scene_n, PusherGeometry())
        drawn = world.cell.drawn
        for obj, body_a, body_b in zip(scene_h.objects, model_a.bodies, model_b.bodies):
            dyn_a = _dynamics_of(model_a.client, body_a)
            assert dyn_a == _dynamics_of(model_b.client, body_b)
            mass, _, friction, restitution = dyn_a
            assert mass != pytest.approx(drawn[obj.id]['mass'], rel=1e-3)
            assert friction == model_a.params.friction and restitution == 0.0
    finally:
        for m in (model_a, model_b):
            m.close()
        world.close()
        nominal.close()


def _strip(rows: list) -> list:
    return [{k: v for k, v in r.items() if k not in TIMING} for r in rows]


def _read(path: str) -> list:
    with open(path, newline='') as f:
        return list(csv.DictReader(f))


@pytest.mark.slow_physics
def test_two_tiny_heaps_rerun_identically_and_the_arms_are_the_pool_s(tmp_path):
    from push_experiment.rollout import planner_config, policy_key
    from push_planner.policies import plan_push
    a, b = str(tmp_path / 'a'), str(tmp_path / 'b')
    summary = lh.run(2, 4, ('cloud', 'state'), a, tiny=True)
    lh.run(1, 7, ('state',), str(tmp_path / 'other'), tiny=True)   # another seed between
    assert lh._WORLD.cell.dynamics.seed == 7
    lh.run(2, 4, ('state', 'cloud'), b, tiny=True)
    assert lh._WORLD.cell.dynamics.seed == 4
    rows_a, rows_b = _read(f'{a}/rows.csv'), _read(f'{b}/rows.csv')
    assert len(rows_a) == 4 and _strip(rows_a) == _strip(rows_b)
    assert _read(f'{a}/candidates.csv') == _read(f'{b}/candidates.csv')
    assert json.load(open(f'{a}/summary.json')) == json.load(open(f'{b}/summary.json'))
    assert summary['inputs']['cloud']['n'] == summary['inputs']['state']['n'] == 2
    cands = _read(f'{a}/candidates.csv')
    for row in rows_a:
        mine = [c for c in cands if c['heap_id'] == row['heap_id']
                and c['input'] == row['input']]
        assert len(mine) == int(row['n_candidates']) >= 1
        gains = [float(c['overall_gain']) for c in mine]
        for arm, column in (('sim_lookahead', 'sim_lookahead_index'),
                            ('random_candidate', 'random_index'), ('oracle', 'oracle_index')):
            assert float(row[f'gain_{arm}']) == gains[int(row[column])]
        assert float(row['gain_oracle']) == max(gains)
        predicted = [float(c['predicted']) for c in mine]
        assert int(row['sim_lookahead_index']) == int(np.argmax(predicted))
        if int(row['boundary_shear_index']) >= 0:     # the same push executed twice
            assert gains[int(row['boundary_shear_index'])] == \
                float(row['gain_boundary_shear'])
    # the choice is the registered policy's, on the same scene with the study's generator
    heap = json.load(open(f'{a}/heaps/heap_000000.json'))
    world = HeldoutStudyWorld(lh.study_config('state', tiny=True), HeldoutDynamics(seed=4))
    try:
        from push_experiment.dataset import Scenario
        scenario = Scenario.from_dict(heap['scenario'])
        world.cell.restore(scenario.state)
        scene = scene_from_ground_truth(world.cell.ground_truth(with_touches=False),
                                        scenario.state.bin_size)
        config = lh.study_config('state', tiny=True)
        push = plan_push(scene, 'sim_lookahead', planner_config(config, 0),
                         np.random.default_rng([scenario.seed, policy_key('sim_lookahead')]))
        row = next(r for r in heap['rows'] if r['input'] == 'state')
        chosen = next(c for c in heap['candidates'] if c['input'] == 'state'
                      and c['index'] == row['sim_lookahead_index'])
        assert push.start[:2].tolist() == [chosen['push_start_x'], chosen['push_start_y']]
        assert push.score == row['sim_lookahead_predicted']
    finally:
        world.close()


def _rows(input_: str, sim, shear, rand, oracle) -> list:
    return [{'input': input_, 'heap_id': i, 'gain_sim_lookahead': s,
             'gain_boundary_shear': b, 'gain_random_candidate': r, 'gain_oracle': o}
            for i, (s, b, r, o) in enumerate(zip(sim, shear, rand, oracle))]


def test_summary_known_answers():
    sim = [0.25, 0.5, 0.0, 0.125, 0.375]
    shear = [0.0, 0.25, 0.0, 0.125, 0.0]
    rows = _rows('state', sim, shear, [0.0] * 5, [0.5] * 5)
    rows += _rows('cloud', [0.1] * 4, [0.0] * 4, [0.05] * 4, [0.2] * 4)
    out = lh.summarize(rows, seed=9, resamples=2000)
    state, cloud = out['inputs']['state'], out['inputs']['cloud']
    assert state['n'] == 5 and cloud['n'] == 4
    assert state['mean_gain_sim_lookahead'] == pytest.approx(0.25)
    assert state['mean_gain_boundary_shear'] == pytest.approx(0.075)
    assert state['mean_gain_random_candidate'] == 0.0 and state['mean_gain_oracle'] == 0.5
    diff = state['sim_lookahead_minus_boundary_shear']
    assert diff['mean'] == pytest.approx(0.175)
    ref = stats.ttest_rel(sim, shear, alternative='greater')
    assert diff['t'] == pytest.approx(ref.statistic) and diff['p_one_sided'] == \
        pytest.approx(ref.pvalue)
    lo, hi = diff['ci95']
    assert 0.0 <= lo < 0.175 < hi <= 0.375                 # inside the range of the diffs
    assert state['oracle_minus_sim_lookahead'] == pytest.approx(0.25)
    assert state['sim_lookahead_minus_random_candidate'] == pytest.approx(0.25)
    sub = cloud['oracle_improvable']
    assert sub['n'] == 4 and sub['mean_gain_oracle'] == pytest.approx(0.2)
    assert sub['sim_lookahead_minus_boundary_shear_ci95'] == pytest.approx([0.1, 0.1])
    none = lh.summarize(_rows('state', [0.0], [0.0], [0.0], [0.0]) * 2, seed=1, resamples=10)
    assert none['inputs']['state']['oracle_improvable']['n'] == 0
    # a constant difference: CI is that constant, p = 0 (one-sided, positive)
    c = cloud['sim_lookahead_minus_boundary_shear']
    assert c['mean'] == pytest.approx(0.1) and c['ci95'] == pytest.approx([0.1, 0.1])
    assert c['p_one_sided'] == 0.0 and c['significant']
    assert out['hypothesis_supported_on_both_inputs'] == bool(diff['p_one_sided'] < 0.05)
    assert lh.summarize(rows, seed=9, resamples=2000) == out        # seeded
    # a single input cannot support the two-input hypothesis
    assert not lh.summarize(rows[5:], seed=9, resamples=100)[
        'hypothesis_supported_on_both_inputs']


def test_bootstrap_ci_is_a_ci_of_the_mean():
    rng = np.random.default_rng(0)
    d = rng.normal(0.05, 0.2, 400)
    lo, hi = lh.paired_bootstrap_ci(d, 1)
    half = 1.96 * d.std(ddof=1) / math.sqrt(d.size)
    assert lo == pytest.approx(d.mean() - half, abs=0.15 * half)
    assert hi == pytest.approx(d.mean() + half, abs=0.15 * half)
    assert lh.paired_bootstrap_ci(d, 1) == (lo, hi)                 # seeded
    assert lh.paired_bootstrap_ci(d, 2) != (lo, hi)


def test_summarize_only_reads_rows_csv(tmp_path):
    rows = _rows('cloud', [0.1, 0.3, 0.2], [0.0, 0.1, 0.3], [0.0] * 3, [0.3] * 3)
    for r in rows:
        r.update({k: '' for k in lh.ROW_COLUMNS if k not in r})
    lh._write_csv(str(tmp_path / 'rows.csv'), rows, lh.ROW_COLUMNS)
    assert lh.main(['--seed', '5', '--out', str(tmp_path), '--summarize-only']) == 0
    got = json.load(open(tmp_path / 'summary.json'))
    assert got == json.loads(json.dumps(lh.summarize(rows, 5)))
    assert list(got['inputs']) == ['cloud']
