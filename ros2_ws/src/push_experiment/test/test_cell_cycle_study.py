"""The cell-cycle study: the summary and bootstrap on hand-made records (known answers),
the modes, the node defaults it reads, and the same numbers for the same seed."""

import json

import numpy as np
from push_experiment import cell_cycle_study as study
from push_experiment.cycle_summary import bootstrap_indices, paired_difference, summarize
import pytest


def record(heap, mode, picks, actions, objects, error=''):
    return {'heap_id': heap, 'mode': mode, 'picks': picks, 'actions': actions,
            'objects_start': objects, 'error': error}


RECORDS = [record(0, 'grasp_only', 2, 4, 4), record(0, 'threshold:p', 3, 5, 4),
           record(1, 'grasp_only', 0, 1, 5), record(1, 'threshold:p', 5, 8, 5),
           # heap 2 failed in one mode: left out of every mode and of the pairs
           record(2, 'grasp_only', 6, 6, 6), record(2, 'threshold:p', 0, 0, 6, 'boom')]


def test_summary_known_answers():
    s = summarize(RECORDS, ['grasp_only', 'threshold:p'], resamples=2000, seed=1)
    assert s['heaps'] == 2 and list(s['paired']) == ['threshold:p']
    g, t = s['modes']['grasp_only'], s['modes']['threshold:p']
    # total picks / total actions; mean of picks / objects; mean actions
    assert g == pytest.approx({'picks_per_action': 2 / 5, 'cleared_fraction': 0.25,
                               'mean_actions': 2.5})
    assert t == pytest.approx({'picks_per_action': 8 / 13,
                               'cleared_fraction': (3 / 4 + 1) / 2, 'mean_actions': 6.5})
    d = s['paired']['threshold:p']
    assert d['picks_per_action']['mean'] == pytest.approx(8 / 13 - 2 / 5)
    assert d['cleared_fraction']['mean'] == pytest.approx(0.875 - 0.25)
    # Two heaps: a resample is (0, 0), (1, 1) or mixed; the cleared-fraction differences
    # are 0.25 and 1.0 per heap, so the interval spans exactly [0.25, 1.0].
    assert d['cleared_fraction']['ci95'] == pytest.approx([0.25, 1.0])
    lo, hi = d['picks_per_action']['ci95']
    assert lo == pytest.approx(3 / 5 - 2 / 4) and hi == pytest.approx(5 / 8 - 0 / 1)
    again = summarize(list(reversed(RECORDS)), ['grasp_only', 'threshold:p'],
                      resamples=2000, seed=1)
    assert json.dumps(again) == json.dumps(s)     # same seed, same numbers, any order


def test_paired_bootstrap_of_identical_modes_is_zero_and_a_constant_shift_is_exact():
    rng = np.random.default_rng(3)
    picks = rng.integers(0, 6, 40).astype(float)
    actions = picks + rng.integers(1, 4, 40)
    objects = np.full(40, 8.0)
    index = bootstrap_indices(40, 500, seed=5)
    same = paired_difference((picks, actions, objects), (picks, actions, objects), index)
    assert same == {'picks_per_action': {'mean': 0.0, 'ci95': [0.0, 0.0]},
                    'cleared_fraction': {'mean': 0.0, 'ci95': [0.0, 0.0]}}
    more = paired_difference((picks + 2, actions + 2, objects), (picks, actions, objects),
                             index)['cleared_fraction']
    assert more['mean'] == pytest.approx(0.25)
    assert more['ci95'] == pytest.approx([0.25, 0.25])
    assert index.shape == (500, 40) and np.array_equal(index, bootstrap_indices(40, 500, 5))
    with pytest.raises(ValueError, match='expected at least one heap'):
        bootstrap_indices(0)
    with pytest.raises(ValueError, match="expected the reference mode 'grasp_only'"):
        summarize(RECORDS, ['threshold:p'])


def test_modes_are_the_node_decisions_and_bad_ones_are_refused():
    from push_cell.params import CycleParams
    assert study.cycle_params_of('grasp_only') == CycleParams(decision='grasp_only')
    assert study.cycle_params_of('threshold:boundary_shear') == CycleParams()
    value = study.cycle_params_of('value:sim_lookahead', max_actions=4)
    assert (value.decision, value.policy, value.max_actions) == ('value', 'sim_lookahead', 4)
    for mode, words in (('push', "expected mode 'grasp_only'"),
                        ('threshold:nope', 'nope'),
                        ('value:boundary_shear', 'predicts Q_o*')):
        with pytest.raises(ValueError, match=words):
            study.cycle_params_of(mode)
    assert study.main(['--heaps', '1', '--modes', 'value:free_space', '--out', '/tmp']) == 2


def test_the_study_uses_the_nodes_defaults():
    """What the study calls in-process is what the nodes compute with by default."""
    from grasp_quality.grasp_quality_node import GraspQualityNodeParams
    from push_perception import sanity
    from push_perception.pipeline import SegmentationConfig
    from push_perception.segmentation_node import SegmentationNodeParams
    from push_planner.planner_node import PlannerNodeParams
    from push_planner.scene import PlannerConfig
    assert study.quality_node_params() == GraspQualityNodeParams().quality_params()
    from grasp_quality.grippers import POINTS_UNCERTAINTY
    assert study.quality_node_params().uncertainty == POINTS_UNCERTAINTY
    assert study.QUALITY_SEED == GraspQualityNodeParams().seed
    # The node plans sim_lookahead in two processes, the study's workers in one each:
    # the same pushes (push_lookahead test_parallel.py); the node bounds the lookahead's
    # time (10 s), the study does not (same seed, same push); everything else is equal.
    from dataclasses import replace
    node = PlannerNodeParams().planner_config()
    assert node.lookahead_workers == 2 and node.lookahead_budget == 10.0
    assert PlannerConfig() == replace(node, lookahead_workers=1,
                                      lookahead_budget=float('inf'))
    assert SegmentationConfig() == SegmentationNodeParams().config
    node_seg = SegmentationNodeParams()
    assert sanity.EmptyRule() == sanity.EmptyRule(
        node_seg.min_floor_points, node_seg.min_floor_coverage, node_seg.min_floor_hole,
        node_seg.min_thin_height)


@pytest.mark.slow_physics
def test_same_seed_same_numbers_on_two_small_heaps():
    modes = ['grasp_only', 'threshold:boundary_shear']
    first = study.run_study(2, 12, modes, overrides={'max_actions': 3})
    assert [(r['heap_id'], r['mode']) for r in first] == [
        (0, modes[0]), (0, modes[1]), (1, modes[0]), (1, modes[1])]
    assert all(not r['error'] and 1 <= r['objects_start'] for r in first), first
    assert all(r['actions'] <= 3 and r['picks'] + r['grasp_failures'] + r['pushes']
               <= r['actions'] for r in first)
    # Heap 1 alone, after heap 0 ran in this process: nothing carries over.
    alone = study.run_study(1, 12, modes, first=1, overrides={'max_actions': 3})

    def numbers(records):
        return [{k: v for k, v in r.items() if k not in ('seconds', 'algorithm1_seconds')}
                for r in records]
    assert numbers(alone) == numbers(first[2:])
    assert numbers(study.run_study(2, 12, modes, overrides={'max_actions': 3})) \
        == numbers(first)


@pytest.mark.slow_physics
def test_a_grasp_no_arm_reaches_is_refused_before_anything_moves(tmp_path):
    from types import SimpleNamespace
    from push_sim.camera import CameraParams
    from push_sim.heap import HeapObject, HeapState
    from push_sim.objects import ObjectSpec
    from push_sim.sim_cell import SimCell, SimConfig
    cell = SimCell(SimConfig(camera=CameraParams(width=96, height=72),
                             cache_dir=str(tmp_path)))
    try:
        box = ObjectSpec('box', 0.05, dims=(0.04, 0.03, 0.05))
        cell.restore(HeapState(seed=0, friction=0.6, bin_size=(0.4, 0.3, 0.1), objects=[
            HeapObject(3, box, np.array([0.17, 0.0, 0.025, 0, 0, 0, 1.0]))]))
        io = study.StudyIO(cell, 0, cell.config.bin.size)
        down_y = np.column_stack([[0, 1.0, 0], [1.0, 0, 0], [0, 0, -1.0]])
        # On the box's top, beyond the workspace the real driver keeps to: the sim's free
        # gripper would lift it; the cell refuses it, and nothing moves.
        outside = SimpleNamespace(kind='suction', position=(0.195, 0.0, 0.05),
                                  rotation=down_y, width=0.0)
        before = cell.state().to_json()
        ok, message = io.grasp(outside)
        assert not ok and message.startswith('grasp refused:') and 'workspace' in message
        assert io.last_grasp is None and io.last_grasp_plan is None
        assert cell.state().to_json() == before
        planned = io.planning_seconds   # the arm's plan is the cell's planning time
        assert planned > 0.0
        io.arm_check = False
        ok, message = io.grasp(outside)
        assert io.last_grasp is not None and io.last_grasp_plan is None, message
        assert cell.state().to_json() != before
        assert io.planning_seconds == planned
    finally:
        cell.close()
