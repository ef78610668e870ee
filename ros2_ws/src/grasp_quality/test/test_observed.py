"""grasp_quality.observed and .heightmap: grasps planned on observed points, known answers."""

from dataclasses import replace

from grasp_quality import observed
from grasp_quality.evaluate import evaluate_observed_scene, QualityParams
from grasp_quality.grippers import Uncertainty
from grasp_quality.heightmap import FREE, HeightMap, HeightMapParams, WALL
from grasp_quality.jaw_hold import hold_features, hold_probability
from grasp_quality.scene import ObservedObject
from grasp_quality.suction import seal_strain
import numpy as np
from push_core.gripper import MAX_APPROACH_TILT_DEG
import pytest

#: No noise: robust quality is the nominal outcome.
EXACT = replace(QualityParams(), uncertainty=Uncertainty(0, 0, 0, 0, 0, 0))


def top(cx, cy, sx, sy, z, spacing=0.001):
    """Points of a box's top face (what the camera above it sees)."""
    x, y = np.meshgrid(np.arange(cx - sx / 2 + 1e-4, cx + sx / 2, spacing),
                       np.arange(cy - sy / 2 + 1e-4, cy + sy / 2, spacing))
    return np.column_stack([x.ravel(), y.ravel(), np.full(x.size, z)])


def box(cx, cy, sx, sy, z, oid):
    return ObservedObject(top(cx, cy, sx, sy, z), oid)


def test_height_map_columns_walls_and_labels():
    hm = HeightMap([top(0.0, 0.0, 0.03, 0.03, 0.04)], None, (0.4, 0.3, 0.1))
    occ, lab = hm.sample(np.array([[0.0, 0.0], [0.1, 0.1], [0.25, 0.0]]), 'occupied', 'label')
    assert occ == pytest.approx([0.04, 0.0, 0.1])
    assert lab.tolist() == [0, FREE, WALL]


def test_what_the_camera_cannot_see_behind_an_object_is_occupied():
    # Camera above the origin; an object at x = 0.15 shadows the floor beyond it.
    hm = HeightMap([top(0.15, 0.0, 0.02, 0.02, 0.06)], None, (0.4, 0.3, 0.1),
                   HeightMapParams(camera=(0.0, 0.0, 0.8)))
    beyond, before = hm.sample(np.array([[0.165, 0.0], [0.135, 0.0]]), 'occupied')[0]
    # The ray over the far edge (x = 0.159 at 0.06 m) passes x = 0.165 at 0.032 m; the
    # ray is sampled every 1.6 mm of its run.
    assert beyond == pytest.approx(0.06 - 0.006 * 0.74 / 0.159, abs=0.008)
    assert before == 0.0


def test_an_isolated_box_is_grasped_with_its_width():
    # The robust quality and hold model alone (the rerank trees: test_jaw_rerank.py).
    result = evaluate_observed_scene([box(0.0, 0.0, 0.03, 0.04, 0.04, 3)], None,
                                     params=replace(EXACT, jaw_rerank=False),
                                     rng=np.random.default_rng(0))
    jaw = next(g for g in result.best_grasps if g.kind == 'parallel_jaw')
    # No noise: the nominal grasp closes (q = 1); its quality is the hold probability
    # of what the points show at its pads, the largest of the candidates': pads deep
    # on the 40 mm side.
    hm = HeightMap([top(0.0, 0.0, 0.03, 0.04, 0.04)], None, (0.4, 0.3, 0.1),
                   EXACT.heightmap)
    f = hold_features(hm, 0, jaw.position[None], jaw.rotation[None, :2, 0], EXACT.jaw)
    assert result.q_jaw == pytest.approx(hold_probability([1.0], f)[0], abs=1e-9)
    assert f[0, 1] > 0.02 and f[0, 2] == pytest.approx(0.04, abs=1e-6)
    assert result.q_jaw > 0.8 and jaw.object_id == 3
    # Across one of its sides (the hold model prefers the wider seen pinch, the 40 mm
    # one; both within the stroke), the axis within the friction cone (mu 0.5) of a
    # face normal.
    cone = np.cos(np.arctan(0.5))
    assert 0.029 <= jaw.width <= 0.04 / cone + 0.002
    assert np.abs(jaw.rotation[:2, 0]).max() >= cone
    assert jaw.rotation[:, 2] == pytest.approx([0.0, 0.0, -1.0])
    assert 0.011 <= jaw.position[2] < 0.04
    assert result.q_suction == 1.0


def test_too_wide_for_the_stroke_has_no_jaw_grasp():
    result = evaluate_observed_scene([box(0.0, 0.0, 0.06, 0.07, 0.03, 0)], None,
                                     params=EXACT, rng=np.random.default_rng(0))
    assert result.objects[0].jaw_sampled == 0 and result.q_jaw == 0.0


def test_fingers_land_on_a_neighbour_closer_than_a_finger():
    # Neighbours 4 mm away on both sides along x, taller: every x-axis grasp collides;
    # the y axis (40 mm side) is free.
    objs = [box(0.0, 0.0, 0.03, 0.04, 0.03, 0), box(0.0395, 0.0, 0.045, 0.04, 0.05, 1),
            box(-0.0395, 0.0, 0.045, 0.04, 0.05, 2)]
    hm = HeightMap([o.points for o in objs], None, (0.4, 0.3, 0.1))
    axis = np.array([[1.0, 0.0], [0.0, 1.0]])
    centres = np.array([[0.0, 0.0, 0.02], [0.0, 0.0, 0.02]])
    probes = observed.jaw_probes(QualityParams().jaw, 2 * hm.pitch)
    ok, hit = observed.jaw_success(hm, 0, centres, axis, np.full(2, 0.5),
                                   QualityParams().jaw, probes)
    assert hit.tolist() == [True, False] and ok.tolist() == [False, True]


def _tilted_cup(angle_deg):
    """A cup frame whose approach tilts ``angle_deg`` towards +x (it comes in from -x)."""
    a = np.radians(angle_deg)
    return observed.cup_frames(np.array([[np.sin(a), 0.0, -np.cos(a)]]))


@pytest.mark.parametrize('angle, x, hits', [
    (10.0, -0.180, True),     # from -x: the path 7 to 90 mm back passes over the wall
    (-10.0, -0.180, False),   # tilted the other way the path leaves the wall behind
    (0.0, -0.180, False),     # straight down: the pose decides, and it is clear
    (10.0, -0.150, False),    # far enough from the wall for the whole way in
])
def test_a_tilted_cup_meets_the_wall_on_its_way_in(angle, x, hits):
    # A flat object against the -x wall (inner face at x = -0.2); the cup (radius
    # 7.5 mm) over it, 12 mm in from the wall, clears the wall at the grasp pose.
    # Its approach, 10 deg from vertical, comes from 17 mm further out over the bin's
    # 0.1 m: the simulated cup stops on the wall's top (docs/results/
    # grasp_miss_diagnosis).
    obj = top(-0.17, 0.0, 0.06, 0.04, 0.01)
    hm = HeightMap([obj], None, (0.4, 0.3, 0.1))
    cup, shaft = observed.cup_probes(QualityParams().suction, 2 * hm.pitch)
    position = np.array([[x, 0.0, 0.01]])
    frames = _tilted_cup(angle)
    pose_only = observed._columns_hit(
        hm, position[:, None, :] + np.einsum('nij,kj->nki', frames, shaft), None)
    assert not pose_only.any()
    hit = (observed.probes_hit(hm, position, frames, cup, np.array([0]))
           | observed.probes_hit(hm, position, frames, shaft))
    assert hit.tolist() == [hits]


def test_a_straight_down_path_adds_nothing_to_the_pose():
    objs = [box(0.0, 0.0, 0.03, 0.04, 0.03, 0), box(0.0395, 0.0, 0.045, 0.04, 0.05, 1)]
    hm = HeightMap([o.points for o in objs], None, (0.4, 0.3, 0.1))
    probes = observed.jaw_probes(QualityParams().jaw, 2 * hm.pitch)
    rng = np.random.default_rng(3)
    centres = np.column_stack([rng.uniform(-0.05, 0.05, (200, 2)),
                               rng.uniform(0.011, 0.06, 200)])
    frames = observed.jaw_frames(np.tile([1.0, 0.0], (200, 1)))
    world = centres[:, None, :] + np.einsum('nij,kj->nki', frames, probes)
    pose = observed._columns_hit(hm, world, None).any(axis=1)
    assert 0 < pose.sum() < 200
    assert observed.probes_hit(hm, centres, frames, probes).tolist() == pose.tolist()


def test_pruning_the_approach_paths_gives_the_same_answer():
    # Tilted cups all over a cluttered bin, walls and tall neighbours included: the
    # paths no column nearby can block are skipped, with the same verdicts.
    rng = np.random.default_rng(11)
    objs = [top(*rng.uniform([-0.18, -0.13], [0.18, 0.13]), *rng.uniform(0.02, 0.06, 2),
                rng.uniform(0.01, 0.12)) for _ in range(12)]
    hm = HeightMap(objs, None, (0.4, 0.3, 0.1))
    cup, shaft = observed.cup_probes(QualityParams().suction, 2 * hm.pitch)
    n = 400
    a = np.radians(rng.uniform(0.0, 10.0, n))
    b = rng.uniform(0.0, 2 * np.pi, n)
    frames = observed.cup_frames(np.column_stack([np.sin(a) * np.cos(b),
                                                  np.sin(a) * np.sin(b), -np.cos(a)]))
    positions = np.column_stack([rng.uniform(-0.2, 0.2, n), rng.uniform(-0.15, 0.15, n),
                                 rng.uniform(0.0, 0.1, n)])
    skip = rng.integers(-1, 12, n)
    for probes, label in ((cup, skip), (shaft, None)):
        pruned = observed.probes_hit(hm, positions, frames, probes, label)
        full = observed.probes_hit(hm, positions, frames, probes, label, prune=False)
        assert pruned.tolist() == full.tolist()
        assert 0.1 < pruned.mean() < 0.9


def test_points_in_frames_are_the_rotation_applied_to_each():
    rng = np.random.default_rng(5)
    frames = observed._rotations(rng.normal(size=(50, 3)))
    points = rng.normal(size=(7, 3))
    expected = np.stack([points @ f.T for f in frames])
    assert np.allclose(observed.in_frames(frames, points), expected, atol=1e-15)


def test_suction_success_without_collisions_is_the_same_success():
    # Tilted cups over a cluttered bin: collisions checked only where the cup seals
    # and holds give the same successes as checking every grasp.
    rng = np.random.default_rng(12)
    objs = [top(*rng.uniform([-0.18, -0.13], [0.18, 0.13]), *rng.uniform(0.03, 0.07, 2),
                rng.uniform(0.01, 0.09)) for _ in range(10)]
    hm = HeightMap(objs, None, (0.4, 0.3, 0.1))
    g = QualityParams().suction
    probes = observed.cup_probes(g, 2 * hm.pitch)
    n = 600
    index = rng.integers(0, 10, n)
    seen = hm.observed.reshape(-1) & np.isfinite(hm.surface.reshape(-1))
    cells = [np.flatnonzero((hm.label.reshape(-1) == k) & seen) for k in range(10)]
    pick = np.array([rng.choice(cells[k]) for k in index])
    xy = hm.centres().reshape(-1, 2)[pick]
    z = hm.surface.reshape(-1)[pick]
    a, b = np.radians(rng.uniform(0.0, 20.0, n)), rng.uniform(0.0, 2 * np.pi, n)
    frames = observed.cup_frames(np.column_stack([np.sin(a) * np.cos(b),
                                                  np.sin(a) * np.sin(b), -np.cos(a)]))
    positions = np.column_stack([xy, z])
    decided = 0
    for k in range(10):
        rows = index == k
        com = np.array([*xy[rows].mean(axis=0), 0.0])
        full, collide = observed.suction_success(
            hm, k, positions[rows], frames[rows], com, 0.1, np.full(rows.sum(), 0.5), g,
            probes)
        lazy, none = observed.suction_success(
            hm, k, positions[rows], frames[rows], com, 0.1, np.full(rows.sum(), 0.5), g,
            probes, collisions=False)
        assert none is None
        assert lazy.tolist() == full.tolist()
        sealed = observed.seal(hm, k, positions[rows], frames[rows], g)
        decided += int((sealed & collide).sum())
    assert decided > 0      # grasps that seal but collide: the lazy check matters


def test_grasps_the_driver_refuses_get_no_quality():
    # Full heaps, walls near: with the driver's workspace rule (the default) every
    # reported grasp, those of quality 0 that grasp_only executes too, has its
    # fingertip and pre-grasp point over the workspace; without it some tilted cups
    # near a wall do not (heap 501: two of quality 0; 515: one of 0.78); here the other
    # objects' best grasps keep their quality.
    from grasp_quality import synthetic
    from push_core.reach import within_reach
    jaw = QualityParams().jaw
    params = replace(QualityParams(), include_zero_quality=True)
    outside = 0
    for seed in (501, 515):
        heap = synthetic.random_heap(np.random.default_rng(seed), 10)
        objs, _ = synthetic.observe_mesh_scene(heap)
        ruled = evaluate_observed_scene(objs, params=params, rng=np.random.default_rng(0))
        free = evaluate_observed_scene(objs, params=replace(params, reach=None),
                                       rng=np.random.default_rng(0))
        for g in ruled.best_grasps:
            assert within_reach(g.kind, g.position, g.rotation, jaw.finger_length)[0]
        refused = [g for g in free.best_grasps
                   if not within_reach(g.kind, g.position, g.rotation, jaw.finger_length)[0]]
        outside += len(refused)
        kept = {(g.kind, g.object_id): g.quality for g in free.best_grasps
                if (g.kind, g.object_id) not in {(r.kind, r.object_id) for r in refused}}
        for g in ruled.best_grasps:
            if (g.kind, g.object_id) in kept:
                assert g.quality == kept[(g.kind, g.object_id)]
    assert outside == 3


def test_jaws_whose_tips_end_below_the_floor_fail():
    # A box alone: the jaws close on it from 1 mm above the floor, not from 0.5 mm
    # below it (the fingers press on the floor and jam in the simulated cell).
    hm = HeightMap([top(0.0, 0.0, 0.03, 0.03, 0.04)], None, (0.4, 0.3, 0.1))
    jaw = QualityParams().jaw
    centres = np.array([[0.0, 0.0, 0.011], [0.0, 0.0, 0.0095], [0.0, 0.0, 0.02]])
    ok, hit = observed.jaw_success(hm, 0, centres, np.array([[1.0, 0.0]] * 3),
                                   np.full(3, 0.5), jaw,
                                   observed.jaw_probes(jaw, 2 * hm.pitch))
    assert ok.tolist() == [True, False, True] and not hit.any()


def test_a_jaw_sample_that_collides_is_a_miss_whatever_the_pads_hold():
    # A box 5 mm from the +x wall, jaws across x: the palm (35 mm each side of the
    # centre) ends a millimetre short of the wall, and under 2 mm of translation noise
    # many samples put it on the wall. Those samples scale the hold probability:
    # P = c hold(q / c), c the fraction of samples free of collisions and the floor.
    hm = HeightMap([top(0.2 - 0.005 - 0.015 - 0.019, 0.0, 0.03, 0.03, 0.04)], None,
                   (0.4, 0.3, 0.1))
    jaw = QualityParams().jaw
    grasps = observed.Candidates(np.array([[0.2 - 0.036, 0.0, 0.025],
                                           [0.2 - 0.036, 0.0, 0.03]]),
                                 observed.jaw_frames(np.array([[1.0, 0.0]] * 2)),
                                 np.array([0.03, 0.03]))
    u = Uncertainty(0.002, 0.02, 0.0, 0.0, 0.1, 0.0)
    quality, free = observed.jaw_quality(hm, 0, grasps, jaw, 0.5, u, 32, 32, 2,
                                         np.random.default_rng(4))
    assert free.all()
    z = np.random.default_rng(4).standard_normal((2, 32, observed.JAW_COLUMNS))
    d = z.reshape(-1, observed.JAW_COLUMNS) * np.array([0.002, 0.002, 0.002, 0.02, 0.1])
    rows = np.repeat([0, 1], 32)
    ok, hit = observed.jaw_success(hm, 0, grasps.positions[rows] + d[:, :3],
                                   observed._rotate(grasps.frames[rows, :2, 0], d[:, 3]),
                                   0.5 + d[:, 4], jaw, observed.jaw_probes(jaw, 0.004))
    q = ok.reshape(2, 32).mean(axis=1)
    c = 1.0 - hit.reshape(2, 32).mean(axis=1)
    assert 0.2 < c.min() and c.max() < 0.95
    f = hold_features(hm, 0, grasps.positions, grasps.frames[:, :2, 0], jaw)
    assert quality == pytest.approx(c * hold_probability(q / c, f), abs=1e-12)
    assert np.all(quality < hold_probability(q, f) - 0.05)
    # The hold model's inputs, as its refit reads them, with and without the model.
    for hold in (observed.JAW_HOLD_MODEL, None):
        detail = {}
        observed.jaw_quality(hm, 0, grasps, jaw, 0.5, u, 32, 32, 2,
                             np.random.default_rng(4), hold=hold, detail=detail)
        assert detail['robust'] == pytest.approx(q, abs=1e-12)
        assert detail['free'] == pytest.approx(c, abs=1e-12)


def test_a_grasp_whose_open_fingers_land_is_planned_where_the_descent_stops():
    # A stepped object: a 70 mm base 10 mm high under a 30 mm block 40 mm high. Jaws
    # across x opened to 50 mm reach the base before tips 5 mm up: the grasp is raised
    # to tips 1 mm above the base, where the fingers close on the block, not land.
    base = top(0.0, 0.0, 0.07, 0.03, 0.01)
    base = base[np.abs(base[:, 0]) > 0.015]
    hm = HeightMap([np.vstack([base, top(0.0, 0.0, 0.03, 0.03, 0.04)])], None,
                   (0.4, 0.3, 0.1))
    jaw = QualityParams().jaw
    axis = np.array([[1.0, 0.0]])
    z = np.array([jaw.finger_radius + 0.005])
    before = observed.close_jaws(hm, np.array([[0.0, 0.0, z[0]]]), axis, jaw)
    assert before.landed[0]
    raised = observed.above_landing(hm, 0, np.zeros((1, 2)), axis, z, jaw)
    assert raised[0] == pytest.approx(0.01 + observed.LANDING_GAP + jaw.finger_radius,
                                      abs=1e-9)
    after = observed.close_jaws(hm, np.array([[0.0, 0.0, raised[0]]]), axis, jaw)
    assert not after.landed[0] and not after.empty[0]
    assert after.width[0] == pytest.approx(0.03, abs=0.0025)
    # A flat object wider than the stroke: raising the tips above it would put the pads
    # above its top, so the grasp stays as sampled (and lands).
    flat = HeightMap([top(0.0, 0.0, 0.07, 0.03, 0.02)], None, (0.4, 0.3, 0.1))
    assert observed.above_landing(flat, 0, np.zeros((1, 2)), axis, z, jaw) == z


def sparse_top(n, sx=0.03, sy=0.06, z=0.03, seed=1):
    """``n`` random points on a box top (its corners among them): a dark surface, or a
    decimated cloud."""
    xy = (np.random.default_rng(seed).random((n, 2)) - 0.5) * [sx, sy]
    xy[:4] = 0.49 * np.array([[-sx, -sy], [-sx, sy], [sx, -sy], [sx, sy]])
    return np.column_stack([xy, np.full(n, z)])


@pytest.mark.parametrize('n', [10, 30, 100, 300])
def test_a_sparsely_seen_object_is_occupied_between_its_points(n):
    # Seen as lone columns, the free floor between them is where the jaws would close
    # on a 2 mm column; the unseen cells between the points are occupied instead.
    pts = sparse_top(n)
    bare = HeightMap([pts], None, (0.4, 0.3, 0.1), HeightMapParams(unseen_gap=0.0))
    hm = HeightMap([pts], None, (0.4, 0.3, 0.1))
    inner = top(0.0, 0.0, 0.02, 0.05, 0.0)[:, :2]
    occ, lab = hm.sample(inner, 'occupied', 'label')
    assert (lab == 0).mean() > 0.9 and occ[lab == 0] == pytest.approx(0.03)
    assert (bare.sample(inner, 'label')[0] == 0).mean() < 0.8
    # Nothing outside the points' hull, nor seen surface invented: the cup finds no rim.
    assert hm.sample(np.array([[0.0, 0.04], [0.025, 0.0]]), 'label')[0].tolist() == [FREE] * 2
    assert hm.observed.sum() == bare.observed.sum()
    # Across the 30 mm side, the fingers meet the object's width, not a column.
    c = observed.close_jaws(hm, np.array([[0.0, 0.0, 0.02]]), np.array([[1.0, 0.0]]),
                            QualityParams().jaw)
    assert c.width[0] > 0.02 and not c.empty[0]
    # The best jaw grasp: its width, not a lone column's (the bare map's, below 100
    # points).
    widths = []
    for p in (replace(QualityParams(), heightmap=HeightMapParams(unseen_gap=0.0)),
              QualityParams()):
        result = evaluate_observed_scene([ObservedObject(pts, 1)], None, params=p,
                                         rng=np.random.default_rng(0))
        widths.append(next(g.width for g in result.best_grasps if g.kind == 'parallel_jaw'))
    assert widths[1] >= 0.025 and (n > 100 or widths[0] < 0.01)


def test_the_fill_is_the_same_whatever_the_objects_order_and_keeps_to_its_own():
    # Two sparse tops side by side, two of a's points (segmentation noise) inside b: b's
    # unseen cells stay b's (an object filled first took 111 of them), and the map does
    # not depend on which object comes first (the tops at different heights: a cell
    # holding points of both at one height goes by order in the rasterising).
    a = sparse_top(40, sx=0.03, sy=0.06, seed=2) + [-0.016, 0.0, 0.0]
    b = sparse_top(40, sx=0.03, sy=0.06, seed=3) + [0.016, 0.0, 0.002]
    a = np.vstack([a, [[0.02, 0.01, 0.03], [0.012, -0.015, 0.03]]])
    ab = HeightMap([a, b], None, (0.4, 0.3, 0.1))
    ba = HeightMap([b, a], None, (0.4, 0.3, 0.1))
    swapped = np.where(ba.label == 0, 1, np.where(ba.label == 1, 0, ba.label))
    assert np.array_equal(ab.label, swapped) and np.array_equal(ab.occupied, ba.occupied)
    inside_b = top(0.016, 0.0, 0.028, 0.058, 0.0)[:, :2]
    lab = ab.sample(inside_b, 'label')[0]
    assert (lab == 1).mean() > 0.85 and (lab == 0).mean() < 0.1


def test_a_densely_seen_concave_object_is_left_as_seen():
    # A thin L, most of its hull free floor: every cell has several points, so the floor
    # inside the L was seen, not missed.
    pts = np.vstack([top(0.0, 0.0, 0.10, 0.01, 0.02), top(-0.045, 0.045, 0.01, 0.10, 0.02)])
    hm = HeightMap([pts], None, (0.4, 0.3, 0.1))
    bare = HeightMap([pts], None, (0.4, 0.3, 0.1), HeightMapParams(unseen_gap=0.0))
    assert np.array_equal(hm.label, bare.label) and np.array_equal(hm.occupied, bare.occupied)
    assert hm.sample(np.array([[0.0, 0.03]]), 'label')[0][0] == FREE


def test_a_sparse_segment_or_a_sparse_neighbour_fills_nothing_it_should_not():
    # Collinear points have no hull to fill; a sparse object next to a dense one does
    # not take the dense one's cells.
    line = np.column_stack([np.linspace(-0.02, 0.02, 12), np.zeros(12), np.full(12, 0.02)])
    hm = HeightMap([line], None, (0.4, 0.3, 0.1))
    bare = HeightMap([line], None, (0.4, 0.3, 0.1), HeightMapParams(unseen_gap=0.0))
    assert np.array_equal(hm.label, bare.label)
    dense = top(0.027, 0.0, 0.02, 0.06, 0.04)
    hm = HeightMap([sparse_top(30, sx=0.03), dense], None, (0.4, 0.3, 0.1))
    assert (hm.sample(dense[:, :2], 'label')[0] == 1).all()


def test_closing_stops_at_the_first_points_met_at_the_grasp_height():
    # An L-shaped object seen from above: at the grasp height the fingers meet its
    # nearer arm, not its hull.
    pts = np.vstack([top(0.0, 0.0, 0.01, 0.04, 0.03), top(0.015, 0.015, 0.02, 0.01, 0.03)])
    hm = HeightMap([pts], None, (0.4, 0.3, 0.1))
    c = observed.close_jaws(hm, np.array([[0.0, -0.01, 0.02]]), np.array([[1.0, 0.0]]),
                            QualityParams().jaw)
    assert c.width[0] == pytest.approx(0.01, abs=0.0025)
    assert not c.landed[0] and not c.empty[0] and c.label1[0] == c.label2[0] == 0


def test_suction_does_not_seal_across_a_step():
    a = top(-0.01, 0.0, 0.02, 0.03, 0.030)
    b = top(0.01, 0.0, 0.02, 0.03, 0.034)
    hm = HeightMap([np.vstack([a, b])], None, (0.4, 0.3, 0.1))
    down = observed.cup_frames(np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0]]))
    sealed = observed.seal(hm, 0, np.array([[0.0, 0.0, 0.032], [0.01, 0.0, 0.034]]), down,
                           QualityParams().suction)
    assert sealed.tolist() == [False, True]


def test_suction_approach_within_the_drivers_tilt_limit():
    x = np.linspace(-0.02, 0.02, 41)
    xx, yy = np.meshgrid(x, x)
    slope = np.column_stack([xx.ravel(), yy.ravel(), 0.03 + 0.5 * xx.ravel()])  # 27 deg
    grasps = observed.sample_suction_grasps(
        HeightMap([slope], None, (0.4, 0.3, 0.1)), 0, QualityParams().suction, 20,
        np.random.default_rng(1))
    tilt = np.degrees(np.arccos(-grasps.frames[:, 2, 2]))
    assert len(grasps) > 0 and tilt.max() <= MAX_APPROACH_TILT_DEG + 1e-6


def test_same_seed_same_numbers_and_noise_lowers_quality():
    objs = [box(0.0, 0.0, 0.03, 0.04, 0.04, 0), box(0.06, 0.0, 0.03, 0.03, 0.05, 1)]
    one = evaluate_observed_scene(objs, rng=np.random.default_rng(5))
    two = evaluate_observed_scene(objs, rng=np.random.default_rng(5))
    assert [g.quality for g in one.best_grasps] == [g.quality for g in two.best_grasps]
    noisy = replace(QualityParams(), uncertainty=Uncertainty(0.01, 0.2, 0, 0, 0.3, 0.01))
    worse = evaluate_observed_scene(objs, params=noisy, rng=np.random.default_rng(5))
    assert worse.q_overall < one.q_overall


@pytest.mark.parametrize('points, match', [
    (np.zeros((5, 3)) + 0.01, 'at least 10'),
    (np.full((20, 3), np.nan), 'finite'),
])
def test_bad_observed_objects_are_refused(points, match):
    with pytest.raises(ValueError, match=match):
        evaluate_observed_scene([ObservedObject(points, 0)])


def test_an_empty_scene_has_no_grasp():
    result = evaluate_observed_scene([])
    assert result.q_overall == 0.0 and result.best_grasps == ()


def test_the_side_under_the_pads_runs_from_the_tip_to_the_top_on_the_jaw_line():
    hm = HeightMap([top(0.0, 0.0, 0.03, 0.03, 0.04)], None, (0.4, 0.3, 0.1))
    jaw = QualityParams().jaw
    centres = np.array([[0.0, 0.0, 0.02], [0.0, 0.0, 0.005], [0.0, 0.05, 0.02]])
    axis = np.array([[1.0, 0.0]] * 3)
    side = observed.side_height(hm, 0, observed.on_floor(centres, jaw), axis, jaw)
    # tip at 10 mm; tip below the floor raised onto it; a line off the object.
    assert side == pytest.approx([0.03, 0.04, 0.0], abs=1e-9)


def surface_points(height, half=0.02, spacing=0.001):
    """Points of z = height(x, y) on a square around the origin (a top view)."""
    x = np.arange(-half, half + 1e-9, spacing)
    xx, yy = np.meshgrid(x, x)
    return np.column_stack([xx.ravel(), yy.ravel(), height(xx.ravel(), yy.ravel())])


def cylinder(radius, z0=0.03):
    return lambda x, y: z0 - radius + np.sqrt(np.maximum(radius ** 2 - x ** 2, 0.0))


def sphere(radius, z0=0.03):
    return lambda x, y: z0 - radius + np.sqrt(np.maximum(radius ** 2 - x ** 2 - y ** 2,
                                                         0.0))


@pytest.mark.parametrize('height, sealed', [
    (lambda x, y: 0.03 + 0 * x, True),           # flat
    (cylinder(0.040), True),                     # ring flatness r^2 / 4R = 0.35 mm
    (cylinder(0.010), False),                    # 1.4 mm: not flat
    (sphere(0.040), True),                       # planar ring, cone springs 5 %
    (sphere(0.015), False),                      # planar ring, cone springs 13 %
    (cylinder(0.022), True),                     # cone springs 9.1 % (quadric: 10.1 %)
    (sphere(0.020), False),                      # cone springs 10.2 %
])
def test_the_seal_is_judged_on_the_local_surface_as_the_sim_cup_tests_it(height, sealed):
    hm = HeightMap([surface_points(height)], None, (0.4, 0.3, 0.1))
    down = observed.cup_frames(np.array([[0.0, 0.0, -1.0]]))
    assert observed.seal(hm, 0, np.array([[0.0, 0.0, 0.03]]), down,
                         QualityParams().suction).tolist() == [sealed]


def test_the_seal_strain_is_the_smaller_estimate_close_to_the_cups_own():
    # The cup straight down on the top of a cylinder of radius 22 mm: the rim meets
    # z = z0 - R + sqrt(R^2 - x^2) and the spring model's strain is the cone springs'.
    g = QualityParams().suction
    a = np.linspace(0.0, 2 * np.pi, g.num_perimeter, endpoint=False)
    ring = g.cup_radius * np.column_stack([np.cos(a), np.sin(a)])
    height = cylinder(0.022)
    rim = np.column_stack([ring, height(ring[:, 0], ring[:, 1])])[None]
    down = observed.cup_frames(np.array([[0.0, 0.0, -1.0]]))
    contact = np.array([[0.0, 0.0, 0.03]])
    true = seal_strain(contact, rim, down[:, :, 2], g)
    t = observed.seal_tests(HeightMap([surface_points(height)], None, (0.4, 0.3, 0.1)),
                            0, contact, down, g)
    assert true == pytest.approx([0.0914], abs=5e-4)
    assert t['quadric_strain'] > g.max_strain                  # alone it rejected
    assert t['strain'] == pytest.approx(true, abs=2e-3)
    assert t['strain_ok'].tolist() == [True]


def test_the_seal_casts_the_rim_only_where_it_decides_with_the_same_answer():
    rng = np.random.default_rng(4)
    hm = HeightMap([surface_points(sphere(0.024))], None, (0.4, 0.3, 0.1))
    g = QualityParams().suction
    contacts = np.column_stack([rng.uniform(-0.006, 0.006, (200, 2)), np.zeros(200)])
    contacts[:, 2] = sphere(0.024)(contacts[:, 0], contacts[:, 1])
    tilt = np.column_stack([rng.normal(0.0, 0.05, (200, 2)), -np.ones(200)])
    frames = observed.cup_frames(tilt)
    every = observed.seal_tests(hm, 0, contacts, frames, g)
    few = observed.seal_tests(hm, 0, contacts, frames, g, every_rim=False)
    sealed = observed.seal(hm, 0, contacts, frames, g)
    both = every['covered'] & every['fitted'] & every['smooth'] & every['flat']
    rim_decides = sealed & (every['quadric_strain'] > g.max_strain)
    assert 0 < rim_decides.sum() < sealed.sum() < 200
    assert np.isnan(few['rim_strain']).any()
    assert sealed.tolist() == (both & every['strain_ok']).tolist()
    assert (both & few['strain_ok']).tolist() == sealed.tolist()


def test_seal_strain_estimate_takes_the_smaller_and_skips_nan():
    out = observed.seal_strain_estimate([0.1, np.nan, 0.2, 0.05], [0.05, 0.3, np.nan, 0.07])
    assert out == pytest.approx([0.05, 0.3, 0.2, 0.05])
    with pytest.raises(ValueError, match='expected strains of one shape'):
        observed.seal_strain_estimate([0.1, 0.2], [0.1])


def test_the_patch_quadric_recovers_a_cylinders_curvature():
    hm = HeightMap([surface_points(cylinder(0.03))], None, (0.4, 0.3, 0.1))
    coef, ok, rough = observed.quadric_patches(hm, 0, np.array([[0.0, 0.0, 0.03]]), 0.0075)
    support = observed.SEAL_SUPPORT * 0.0075
    # z ~ z0 - x^2 / 2R: a = -support^2 / 2R; no y curvature, no twist.
    assert ok.tolist() == [True]
    assert coef[0, 0] == pytest.approx(-support ** 2 / 0.06, rel=0.15)
    assert abs(coef[0, 1]) < 0.05 * abs(coef[0, 0]) and abs(coef[0, 2]) < 0.05 * abs(coef[0, 0])
