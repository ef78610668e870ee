"""push_cell.step: one cycle step over a hand-made CycleIO (the node and the study's IOs
are tested through the graph and the study)."""

import numpy as np
from push_cell.cycle import CycleCounters
from push_cell.params import CycleParams
from push_cell.step import cycle_step, Evaluation, MissedGrasps, NothingToDo, PlanAnswer
import pytest


#: Every planned push of :class:`Cell`: x 0 -> 0.1 m at 15 mm, on object 1.
PUSH_ENDS = ((0.0, 0.0, 0.015), (0.1, 0.0, 0.015), 1)
#: Object 1: 5 x 5 points 30 mm high around (0.06, 0), in the pusher's way.
IN_THE_WAY = np.array([[0.05 + 0.005 * i, -0.01 + 0.005 * j, 0.03]
                       for i in range(5) for j in range(5)])


class Cell:
    """A CycleIO whose answers are given; records what the step asked for."""

    def __init__(self, q, grasps=(), plan=PlanAnswer(False, message='none'), picked=True,
                 executed=True, after=((0.0, 0.0, 0.0),), target=IN_THE_WAY):
        self.q, self.grasps, self.answer = q, list(grasps), plan
        self.picked, self.executed, self.after = picked, executed, after
        self.target = target
        self.calls = []

    def evaluate(self, scene, include_zero_quality=False):
        self.calls.append('evaluate' + (' with quality 0' if include_zero_quality else ''))
        return Evaluation(self.q, [g for g, _ in self.grasps], [q for _, q in self.grasps])

    def plan(self, scene, policy):
        self.calls.append(f'plan {policy}')
        return self.answer

    def grasp(self, grasp):
        self.calls.append(f'grasp {grasp}')
        return self.picked, 'g'

    def push(self, push):
        self.calls.append(f'push {push}')
        return self.executed, 'p'

    def scene_after_push(self):
        self.calls.append('after')
        return self.after

    def centroids(self, scene):
        return [list(c) for c in scene]

    def object_centroids(self, scene):
        return list(enumerate(scene))

    def target_points(self, scene, object_id):
        self.calls.append(f'points of {object_id}')
        return self.target

    def push_ends(self, push):
        return PUSH_ENDS


SCENE = ((0.0, 0.0, 0.0),)


def test_threshold_grasps_the_best_grasp_above_the_threshold():
    cell, counters = Cell(0.7, [('a', 0.2), ('b', 0.7), ('c', 0.7)]), CycleCounters()
    step = cycle_step(cell, SCENE, CycleParams(), counters)
    assert cell.calls == ['evaluate', 'grasp b']      # first of equals, no planning
    assert (step.action, step.target, step.success, step.quality) == ('grasp', 'b', True, 0.7)
    assert step.decision.reason == 'Q_o* 0.700 > threshold 0.500'
    assert (counters.picks, counters.actions) == (1, 1)


def test_threshold_pushes_below_it_and_counts_a_push_that_moved_nothing():
    cell = Cell(0.3, [('a', 0.3)], PlanAnswer(True, 'P', 0.1, 'ok'), after=SCENE)
    counters = CycleCounters()
    step = cycle_step(cell, SCENE, CycleParams(policy='free_space'), counters)
    assert cell.calls == ['evaluate', 'plan free_space', 'points of 1', 'push P', 'after']
    assert (step.action, step.success, step.moved) == ('push', True, False)
    assert (counters.pushes, counters.pushes_without_motion, counters.consecutive_failures,
            counters.failures) == (1, 1, 1, 0)
    moved = Cell(0.3, plan=PlanAnswer(True, 'P'), after=((0.0, 0.01, 0.0),))
    assert cycle_step(moved, SCENE, CycleParams(), CycleCounters()).moved is True
    refused = Cell(0.3, plan=PlanAnswer(True, 'P'), executed=False)
    counters = CycleCounters()
    step = cycle_step(refused, SCENE, CycleParams(), counters)
    assert refused.calls[-1] == 'push P' and step.moved is None and counters.failures == 1


def test_no_push_available_grasps_and_no_grasp_either_ends_the_cycle():
    cell, counters = Cell(0.2, [('a', 0.2)]), CycleCounters()
    step = cycle_step(cell, SCENE, CycleParams(), counters)
    assert step.action == 'grasp' and step.decision.reason.startswith('no push available (none)')
    with pytest.raises(NothingToDo, match='no grasp found and no push available'):
        cycle_step(Cell(0.0), SCENE, CycleParams(), CycleCounters())


def test_value_mode_pushes_only_when_the_calibrated_chance_beats_the_grasp_now():
    # Map: predicted 0.5 -> 0.1, 0.9 -> 0.2, 1.0 -> 0.6.
    params = CycleParams(decision='value', policy='sim_lookahead',
                         push_calibration_predicted=(0.5, 0.9, 1.0),
                         push_calibration_picked=(0.1, 0.2, 0.6))
    high = Cell(0.3, [('a', 0.3)], PlanAnswer(True, 'P', 0.95))   # calibrated 0.4
    assert cycle_step(high, SCENE, params, CycleCounters()).action == 'push'
    low = Cell(0.3, [('a', 0.3)], PlanAnswer(True, 'P', 0.9))     # calibrated 0.2
    step = cycle_step(low, SCENE, params, CycleCounters())
    assert step.action == 'grasp'
    assert step.decision.reason == 'Psi_p 0.200 (predicted Q_o* 0.900) <= Psi_g 0.300'
    # Q_o* at the map's best chance (0.6): no push can win, nothing is planned.
    sure = Cell(0.6, [('a', 0.6)], PlanAnswer(True, 'P', 1.0))
    assert cycle_step(sure, SCENE, params, CycleCounters()).action == 'grasp'
    assert sure.calls == ['evaluate', 'grasp a']
    # The fitted default (every push 0.193): a grasp of 0.3 is never pushed past.
    default = CycleParams(decision='value', policy='sim_lookahead')
    fair = Cell(0.3, [('a', 0.3)], PlanAnswer(True, 'P', 1.0))
    assert cycle_step(fair, SCENE, default, CycleCounters()).action == 'grasp'
    assert fair.calls == ['evaluate', 'grasp a']


def test_grasp_only_never_plans():
    cell, counters = Cell(0.0, [('a', 0.0)], PlanAnswer(True, 'P', 1.0)), CycleCounters()
    step = cycle_step(cell, SCENE, CycleParams(decision='grasp_only'), counters)
    assert cell.calls == ['evaluate with quality 0', 'grasp a'] and step.action == 'grasp'
    assert step.decision.reason == 'grasp_only: Q_o* 0.000, never push'


class ZeroQualityCell(Cell):
    """/evaluate_grasps on a scene whose best collision-free grasp has quality 0: no grasp
    unless the request asks for grasps of quality 0 (EvaluateGrasps' field)."""

    def evaluate(self, scene, include_zero_quality=False):
        super().evaluate(scene, include_zero_quality)
        return Evaluation(0.0, ['z'] if include_zero_quality else [],
                          [0.0] if include_zero_quality else [])


@pytest.mark.parametrize('decision, policy', [('threshold', 'boundary_shear'),
                                              ('value', 'sim_lookahead')])
def test_only_grasp_only_takes_a_grasp_of_quality_0(decision, policy):
    only = ZeroQualityCell(0.0)
    step = cycle_step(only, SCENE, CycleParams(decision='grasp_only'), CycleCounters())
    assert only.calls == ['evaluate with quality 0', 'grasp z']
    assert (step.action, step.target, step.quality) == ('grasp', 'z', 0.0)
    # The other modes keep Q_o* 0 as no grasp worth taking: no push, no grasp, the end.
    other, counters = ZeroQualityCell(0.0), CycleCounters()
    with pytest.raises(NothingToDo, match='no grasp found'):
        cycle_step(other, SCENE, CycleParams(decision=decision, policy=policy), counters)
    assert other.calls == ['evaluate', f'plan {policy}'] and counters.actions == 0


def test_pushing_stops_after_max_pushes_between_picks_until_a_pick():
    """Pushes that move objects but never make a grasp good: after
    max_pushes_between_picks of them the cycle grasps the best there is (no planning);
    a pick opens pushing again; with no grasp at all the cycle ends."""
    params, counters = CycleParams(max_pushes_between_picks=2), CycleCounters()
    cell = Cell(0.2, [('a', 0.2)], PlanAnswer(True, 'P', 0.1), picked=True,
                after=((0.0, 0.01, 0.0),))
    assert [cycle_step(cell, SCENE, params, counters).action for _ in range(2)] == \
        ['push', 'push']
    assert counters.pushes_since_pick == 2 and counters.consecutive_failures == 0
    step = cycle_step(cell, SCENE, params, counters)
    assert step.action == 'grasp' and cell.calls[-2:] == ['evaluate', 'grasp a']
    assert step.decision.reason == ('2 pushes since the last pick '
                                    '(max_pushes_between_picks 2); grasping at Q_o* 0.200')
    assert counters.pushes_since_pick == 0
    assert cycle_step(cell, SCENE, params, counters).action == 'push'
    empty = Cell(0.0, plan=PlanAnswer(True, 'P', 0.1), after=((0.0, 0.01, 0.0),))
    counters = CycleCounters()
    cycle_step(empty, SCENE, params, counters)
    cycle_step(empty, SCENE, params, counters)
    with pytest.raises(NothingToDo, match='2 pushes since the last pick'):
        cycle_step(empty, SCENE, params, counters)
    with pytest.raises(ValueError, match='max_pushes_between_picks >= 1'):
        from push_cell.params import check_params
        check_params(CycleParams(max_pushes_between_picks=0))


def test_a_push_that_would_touch_nothing_is_not_sent_and_is_counted():
    """The known weak case: the push passes beside the target's points (the empty
    centroid of merged objects, a push cut short by a wall): grasp instead, counted."""
    beside = IN_THE_WAY + [0.0, 0.05, 0.0]
    cell, counters = Cell(0.3, [('a', 0.3)], PlanAnswer(True, 'P', 0.1), target=beside), \
        CycleCounters()
    step = cycle_step(cell, SCENE, CycleParams(), counters)
    assert cell.calls == ['evaluate', 'plan boundary_shear', 'points of 1', 'grasp a']
    assert step.action == 'grasp'
    assert step.decision.reason == ('the planned push on object 1 meets 0 of its points '
                                    '(min_contact_points 3): not sent; grasping at Q_o* 0.300')
    assert (counters.pushes_without_contact, counters.pushes, counters.actions) == (1, 0, 1)
    # Two points in the way are not enough for 3, enough for 2; 0 switches the check off.
    two = np.vstack([beside, IN_THE_WAY[:2]])
    assert cycle_step(Cell(0.3, [('a', 0.3)], PlanAnswer(True, 'P'), target=two), SCENE,
                      CycleParams(), CycleCounters()).action == 'grasp'
    assert cycle_step(Cell(0.3, [('a', 0.3)], PlanAnswer(True, 'P'), target=two), SCENE,
                      CycleParams(min_contact_points=2), CycleCounters()).action == 'push'
    off = Cell(0.3, [('a', 0.3)], PlanAnswer(True, 'P'), target=beside)
    assert cycle_step(off, SCENE, CycleParams(min_contact_points=0),
                      CycleCounters()).action == 'push'
    assert 'points of 1' not in off.calls
    # No grasp either: nothing to do.
    with pytest.raises(NothingToDo, match='meets 0 of its points'):
        cycle_step(Cell(0.3, plan=PlanAnswer(True, 'P'), target=beside), SCENE, CycleParams(),
                   CycleCounters())


class Grasp:
    """A grasp with an object id, as push_interfaces/Grasp carries one."""

    def __init__(self, name, object_id):
        self.name, self.object_id = name, object_id

    def __repr__(self):
        return self.name


#: Three objects apart: ids 0, 1, 2 (their order).
THREE = ((0.0, 0.0, 0.0), (0.1, 0.0, 0.0), (-0.1, 0.05, 0.0))


def test_a_missed_grasp_is_not_retried_on_the_unchanged_scene():
    a, b = Grasp('a', 1), Grasp('b', 2)
    cell = Cell(0.9, [(a, 0.9), (b, 0.6)], picked=False)
    counters, misses = CycleCounters(), MissedGrasps()
    first = cycle_step(cell, THREE, CycleParams(), counters, misses)
    assert first.target is a and np.allclose(misses.spots, [THREE[1]])
    second = cycle_step(cell, THREE, CycleParams(), counters, misses)
    assert second.target is b and second.quality == pytest.approx(0.6)
    assert 'skipped 1 grasps on objects [1]' in second.decision.reason
    # Both objects missed on this scene: nothing left to grasp, no push: the end.
    with pytest.raises(NothingToDo):
        cycle_step(cell, THREE, CycleParams(), counters, misses)


class Relabelled(Cell):
    """Grasps from the scene itself, as grasp quality rates segmented objects: one per
    object, its id the object's index in this frame (segmentation's ids are per frame),
    the object at x = 0 rated 0.9, the others 0.6."""

    def evaluate(self, scene, include_zero_quality=False):
        self.calls.append('evaluate')
        grasps = [Grasp(f'g at {c[0]:.1f}', k) for k, c in enumerate(scene)]
        qualities = [0.9 if c[0] == 0.0 else 0.6 for c in scene]
        return Evaluation(max(qualities), grasps, qualities)


def test_a_missed_object_is_skipped_where_it_is_whatever_its_id_in_the_next_frame():
    """Two objects of about the same size swap ids between frames of the unchanged
    scene: the one that missed is skipped, not the other one."""
    cell, misses = Relabelled(0.9, picked=False), MissedGrasps()
    first = cycle_step(cell, THREE[:2], CycleParams(), CycleCounters(), misses)
    assert first.target.name == 'g at 0.0' and first.target.object_id == 0
    swapped = (THREE[1], THREE[0])                 # the same objects, ids 1 and 0 now
    second = cycle_step(cell, swapped, CycleParams(), CycleCounters(), misses)
    assert second.target.name == 'g at 0.1', second.target
    assert 'skipped 1 grasps on objects [1]' in second.decision.reason


def test_a_missed_object_is_tried_again_once_the_scene_moved():
    a = Grasp('a', 1)
    cell = Cell(0.9, [(a, 0.9)], picked=False)
    misses = MissedGrasps()
    cycle_step(cell, SCENE, CycleParams(), CycleCounters(), misses)
    moved = ((0.02, 0.0, 0.0),)
    assert cycle_step(cell, moved, CycleParams(), CycleCounters(), misses).target is a
    assert misses.centroids == [[0.02, 0.0, 0.0]]


#: Grasps on an object that missed before pick 0.3 to 0.4 of the time.
RETRY = CycleParams(retry_calibration_predicted=(0.5, 1.0),
                    retry_calibration_picked=(0.3, 0.4))


def test_an_object_that_missed_is_rated_by_the_retry_map_once_the_scene_changed():
    a, b = Grasp('a', 0), Grasp('b', 1)
    cell = Cell(0.9, [(a, 0.9), (b, 0.7)], picked=False)
    misses = MissedGrasps()
    two = ((0.0, 0.0, 0.0), (0.1, 0.0, 0.0))
    assert cycle_step(cell, two, RETRY, CycleCounters(), misses).target is a
    # Object 0 dropped 1 cm away: a changed scene, but the same object (within
    # miss_radius): its 0.9 is rated 0.38, so b (0.7) is taken.
    dropped = ((0.01, 0.0, 0.0), (0.1, 0.0, 0.0))
    second = cycle_step(cell, dropped, RETRY, CycleCounters(), misses)
    assert second.target is b and second.quality == pytest.approx(0.7)
    assert 'objects [0] missed on an earlier scene' in second.decision.reason
    # b missed too: both remembered where they are.
    assert np.allclose(misses.places, [[0.01, 0.0, 0.0], [0.1, 0.0, 0.0]])
    # Both rated by the map on the next changed scene: a's 0.38 wins over b's 0.34.
    moved = ((0.012, 0.0, 0.0), (0.09, 0.0, 0.0))
    cell.picked = True
    third = cycle_step(cell, moved, RETRY, CycleCounters(), misses)
    assert third.target is a and third.quality == pytest.approx(0.38)
    # a picked: its place is forgotten, b's (followed to 0.09 m) is kept.
    assert np.allclose(misses.places, [[0.09, 0.0, 0.0]])


def test_the_default_identity_map_leaves_a_retry_as_it_is_and_flags_it():
    a = Grasp('a', 0)
    cell = Cell(0.9, [(a, 0.9)], picked=False)
    misses = MissedGrasps()
    assert not cycle_step(cell, SCENE, CycleParams(), CycleCounters(), misses).retried
    step = cycle_step(cell, ((0.01, 0.0, 0.0),), CycleParams(), CycleCounters(), misses)
    assert step.target is a and step.quality == pytest.approx(0.9) and step.retried
    assert 'earlier scene' not in step.decision.reason


def test_a_missed_object_is_forgotten_when_no_object_is_near_where_it_was():
    a, b = Grasp('a', 0), Grasp('b', 1)
    cell = Cell(0.9, [(a, 0.9), (b, 0.7)], picked=False)
    misses = MissedGrasps()
    cycle_step(cell, ((0.0, 0.0, 0.0), (0.2, 0.0, 0.0)), RETRY, CycleCounters(), misses)
    # Object 0 is now 5 cm from where it missed (miss_radius 4 cm): a new object to the
    # cycle, its grasp taken at its quality.
    far = ((0.05, 0.0, 0.0), (0.2, 0.0, 0.0))
    step = cycle_step(cell, far, RETRY, CycleCounters(), misses)
    assert step.target is a and step.quality == pytest.approx(0.9)
    assert 'earlier scene' not in step.decision.reason
    # it missed again at 0.05 m: remembered there only
    assert np.allclose(misses.places, [[0.05, 0.0, 0.0]])


def test_without_misses_the_best_grasp_is_retried():
    a = Grasp('a', 1)
    cell = Cell(0.9, [(a, 0.9)], picked=False)
    counters = CycleCounters()
    assert [cycle_step(cell, SCENE, CycleParams(), counters).target for _ in range(2)] \
        == [a, a]
