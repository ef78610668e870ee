"""Tests of push_planner.paper_policies: Section V as the paper states it.

Known answers on small scenes that tell each paper-literal policy from the project's
version of it, determinism by seed, both collision backends (footprints only, as from
segmented clouds, and meshes), clouds of points, and bad input.
"""

import math

import numpy as np
from numpy.testing import assert_allclose
from push_interfaces.srv import PlanPush
from push_planner import conversions, paper_policies
from push_planner.candidates import candidate_pushes, PlanContext, unit_directions
from push_planner.clearance import translation_clearance
from push_planner.free_space import free_space_point
from push_planner.grouping import closest_pair
from push_planner.paper_policies import (clearance_ratios, clip_segment_to_box,
                                         closest_centre_pair)
from push_planner.planner_node import PlannerNodeParams, respond
from push_planner.policies import plan_push, PlanFailure, PushPlan
from push_planner.raster import FloorGrid, object_masks
from push_planner.registry import installed_policies, load_policy
from push_planner.scene import BinGeometry, object_from_mesh, PlannerConfig, Scene, SceneObject
from push_planner.synthetic import box_object, random_box_scene
import pytest
import shapely
from shapely import affinity
import trimesh

PAPER = ['quasi_random_paper', 'boundary_shear_paper', 'free_space_paper',
         'max_clearance_paper', 'cluster_diffusion_paper']
CHECKED = PAPER[1:]             # quasi_random_paper is not collision-checked (Section V.A)
CONFIG = PlannerConfig()


def _with_meshes(scene):
    """The same scene with ground-truth meshes (footprints extruded), for the FCL path."""
    objects = []
    for obj in scene.objects:
        bottom = np.column_stack([obj.footprint, np.zeros(len(obj.footprint))])
        mesh = trimesh.convex.convex_hull(np.vstack([bottom, bottom + [0.0, 0.0, obj.height]]))
        objects.append(object_from_mesh(obj.id, mesh))
    return Scene(tuple(objects), scene.bin)


def _as_cloud(scene, rng):
    """The same boxes as segmented clusters: sampled top and side points with 1 mm noise,
    centroid = mean of the points (not the centre of mass), footprint = their hull."""
    objects = []
    for obj in scene.objects:
        polygon = shapely.Polygon(obj.footprint)
        low, high = np.array(polygon.bounds[:2]), np.array(polygon.bounds[2:])
        xy = rng.uniform(low, high, size=(4000, 2))
        xy = xy[shapely.contains_xy(polygon, xy[:, 0], xy[:, 1])][:600]
        top = np.column_stack([xy, np.full(len(xy), obj.height)])
        edge = shapely.get_coordinates(polygon.exterior.interpolate(
            rng.uniform(0.0, polygon.length, 300)))
        side = np.column_stack([edge, rng.uniform(0.0, obj.height, len(edge))])
        points = np.vstack([top, side]) + rng.normal(0.0, 0.001, (len(top) + len(side), 3))
        points[:, :2] = np.clip(points[:, :2], -scene.bin.half_extents, scene.bin.half_extents)
        objects.append(SceneObject(obj.id, points.mean(axis=0), points[:, :2],
                                   float(points[:, 2].max()), points=points))
    return Scene(tuple(objects), scene.bin)


def _sweep(start, end, pusher, length=None):
    """Independent shapely model of the jaws swept from start to end (``length`` of it)."""
    axis = np.asarray(end[:2]) - np.asarray(start[:2])
    length = float(np.linalg.norm(axis)) if length is None else length
    rect = shapely.box(-pusher.depth / 2, -pusher.width / 2, length + pusher.depth / 2,
                       pusher.width / 2)
    rect = affinity.rotate(rect, math.degrees(math.atan2(axis[1], axis[0])), origin=(0, 0))
    return affinity.translate(rect, start[0], start[1])


def _inside_bin(scene, plan, config=CONFIG):
    half = scene.bin.half_extents
    interior = shapely.box(-half[0], -half[1], half[0], half[1]).buffer(1e-9)
    assert interior.contains(_sweep(plan.start, plan.end, config.pusher)), 'crosses a wall'
    assert plan.start[2] == plan.end[2] == config.push_height


def _check_safe(scene, plan, config=CONFIG):
    """Inside the bin, start clear of every object, sweep clear of all but the target."""
    _inside_bin(scene, plan, config)
    start = _sweep(plan.start, plan.end, config.pusher, length=0.0)
    sweep = _sweep(plan.start, plan.end, config.pusher)
    for obj in scene.objects:
        if obj.height <= config.push_height:
            continue
        polygon = shapely.Polygon(obj.footprint)
        assert not start.intersects(polygon), f'start inside object {obj.id}'
        if obj.id != plan.object_id:
            assert not sweep.intersects(polygon), f'sweeps through object {obj.id}'


def test_the_five_are_installed_as_the_functions_of_paper_policies():
    assert set(PAPER) <= set(installed_policies())
    for name in PAPER:
        assert load_policy(name) is getattr(paper_policies, name)


# -- the closest pair: centres of mass, not footprint gaps (V.B, V.C) ---------------------

def _gap_versus_centre():
    """Two long boxes touching (centres 0.08 m apart) and two narrow ones 1 cm apart
    (centres 0.03 m apart): closest by gap is (0, 1), by centre distance (2, 3)."""
    return Scene((box_object(0, [-0.12, 0.07], [0.04, 0.02], 0.04),
                  box_object(1, [-0.04, 0.07], [0.04, 0.02], 0.04),
                  box_object(2, [0.06, -0.06], [0.01, 0.03], 0.04),
                  box_object(3, [0.09, -0.06], [0.01, 0.03], 0.04)))


def test_closest_centre_pair_is_not_the_closest_footprint_pair():
    scene = _gap_versus_centre()
    centres = np.array([o.centroid for o in scene.objects])
    assert closest_centre_pair(centres) == (2, 3)
    assert closest_pair([o.footprint for o in scene.objects], scene.centroids_xy) == (0, 1)


def test_closest_centre_pair_uses_the_3d_centres():
    # 2D, (0, 1) are 1 cm apart; 1 sits 8 cm higher, so in 3D (0, 2) are closest (3 cm).
    centres = [[0.0, 0.0, 0.02], [0.01, 0.0, 0.10], [0.03, 0.0, 0.02]]
    assert closest_centre_pair(centres) == (0, 2)
    # Ties go to the lower rows.
    assert closest_centre_pair([[0.0, 0.0, 0.0], [0.02, 0.0, 0.0], [0.04, 0.0, 0.0]]) == (0, 1)


@pytest.mark.parametrize('meshes', [False, True])
def test_boundary_shear_paper_shears_the_pair_closest_by_centre(meshes):
    scene = _gap_versus_centre()
    scene = _with_meshes(scene) if meshes else scene
    paper = plan_push(scene, 'boundary_shear_paper', CONFIG)
    ours = plan_push(scene, 'boundary_shear', CONFIG)
    assert isinstance(paper, PushPlan) and isinstance(ours, PushPlan), (paper, ours)
    assert paper.object_id in (2, 3) and ours.object_id in (0, 1)
    # Along the boundary of 2 and 3 (perpendicular to the x axis joining their centres),
    # through the target's centre.
    assert abs(paper.direction[0]) < 1e-6
    target = scene.objects[paper.object_id].xy
    assert abs(paper.start[0] - target[0]) < 1e-6
    context = PlanContext(scene, CONFIG)
    free = context.free_space(scene.ids.index(paper.object_id), 'squared').direction
    assert paper.score == pytest.approx(paper.direction @ free)
    _check_safe(scene, paper)


@pytest.mark.parametrize('meshes', [False, True])
def test_free_space_paper_pushes_a_fixed_length_towards_the_squared_penalty_point(meshes):
    scene = _gap_versus_centre()
    scene = _with_meshes(scene) if meshes else scene
    paper = plan_push(scene, 'free_space_paper', CONFIG)
    ours = plan_push(scene, 'free_space', CONFIG)
    assert isinstance(paper, PushPlan) and isinstance(ours, PushPlan), (paper, ours)
    context = PlanContext(scene, CONFIG)
    points = {row: context.free_space(row, 'squared') for row in (2, 3)}
    # Step 5: the object whose current centre is nearer its free-space point.
    row = min(points, key=lambda r: points[r].distance)
    assert points[2].distance != pytest.approx(points[3].distance)
    assert paper.object_id == scene.ids[row]
    assert paper.score == pytest.approx(-points[row].distance)
    # Step 4: of the exact direction to p_i and the 16 uniform ones, every direction
    # closer to it than the chosen one is blocked (independent shapely model).
    directions = np.vstack([points[row].direction, unit_directions(CONFIG.n_directions)])
    cosines = directions @ points[row].direction
    chosen = paper.direction @ points[row].direction
    candidates = candidate_pushes(context, np.full(len(directions), row), directions)
    closer = np.flatnonzero(cosines > chosen + 1e-9)
    assert len(closer) >= 1                    # the exact direction is among the blocked
    for k in closer:
        plan = PushPlan(np.append(candidates.starts[k], CONFIG.push_height),
                        np.append(candidates.ends[k], CONFIG.push_height), paper.object_id,
                        'free_space_paper', 0.0)
        with pytest.raises(AssertionError):
            _check_safe(scene, plan)
    # The push has the fixed length (ours stops at the free-space point).
    assert np.linalg.norm(paper.end - paper.start) == pytest.approx(CONFIG.push_length)
    assert ours.object_id in (0, 1)
    _check_safe(scene, paper)


def test_squared_penalty_stops_nearer_than_the_linear_one():
    # One 2 x 2 cm box 2 cm from the -x wall, weight 0.5: d_min grows with slope 1 up
    # to 0.14 m (the y walls) at x = -0.05. Linear (slope 0.5 < 1): p at x = -0.05.
    # Squared, lambda_2 = 0.5 / 0.1 = 5 /m: 1 = 2 * 5 * |p - c|, p at x = -0.07.
    scene = Scene((box_object(0, [-0.17, 0.0], [0.01, 0.01], 0.04),))
    config = PlannerConfig(free_space_weight=0.5)
    context = PlanContext(scene, config)
    linear, squared = context.free_space(0), context.free_space(0, 'squared')
    assert_allclose(linear.point, [-0.05, 0.0], atol=0.0041)
    assert_allclose(squared.point, [-0.07, 0.0], atol=0.0041)
    assert context.free_space(0, 'linear') is linear            # cached per penalty


def test_free_space_point_rejects_an_unknown_penalty():
    grid = FloorGrid.from_bin(BinGeometry(), 0.004)
    footprint = box_object(0, [0.0, 0.0], [0.01, 0.01], 0.04).footprint
    with pytest.raises(ValueError, match=r"expected penalty one of \['linear', 'squared'\], "
                                         r"got 'cubic'"):
        free_space_point(grid, object_masks(grid, [footprint]), 0, footprint,
                         np.zeros(2), 0.2, 'cubic')


# -- max clearance without the 1 mm floor (V.D) ----------------------------------------

def _touching_behind():
    """Box 0 has box 1 touching its back (off its centre line, so the jaws pass beside
    it) and box 2 5 mm ahead; box 3 sits alone 26 mm from the -x wall."""
    return Scene((box_object(0, [-0.05, 0.0], [0.05, 0.03], 0.04),
                  box_object(1, [-0.11, 0.025], [0.01, 0.01], 0.04),
                  box_object(2, [0.015, 0.0], [0.01, 0.03], 0.04),
                  box_object(3, [-0.164, -0.12], [0.01, 0.01], 0.04)))


@pytest.mark.parametrize('backend', ['image', 'fcl'])
def test_max_clearance_paper_prefers_a_push_with_nothing_behind(backend):
    scene = _touching_behind()
    config = PlannerConfig(collision_backend=backend)
    paper = plan_push(scene, 'max_clearance_paper', config)
    ours = plan_push(scene, 'max_clearance', config)
    # Ours: box 3 along +x, forward 0.354 / backward 0.026 = 13.6, beats box 0's best
    # 0.013 / max(0, 1 mm) = 13.07. The paper's ratio for box 0 is forward / 0 = inf.
    assert ours.object_id == 3 and ours.score == pytest.approx(0.354 / 0.026)
    assert_allclose(ours.direction, [1.0, 0.0], atol=1e-12)
    assert paper.object_id == 0 and paper.score == math.inf
    assert_allclose(paper.direction, unit_directions(16)[3], atol=1e-12)   # 67.5 degrees
    fps = [o.footprint for o in scene.objects]
    forward, backward = translation_clearance(fps, 0, scene.bin.half_extents,
                                              np.array([paper.direction, -paper.direction]))
    assert backward == 0.0 and forward == pytest.approx(0.013, abs=1e-3)
    _check_safe(scene, paper, config)


def test_clearance_ratios_without_a_floor():
    forward = np.array([0.02, 0.02, 0.0, 0.0, 0.05])
    backward = np.array([0.01, 0.0, 0.0, 0.01, 0.0005])
    assert clearance_ratios(forward, backward).tolist() == [2.0, math.inf, 0.0, 0.0, 100.0]


def test_max_clearance_paper_uses_16_directions_whatever_n_directions_says():
    scene = _touching_behind()
    paper = plan_push(scene, 'max_clearance_paper', PlannerConfig(n_directions=5))
    assert_allclose(paper.direction, unit_directions(16)[3], atol=1e-12)


# -- cluster diffusion with singletons (V.E) --------------------------------------------

@pytest.mark.parametrize('meshes', [False, True])
def test_cluster_diffusion_paper_pushes_a_singleton_towards_free_space(meshes):
    # 0.36 m apart: two clusters of one. Ours has no cluster of two and refuses.
    scene = Scene((box_object(0, [0.15, 0.10], [0.02, 0.02], 0.04),
                   box_object(1, [-0.15, -0.10], [0.02, 0.02], 0.04)))
    scene = _with_meshes(scene) if meshes else scene
    ours = plan_push(scene, 'cluster_diffusion', CONFIG)
    assert isinstance(ours, PlanFailure) and 'no cluster of two or more' in ours.reason
    paper = plan_push(scene, 'cluster_diffusion_paper', CONFIG)
    free = PlanContext(scene, CONFIG).free_space(0, 'squared').direction
    # Both singletons score cosine 1; the tie goes to the first candidate, object 0,
    # pushed along its direction of most free space (towards the bin's middle).
    assert paper.object_id == 0 and paper.score == pytest.approx(1.0)
    assert_allclose(paper.direction, free, atol=1e-9)
    assert paper.direction[0] < 0.0 and paper.direction[1] < 0.0
    _check_safe(scene, paper)


def test_cluster_diffusion_paper_plans_on_one_object():
    scene = Scene((box_object(0, [0.12, 0.0], [0.02, 0.02], 0.04),))
    assert plan_push(scene, 'cluster_diffusion', CONFIG) == PlanFailure(
        'cluster_diffusion needs at least two objects, got 1', 'cluster_diffusion')
    paper = plan_push(scene, 'cluster_diffusion_paper', CONFIG)
    assert paper.object_id == 0 and paper.direction[0] < -0.99
    _check_safe(scene, paper)


def test_cluster_diffusion_paper_prefers_the_singleton_to_a_cluster_member():
    # A pair 8.5 cm apart (one cluster) and a singleton 0.2 m away.
    scene = Scene((box_object(0, [-0.11, 0.03], [0.015, 0.015], 0.04),
                   box_object(1, [-0.03, 0.0], [0.015, 0.015], 0.04),
                   box_object(2, [0.12, 0.08], [0.015, 0.015], 0.04)))
    context = PlanContext(scene, CONFIG)
    centre = scene.centroids_xy[:2].mean(axis=0)
    cosines = [(scene.centroids_xy[r] - centre) / np.linalg.norm(scene.centroids_xy[r] - centre)
               @ context.free_space(r, 'squared').direction for r in (0, 1)]
    assert max(cosines) < 0.99                   # the members' pushes score below 1
    ours = plan_push(scene, 'cluster_diffusion', CONFIG)
    paper = plan_push(scene, 'cluster_diffusion_paper', CONFIG)
    assert ours.object_id == 1 and ours.score == pytest.approx(cosines[1])
    assert paper.object_id == 2 and paper.score == pytest.approx(1.0)
    assert_allclose(paper.direction, context.free_space(2, 'squared').direction, atol=1e-9)
    _check_safe(scene, paper)


# -- quasi-random: one draw, clipped, unchecked (V.A) -----------------------------------

def _expected_quasi_random(scene, seed, config=CONFIG):
    """The paper's draw recomputed here: object, angle, start behind the footprint."""
    rng = np.random.default_rng(seed)
    row = int(rng.integers(len(scene.objects)))
    angle = rng.uniform(0.0, 2.0 * math.pi)
    d = np.array([math.cos(angle), math.sin(angle)])
    obj = scene.objects[row]
    back = np.max((obj.footprint - obj.xy) @ -d)
    start = obj.xy - (back + 0.5 * config.pusher.depth + config.approach_clearance) * d
    return obj.id, d, start


def test_quasi_random_paper_is_one_unfiltered_draw():
    # Two touching boxes: many random pushes sweep through the neighbour or start in it.
    scene = Scene((box_object(0, [-0.03, 0.0], [0.03, 0.03], 0.04),
                   box_object(1, [0.03, 0.0], [0.03, 0.03], 0.04)))
    unsafe = 0
    for seed in range(40):
        paper = plan_push(scene, 'quasi_random_paper', CONFIG, np.random.default_rng(seed))
        object_id, direction, start = _expected_quasi_random(scene, seed)
        # Centred boxes: the pushes are never clipped here, so all of it is the draw.
        assert paper.object_id == object_id and paper.score == 0.0
        assert_allclose(paper.direction, direction, atol=1e-12)
        assert_allclose(paper.start[:2], start, atol=1e-12)
        assert np.linalg.norm(paper.end - paper.start) == pytest.approx(CONFIG.push_length)
        _inside_bin(scene, paper)
        other = shapely.Polygon(scene.objects[1 - object_id].footprint)
        unsafe += _sweep(paper.start, paper.end, CONFIG.pusher).intersects(other)
        ours = plan_push(scene, 'quasi_random', CONFIG, np.random.default_rng(seed))
        _check_safe(scene, ours)
    assert 10 <= unsafe < 40      # about half sweep the neighbour: nothing filtered them


def test_the_node_refuses_an_unsafe_quasi_random_paper_draw_and_passes_a_safe_one():
    """The in-process policy is the paper's unchecked draw; /plan_push checks it
    (candidates.plan_problem) before a robot could receive it."""
    from push_planner.candidates import plan_problem
    scene = Scene((box_object(0, [-0.03, 0.0], [0.03, 0.03], 0.04),
                   box_object(1, [0.03, 0.0], [0.03, 0.03], 0.04)))
    msg = conversions.scene_msg_from_scene(scene)
    params = PlannerNodeParams()
    seen = {True: 0, False: 0}
    for seed in range(40):
        paper = plan_push(scene, 'quasi_random_paper', CONFIG, np.random.default_rng(seed))
        other = shapely.Polygon(scene.objects[1 - paper.object_id].footprint)
        unsafe = _sweep(paper.start, paper.end, CONFIG.pusher).intersects(other)
        problem = plan_problem(scene, CONFIG, paper)
        assert (problem is not None) == unsafe, (seed, problem)
        answer = respond(PlanPush.Request(policy='quasi_random_paper', scene=msg), None,
                         params, np.random.default_rng(seed), None)
        assert answer.success == (problem is None), answer.message
        if problem is not None:
            assert answer.message == (
                f'quasi_random_paper: the drawn push of object {paper.object_id} is not sent '
                f'to a robot: {problem} (the literal baseline of the paper is neither '
                'collision-checked nor redrawn)')
        seen[answer.success] += 1
    assert seen[True] >= 5 and seen[False] >= 5
    inside = PushPlan(start=np.array([-0.03, 0.0, 0.015]), end=np.array([0.05, 0.0, 0.015]),
                      object_id=0, policy='p', score=0.0)
    assert plan_problem(scene, CONFIG, inside) == 'its start lies inside its target 0'


def _angle(seed, n_objects=1):
    """The angle quasi_random_paper draws with ``seed`` (after the object)."""
    rng = np.random.default_rng(seed)
    rng.integers(n_objects)
    return rng.uniform(0.0, 2.0 * math.pi)


def _seed_with_angle(condition):
    return next(s for s in range(1000) if condition(_angle(s)))


def test_quasi_random_paper_clips_to_the_bin():
    # A box 15 mm from the +x wall pushed towards it: the end stops at the jaws' bound.
    scene = Scene((box_object(0, [0.165, 0.0], [0.02, 0.02], 0.04),))
    seed = _seed_with_angle(lambda a: math.cos(a) > 0.999)
    paper = plan_push(scene, 'quasi_random_paper', CONFIG, np.random.default_rng(seed))
    half_x = 0.5 * (CONFIG.pusher.depth * abs(paper.direction[0])
                    + CONFIG.pusher.width * abs(paper.direction[1]))
    assert paper.end[0] == pytest.approx(0.20 - half_x, abs=1e-12)
    assert np.linalg.norm(paper.end - paper.start) < CONFIG.push_length
    _inside_bin(scene, paper)


def test_quasi_random_paper_fails_when_nothing_is_left_after_clipping():
    # A thin box against the +y wall, pushed along it: the line lies outside the jaws'
    # bound (10 mm from the wall) all the way. Not redrawn.
    scene = Scene((box_object(7, [0.0, 0.145], [0.03, 0.005], 0.04),))
    seed = _seed_with_angle(lambda a: abs(math.sin(a)) < 0.02)
    result = plan_push(scene, 'quasi_random_paper', CONFIG, np.random.default_rng(seed))
    assert isinstance(result, PlanFailure) and result.policy == 'quasi_random_paper'
    assert result.reason.startswith('quasi_random_paper: the drawn push of object 7 at ')
    assert result.reason.endswith('lies outside the bin once clipped (not redrawn, '
                                  'Section V.A)')


def test_clip_segment_to_box():
    bounds = np.array([0.1, 0.05])
    start, end = clip_segment_to_box(np.array([-0.2, 0.0]), np.array([0.2, 0.0]), bounds)
    assert_allclose([start, end], [[-0.1, 0.0], [0.1, 0.0]], atol=1e-15)
    start, end = clip_segment_to_box(np.array([0.0, 0.0]), np.array([0.2, 0.2]), bounds)
    assert_allclose([start, end], [[0.0, 0.0], [0.05, 0.05]], atol=1e-15)
    assert clip_segment_to_box(np.array([-0.2, 0.06]), np.array([0.2, 0.06]), bounds) is None
    assert clip_segment_to_box(np.array([0.2, 0.2]), np.array([0.3, 0.0]), bounds) is None


# -- every policy: clouds, backends, seeds, failures, bad input -------------------------

@pytest.mark.parametrize('form', ['footprints', 'meshes', 'cloud'])
@pytest.mark.parametrize('name', PAPER)
def test_random_heaps_give_safe_pushes_in_every_scene_form(name, form):
    planned = 0
    for seed in range(8):
        rng = np.random.default_rng(2000 + seed)
        scene = random_box_scene(int(rng.integers(2, 9)), rng, spread=rng.uniform(0.6, 1.0),
                                 max_tries=10000)
        scene = {'footprints': lambda s: s, 'meshes': _with_meshes,
                 'cloud': lambda s: _as_cloud(s, rng)}[form](scene)
        result = plan_push(scene, name, CONFIG, np.random.default_rng(seed))
        if isinstance(result, PlanFailure):
            assert result.policy == name and result.reason.startswith(name)
            continue
        planned += 1
        assert result.policy == name and result.object_id in scene.ids
        if name in CHECKED:
            _check_safe(scene, result)
        else:
            _inside_bin(scene, result)
    assert planned >= 5, f'{name} planned on {planned} of 8 heaps'


@pytest.mark.parametrize('name', PAPER)
def test_same_seed_same_push(name):
    scene = random_box_scene(8, np.random.default_rng(3))
    first = plan_push(scene, name, CONFIG, np.random.default_rng(9))
    second = plan_push(scene, name, CONFIG, np.random.default_rng(9))
    assert isinstance(first, PushPlan), first
    assert first.start.tolist() == second.start.tolist()
    assert first.end.tolist() == second.end.tolist()
    assert (first.object_id, first.score) == (second.object_id, second.score)


def test_quasi_random_paper_varies_with_the_seed():
    scene = random_box_scene(8, np.random.default_rng(3))
    pushes = {tuple(plan_push(scene, 'quasi_random_paper', CONFIG,
                              np.random.default_rng(s)).start) for s in range(6)}
    assert len(pushes) == 6


@pytest.mark.parametrize('name', ['boundary_shear_paper', 'free_space_paper'])
def test_pair_policies_need_two_objects(name):
    scene = Scene((box_object(0, [0.0, 0.0], [0.02, 0.02], 0.04),))
    assert plan_push(scene, name, CONFIG) == PlanFailure(
        f'{name} needs at least two objects, got 1', name)


def test_boundary_shear_paper_refuses_a_stacked_pair():
    # Closest by centre (4 cm, one above the other): no line joins them on the floor.
    lower = box_object(0, [0.0, 0.0], [0.03, 0.03], 0.04).footprint
    upper = box_object(0, [0.0, 0.0], [0.02, 0.02], 0.08).footprint
    scene = Scene((SceneObject(4, [0.0, 0.0, 0.02], lower, 0.04),
                   SceneObject(5, [0.0, 0.0, 0.06], upper, 0.08),
                   box_object(6, [0.12, 0.0], [0.02, 0.02], 0.04)))
    assert plan_push(scene, 'boundary_shear_paper', CONFIG) == PlanFailure(
        'boundary_shear_paper: objects 4 and 5 have the same centroid', 'boundary_shear_paper')


def test_bad_input_raises_and_the_node_answers_false():
    scene = random_box_scene(4, np.random.default_rng(1))
    with pytest.raises(ValueError, match='expected scene as Scene, got list'):
        plan_push(list(scene.objects), 'free_space_paper', CONFIG)
    with pytest.raises(ValueError, match=r'expected centroids of shape \(n, 3\) with n >= 2'):
        closest_centre_pair([[0.0, 0.0, 0.0]])
    message = conversions.scene_msg_from_scene(scene)
    message.objects[1].centroid.y = float('nan')
    for name in PAPER:
        answer = respond(PlanPush.Request(policy=name, scene=message), None,
                         PlannerNodeParams(), np.random.default_rng(0))
        assert not answer.success
        assert 'finite object' in answer.message and 'centroid' in answer.message, (
            answer.message)
        good = respond(PlanPush.Request(policy=name,
                                        scene=conversions.scene_msg_from_scene(scene)),
                       None, PlannerNodeParams(), np.random.default_rng(0))
        assert good.success and good.push.policy == name, good.message
