"""Known answers of issue 3 on both inputs: meshes and their top-down observation."""

from dataclasses import replace

from grasp_quality import evaluate as ev
from grasp_quality.grippers import Uncertainty
from grasp_quality.jaw_hold import hold_probability
from grasp_quality.scene import body_from_mesh_object, ObservedObject
from grasp_quality.synthetic import box_object as box
import numpy as np
import pytest
import trimesh

BAR = (0.03, 0.06, 0.03)  # graspable only across its 30 mm side
#: Robust Q_j* of a free 30 mm box: jaws within the driver's 10 deg of vertical leave
#: fewer near-antipodal candidates than 30 deg did (0.875 with the fixture's seed).
FREE_BOX_Q_JAW = 0.85
#: On observed points a jaw grasp's quality is its hold probability
#: (grasp_quality.jaw_hold): the best of a 30 mm box's candidates has its pad centre at
#: least 15 mm below the top, where at least 28 mm of the box's points are seen.
HOLD_FEATURES_30MM = (0.028, 0.015, 0.03)


def observed_jaw_bound(robust: float) -> float:
    """Lower bound of a free 30 mm box's observed Q_j* at robust quality ``robust``."""
    return float(hold_probability([robust], [HOLD_FEATURES_30MM])[0])


def free_box_q_jaw(kind: str, robust: float = 0.8) -> float:
    """Lower bound of a free 30 mm box's Q_j* on ``kind`` input."""
    return FREE_BOX_Q_JAW if kind == 'mesh' else observed_jaw_bound(robust)


def test_isolated_small_box_is_graspable_and_large_box_is_not(evaluate, kind):
    small = evaluate([box(0.03, (0.0, 0.0, 0.015))])
    assert small.q_jaw > free_box_q_jaw(kind)
    assert small.best_grasps[0].quality == pytest.approx(max(small.q_jaw, small.q_suction))
    jaw = [g for g in small.best_grasps if g.kind == 'parallel_jaw'][0]
    assert jaw.width == pytest.approx(0.03, abs=0.002)
    large = evaluate([box(0.08, (0.0, 0.0, 0.04), 0.1)])
    assert large.q_jaw == 0.0 and large.objects[0].jaw_sampled == 0


def test_corner_rejects_grasps_and_moving_away_restores(evaluate, kind):
    corner = evaluate([box(0.03, (0.2 - 0.015, 0.15 - 0.015, 0.015))])
    moved = evaluate([box(0.03, (0.2 - 0.06, 0.15 - 0.06, 0.015))])
    # Meshes sample on the faces against the walls too; on observed points the faces
    # against the walls are no depth edges, so no axis leaves the cube there.
    assert corner.objects[0].jaw_sampled in (0, 100)
    assert corner.objects[0].jaw_collision_free == 0 and corner.q_jaw == 0.0
    assert moved.q_jaw > free_box_q_jaw(kind)


def test_boxes_pressed_together_lose_jaw_grasps(evaluate, kind):
    pressed = evaluate([box(BAR, (0.0, 0.0, 0.015)), box(BAR, (0.03, 0.0, 0.015))])
    apart = evaluate([box(BAR, (0.0, 0.0, 0.015)), box(BAR, (0.07, 0.0, 0.015))])
    alone = evaluate([box(BAR, (0.0, 0.0, 0.015))])
    assert pressed.q_jaw == 0.0
    assert apart.q_jaw > (0.9 if kind == 'mesh' else observed_jaw_bound(0.9))
    # Same object, same stream: apart the neighbour changes nothing.
    assert apart.objects[0].q_jaw == alone.objects[0].q_jaw


def test_cubes_pressed_together_reject_the_fingers_entering_the_neighbour(evaluate, kind):
    pressed = evaluate([box(0.03, (0.0, 0.0, 0.015)), box(0.03, (0.03, 0.0, 0.015))])
    alone = evaluate([box(0.03, (0.0, 0.0, 0.015))])
    if kind == 'observed':
        # Observed points: the shared face is no depth edge, so no grasp closes across
        # it; every jaw grasp's axis lies in the friction cone (mu 0.5) about y.
        jaws = [g for g in pressed.best_grasps if g.kind == 'parallel_jaw']
        cone = np.sin(np.arctan(0.5))
        assert len(jaws) == 2 and all(abs(g.rotation[0, 0]) <= cone + 1e-6 for g in jaws)
        return
    assert pressed.objects[0].jaw_sampled == alone.objects[0].jaw_sampled
    assert pressed.objects[0].jaw_collision_free < 0.7 * alone.objects[0].jaw_collision_free


def test_flat_top_gives_high_suction_quality(evaluate):
    result = evaluate([box(0.08, (0.0, 0.0, 0.04), 0.1)])
    assert result.q_suction > 0.9
    assert result.q_overall == max(result.q_jaw, result.q_suction)
    best = result.best_grasps[0]
    assert best.kind == 'suction' and best.rotation[2, 2] < -0.95


def test_tiny_sphere_has_no_suction_seal(evaluate):
    sphere = trimesh.creation.icosphere(3, 0.004)
    result = evaluate([(sphere, trimesh.transformations.translation_matrix((0, 0, 0.004)),
                        0.002)])
    assert result.q_suction == 0.0


def test_same_seed_same_answer_and_empty_scene(evaluate, kind):
    scene = [box(0.03, (0.05, 0.0, 0.015)), box(0.04, (-0.06, 0.02, 0.02), 0.08)]
    a, b = evaluate(scene, seed=4), evaluate(scene, seed=4)
    assert (a.q_jaw, a.q_suction) == (b.q_jaw, b.q_suction)
    np.testing.assert_array_equal(a.best_grasps[0].position, b.best_grasps[0].position)
    empty = ev.evaluate_observed_scene([]) if kind == 'observed' else ev.evaluate_mesh_scene(
        [])
    assert (empty.q_jaw, empty.q_suction, empty.q_overall, empty.best_grasps) == (
        0.0, 0.0, 0.0, ())


def test_non_convex_mesh_is_cast_exactly():
    # One watertight mesh of two 30 mm cubes 40 mm apart: not convex, so rays use the
    # triangles; each cube is still graspable across its faces.
    parts = [trimesh.creation.box((0.03, 0.03, 0.03)) for _ in range(2)]
    parts[0].apply_translation((-0.035, 0.0, 0.015))
    parts[1].apply_translation((0.035, 0.0, 0.015))
    mesh = trimesh.util.concatenate(parts)
    result = ev.evaluate_mesh_scene([(mesh, np.eye(4), 0.1)], rng=np.random.default_rng(0))
    assert result.q_jaw > 0.9
    jaw = [g for g in result.best_grasps if g.kind == 'parallel_jaw'][0]
    assert jaw.width == pytest.approx(0.03, abs=0.002)
    assert abs(abs(jaw.position[0]) - 0.035) < 0.016


def test_unsegmented_points_block_the_gripper():
    top = np.array([[x, y, 0.03] for x in np.arange(-0.014, 0.015, 0.002)
                    for y in np.arange(-0.014, 0.015, 0.002)])
    obj = ObservedObject(top, 0)
    free = ev.evaluate_observed_scene([obj], rng=np.random.default_rng(0))
    # A 4 cm tall ring of clutter points 28 mm from the box centre, where the open
    # fingers (inner faces 25 mm from the jaw centre) come down.
    s = np.arange(-0.03, 0.0301, 0.002)
    ring = [(x, y) for v in s for x, y in ((v, 0.028), (v, -0.028), (0.028, v), (-0.028, v))]
    wall = np.array([[x, y, z] for z in np.arange(0.0, 0.04, 0.004) for x, y in ring])
    blocked = ev.evaluate_observed_scene([obj], wall, rng=np.random.default_rng(0))
    assert free.q_jaw > observed_jaw_bound(0.9) and blocked.q_jaw == 0.0


def test_degenerate_observed_clusters_and_masses_are_refused_by_the_points_model():
    """As the prism model refuses them: fewer than 10 distinct points (a repeated
    point), a given mass not finite and > 0."""
    top = np.array([[x, y, 0.03] for x in np.arange(-0.014, 0.015, 0.002)
                    for y in np.arange(-0.014, 0.015, 0.002)])
    repeated = np.repeat(top[:3], 20, axis=0)              # 60 rows, 3 distinct points
    with pytest.raises(ValueError, match=r'expected at least 10 distinct points of object '
                                         r'4, got 3 \(of 60\)'):
        ev.evaluate_observed_scene([ObservedObject(repeated, 4)],
                                   rng=np.random.default_rng(0))
    grid = np.array([[x, y, z] for x in (0.0, 0.01) for y in (0.0, 0.01)
                     for z in (0.02, 0.03, 0.04)])         # 12 distinct, 2-3 per axis
    ev.evaluate_observed_scene([ObservedObject(grid, 5)], rng=np.random.default_rng(0))
    for mass in (0.0, -1.0, float('nan'), float('inf')):
        with pytest.raises(ValueError, match=r'expected mass of object 0 \(kg\) > 0'):
            ev.evaluate_observed_scene([ObservedObject(top, 0, mass=mass)],
                                       rng=np.random.default_rng(0))


def test_bad_parameters():
    with pytest.raises(ValueError, match='expected friction > 0'):
        ev.QualityParams(friction=0.0)
    with pytest.raises(ValueError, match='expected num_samples >= 1'):
        ev.QualityParams(num_samples=0)


def _best_of(result, kind):
    return next(g for g in result.best_grasps if g.kind == kind)


@pytest.mark.parametrize('gripper', ['parallel_jaw', 'suction'])
def test_grasp_qualities_rescores_a_grasp_under_other_noise(gripper):
    """The executed grasp's quality under any noise setting (the calibration fit): the
    same rng state gives the same normals; no noise on an isolated cube is a sure
    grasp, ten times the default noise makes it worse, and the default noise gives a
    value within sampling error of what evaluation reported."""
    cube = box(0.03, (0.0, 0.0, 0.015))
    result = ev.evaluate_mesh_scene([cube], rng=np.random.default_rng(0))
    g = _best_of(result, gripper)
    bodies = [body_from_mesh_object(cube, 0)]
    obstacles = ev.scene_obstacles(bodies)
    base = ev.QualityParams(num_samples=256)

    def rescore(uncertainty):
        params = replace(base, uncertainty=uncertainty)
        return ev.grasp_qualities(bodies[0], obstacles[0], gripper, g.position[None],
                                  g.rotation[None], [g.width], params,
                                  np.random.default_rng(5))[0]

    zero = Uncertainty(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert rescore(zero) == 1.0
    default = rescore(Uncertainty())
    assert default == rescore(Uncertainty())
    assert abs(default - g.quality) < 0.15
    u = Uncertainty()
    large = Uncertainty(10 * u.grasp_translation, 10 * u.grasp_rotation,
                        10 * u.object_translation, 10 * u.object_rotation, u.friction_sd,
                        10 * u.com_translation)
    assert rescore(large) < default - 0.2


def test_grasp_qualities_refuses_an_unknown_gripper():
    cube = box(0.03, (0.0, 0.0, 0.015))
    bodies = [body_from_mesh_object(cube, 0)]
    with pytest.raises(ValueError, match="got 'vacuum'"):
        ev.grasp_qualities(bodies[0], ev.scene_obstacles(bodies)[0], 'vacuum',
                           np.zeros((1, 3)), np.eye(3)[None], [0.0], ev.QualityParams(),
                           np.random.default_rng(0))


ZERO = ev.QualityParams(include_zero_quality=True)


def test_a_grasp_of_quality_0_only_when_asked(evaluate, kind):
    """An 80 mm box of 3 kg: too wide for the jaws, too heavy for the cup (12.4 N): Q_o*
    0; its collision-free suction grasps are reported at quality 0 only when asked."""
    heavy = [box(0.08, (0.0, 0.0, 0.04), 3.0)]
    plain, asked = evaluate(heavy), evaluate(heavy, params=ZERO)
    assert plain.q_overall == 0.0 and plain.best_grasps == ()
    assert (asked.q_jaw, asked.q_suction, asked.q_overall) == (0.0, 0.0, 0.0)
    assert asked.objects == plain.objects and asked.objects[0].suction_collision_free > 0
    (grasp,) = asked.best_grasps
    assert (grasp.kind, grasp.object_id, grasp.quality) == ('suction', 0, 0.0)
    assert grasp.rotation[2, 2] < -np.cos(np.deg2rad(10.0)) + 1e-9   # within the tilt
    assert grasp.position[2] == pytest.approx(0.08, abs=0.003)      # on the top


def test_grasps_that_collide_are_never_reported(evaluate, kind):
    """A 3 kg 30 mm cube in a corner: every jaw grasp collides with the walls, so only its
    (too weak) suction grasp comes back at quality 0."""
    corner = evaluate([box(0.03, (0.2 - 0.015, 0.15 - 0.015, 0.015), 3.0)], params=ZERO)
    assert corner.q_overall == 0.0 and corner.objects[0].jaw_collision_free == 0
    assert [g.kind for g in corner.best_grasps] == ['suction']


def test_grasps_of_quality_0_come_after_the_rest_and_change_nothing_else():
    """On observed random heaps: the same Q*, the same grasps above 0 first; then one
    grasp per object and gripper without any above 0 that has a collision-free
    candidate, and each one is collision-free and within the tilt and stroke."""
    from grasp_quality import observed, synthetic
    from grasp_quality.heightmap import HeightMap
    seen = 0
    for seed in range(4):
        objects, rest = synthetic.observe_mesh_scene(
            synthetic.random_heap(np.random.default_rng(seed), 10))
        a = ev.evaluate_observed_scene(objects, rest, rng=np.random.default_rng(seed))
        b = ev.evaluate_observed_scene(objects, rest, params=ZERO,
                                       rng=np.random.default_rng(seed))
        assert (a.q_jaw, a.q_suction, a.q_overall, a.objects) == (
            b.q_jaw, b.q_suction, b.q_overall, b.objects)
        n = len(a.best_grasps)
        for g, h in zip(a.best_grasps, b.best_grasps[:n]):
            assert (g.kind, g.object_id, g.quality) == (h.kind, h.object_id, h.quality)
            np.testing.assert_array_equal(g.position, h.position)
        zero = b.best_grasps[n:]
        expected = [(s.object_id, k) for s in b.objects for k, q, free in
                    (('parallel_jaw', s.q_jaw, s.jaw_collision_free),
                     ('suction', s.q_suction, s.suction_collision_free)) if q == 0 and free]
        assert sorted((g.object_id, g.kind) for g in zero) == sorted(expected)
        hm = HeightMap([o.points for o in objects], rest, (0.4, 0.3, 0.1), ZERO.heightmap)
        for g in zero:
            seen += 1
            assert g.quality == 0.0
            assert ev.within_limits(g.kind, g.rotation[None], [g.width], ZERO)[0]
            index = [o.object_id for o in objects].index(g.object_id)
            if g.kind == 'parallel_jaw':
                collide = observed.jaw_success(
                    hm, index, g.position[None], g.rotation[None, :2, 0], np.array([0.5]),
                    ZERO.jaw, observed.jaw_probes(ZERO.jaw, 2 * hm.pitch))[1]
            else:
                cup, shaft = observed.cup_probes(ZERO.suction, 2 * hm.pitch)
                where = (hm, g.position[None], g.rotation[None])
                collide = (observed.probes_hit(*where, cup, np.array([index]))
                           | observed.probes_hit(*where, shaft))
            assert not collide[0]
    assert seen >= 3


def test_within_limits_is_the_tilt_limit_and_the_stroke():
    def tilted(deg):
        a = np.deg2rad(deg)
        return np.array([[1.0, 0.0, 0.0], [0.0, -np.cos(a), np.sin(a)],
                         [0.0, -np.sin(a), -np.cos(a)]])   # z = approach, tilted in y
    # The jaws within their own 10 deg, the cup within the driver's 20 deg.
    frames = np.stack([tilted(0.0), tilted(9.9), tilted(10.5), tilted(0.0), tilted(19.9),
                       tilted(20.5)])
    widths = [0.03, 0.03, 0.03, 0.051, 0.03, 0.03]
    assert ev.within_limits('parallel_jaw', frames, widths, ev.QualityParams()).tolist() == [
        True, True, False, False, False, False]
    assert ev.within_limits('suction', frames, widths, ev.QualityParams()).tolist() == [
        True, True, True, True, True, False]
    with pytest.raises(ValueError, match="got 'vacuum'"):
        ev.within_limits('vacuum', frames, widths, ev.QualityParams())


def test_zero_quality_grasp_prefers_an_unperturbed_success_and_refuses_the_rest():
    from grasp_quality.observed import Candidates
    frames = np.stack([np.diag([1.0, -1.0, -1.0])] * 3)
    grasps = Candidates(np.arange(9.0).reshape(3, 3), frames, np.array([0.06, 0.03, 0.03]))
    # candidate 0 is beyond the stroke, 1 collides: 2 is the only one
    rank, g = ev.zero_quality_grasp(4, 'parallel_jaw', [True, False, True], grasps, ZERO)
    assert (rank, g.object_id, g.quality, g.width) == (0.0, 4, 0.0, 0.03)
    np.testing.assert_array_equal(g.position, [6.0, 7.0, 8.0])
    assert ev.zero_quality_grasp(4, 'parallel_jaw', [True, False, False], grasps,
                                 ZERO) is None
    wide = Candidates(grasps.positions, frames, np.full(3, 0.03))
    rank, g = ev.zero_quality_grasp(4, 'parallel_jaw', [True, True, True], wide, ZERO,
                                    nominal=[False, True, True])
    assert rank == 1.0 and g.position[0] == 3.0     # the first that succeeds unperturbed
