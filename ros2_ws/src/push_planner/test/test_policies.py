"""Tests of push_planner.policies: the five Section V policies and plan_push."""

import math

import numpy as np
from numpy.testing import assert_allclose
from push_planner import policies
from push_planner.policies import plan_push, PlanFailure, PushPlan
from push_planner.registry import installed_policies, load_policy
from push_planner.scene import BinGeometry, object_from_mesh, PlannerConfig, Scene
from push_planner.synthetic import box_object, random_box_scene
import pytest
import shapely
from shapely import affinity
import trimesh

# The five of Section V (push_planner's own; finger_clearance has test_clearance.py,
# the plugins of other packages their own tests).
NAMES = ['boundary_shear', 'cluster_diffusion', 'free_space', 'max_clearance', 'quasi_random']
CONFIG = PlannerConfig()


def test_the_five_policies_are_installed_as_the_functions_of_this_module():
    assert set(NAMES) <= set(installed_policies())
    for name in NAMES:
        assert load_policy(name) is getattr(policies, name)


def _rotate(xy, angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * xy[0] - s * xy[1], s * xy[0] + c * xy[1]])


def _with_meshes(scene):
    """The same scene with ground-truth meshes (footprints extruded), for the FCL path."""
    objects = []
    for obj in scene.objects:
        bottom = np.column_stack([obj.footprint, np.zeros(len(obj.footprint))])
        prism = np.vstack([bottom, bottom + [0.0, 0.0, obj.height]])
        mesh = trimesh.convex.convex_hull(prism)
        objects.append(object_from_mesh(obj.id, mesh))
    return Scene(tuple(objects), scene.bin)


def _touching_pair(angle=0.0):
    """Two 0.06 x 0.04 boxes touching along a line through the bin centre."""
    return Scene(tuple(box_object(i, _rotate([x, 0.0], angle), [0.03, 0.02], 0.04, angle)
                       for i, x in enumerate((-0.03, 0.03))))


def _line_distance(plan, point):
    """Distance from a floor point to the line of a push."""
    d = plan.direction
    offset = np.asarray(point) - plan.start[:2]
    return abs(d[0] * offset[1] - d[1] * offset[0])


@pytest.mark.parametrize('angle', [0.0, 0.5, -1.2])
@pytest.mark.parametrize('meshes', [False, True])
def test_boundary_shear_pushes_along_the_boundary_through_a_centre(angle, meshes):
    scene = _touching_pair(angle)
    scene = _with_meshes(scene) if meshes else scene
    plan = plan_push(scene, 'boundary_shear', CONFIG)
    assert isinstance(plan, PushPlan), plan
    joining = _rotate([1.0, 0.0], angle)
    # Meshes carry float32-level noise through their hulls and mass centres: 1 um.
    assert abs(plan.direction @ joining) < 1e-6             # along the contact boundary
    target = scene.objects[scene.ids.index(plan.object_id)]
    assert _line_distance(plan, target.xy) < 1e-6           # through the target's centre
    assert plan.policy == 'boundary_shear'
    assert -1.0 <= plan.score <= 1.0


@pytest.mark.parametrize('meshes', [False, True])
@pytest.mark.parametrize('name', ['free_space', 'max_clearance'])
def test_object_near_wall_is_pushed_away_from_it(name, meshes):
    # 0.03 m between the box and the +x wall: room for the jaws behind it.
    scene = Scene((box_object(0, [0.15, 0.0], [0.02, 0.02], 0.04),))
    scene = _with_meshes(scene) if meshes else scene
    plan = plan_push(scene, name, CONFIG)
    assert isinstance(plan, PushPlan), plan
    assert plan.direction[0] < -0.9
    assert _line_distance(plan, [0.15, 0.0]) < 1e-6


def test_free_space_push_ends_near_the_free_space_point():
    scene = Scene((box_object(0, [0.15, 0.0], [0.02, 0.02], 0.04),))
    plan = plan_push(scene, 'free_space', CONFIG)
    # Free-space point (0.05, 0): d_min 0.13 m, penalty 0.2 * 0.1 m (see test_free_space).
    assert_allclose(plan.direction, [-1.0, 0.0], atol=1e-9)
    moved = 0.15 + plan.direction[0] * (np.linalg.norm(plan.end - plan.start)
                                        - CONFIG.approach_clearance)
    assert moved == pytest.approx(0.05, abs=2 * CONFIG.free_space_resolution)
    assert plan.score == pytest.approx(-abs(moved - 0.05), abs=1e-9)


def _clump(radius=0.05, half=0.02):
    angles = np.deg2rad([90.0, 210.0, 330.0])
    return Scene(tuple(box_object(i, radius * np.array([math.cos(a), math.sin(a)]),
                                  [half, half], 0.04) for i, a in enumerate(angles)))


@pytest.mark.parametrize('meshes', [False, True])
def test_cluster_diffusion_pushes_outward_from_the_clump(meshes):
    scene = _clump()
    scene = _with_meshes(scene) if meshes else scene
    plan = plan_push(scene, 'cluster_diffusion', CONFIG)
    assert isinstance(plan, PushPlan), plan
    target = scene.objects[scene.ids.index(plan.object_id)]
    outward = target.xy - scene.centroids_xy.mean(axis=0)
    assert_allclose(plan.direction, outward / np.linalg.norm(outward), atol=1e-6)
    assert _line_distance(plan, target.xy) < 1e-6
    assert plan.score > 0.5          # outward is also towards the object's free space


def test_cluster_diffusion_score_is_cosine_with_free_space_direction():
    scene = _clump()
    context = policies.PlanContext(scene, CONFIG)
    plan = policies.cluster_diffusion(context, np.random.default_rng(0))
    row = scene.ids.index(plan.object_id)
    assert plan.score == pytest.approx(plan.direction @ context.free_space(row).direction)
    others = [plan.direction @ context.free_space(r).direction for r in range(3)]
    assert plan.score == pytest.approx(max(others), abs=1e-6) or plan.score <= max(others)


def test_cluster_diffusion_says_why_when_every_way_away_is_zero():
    """Two objects whose centroids coincide (a small box on a large one, crossing thin
    plates) form a cluster with no direction away from its centre: the reason says so,
    not 'no cluster'."""
    scene = Scene((box_object(0, [0.0, 0.0], [0.04, 0.005], 0.03),
                   box_object(1, [0.0, 0.0], [0.005, 0.04], 0.04)))
    plan = plan_push(scene, 'cluster_diffusion', CONFIG, np.random.default_rng(0))
    assert isinstance(plan, PlanFailure)
    assert plan.reason == ('cluster_diffusion: every clustered object has its centroid at '
                           'its cluster centre (no way away from it)')
    apart = Scene((box_object(0, [-0.15, 0.0], [0.01, 0.01], 0.03),
                   box_object(1, [0.15, 0.0], [0.01, 0.01], 0.03)))
    assert 'no cluster of two or more objects within cluster_distance' in plan_push(
        apart, 'cluster_diffusion', CONFIG, np.random.default_rng(0)).reason


def test_quasi_random_is_reproducible_by_seed_and_varies_with_it():
    scene = random_box_scene(6, np.random.default_rng(11))
    first = plan_push(scene, 'quasi_random', CONFIG, np.random.default_rng(5))
    again = plan_push(scene, 'quasi_random', CONFIG, np.random.default_rng(5))
    assert_allclose(first.start, again.start)
    assert_allclose(first.end, again.end)
    assert first.object_id == again.object_id
    default = plan_push(scene, 'quasi_random', PlannerConfig(seed=5))
    assert_allclose(default.start, first.start)
    starts = {tuple(np.round(plan_push(scene, 'quasi_random', CONFIG,
                                       np.random.default_rng(s)).start, 6)) for s in range(6)}
    assert len(starts) >= 4


@pytest.mark.parametrize('seed', range(40))
def test_quasi_random_stays_inside_the_bin(seed):
    rng = np.random.default_rng(seed)
    scene = random_box_scene(int(rng.integers(1, 8)), rng)
    plan = plan_push(scene, 'quasi_random', CONFIG, rng)
    assert isinstance(plan, PushPlan), plan
    reach = 0.5 * math.hypot(CONFIG.pusher.depth, CONFIG.pusher.width)
    for point in (plan.start, plan.end):
        assert np.all(np.abs(point[:2]) <= scene.bin.half_extents - 0.5 * CONFIG.pusher.width
                      + 1e-12) or np.all(np.abs(point[:2]) <= scene.bin.half_extents - reach)
        assert point[2] == CONFIG.push_height
    assert np.linalg.norm(plan.end - plan.start) <= CONFIG.push_length + 1e-12


def _pusher_rectangle(start, end, pusher, length=None):
    """Independent shapely model of the jaws swept from start to end (``length`` of it)."""
    axis = np.asarray(end[:2]) - np.asarray(start[:2])
    length = float(np.linalg.norm(axis)) if length is None else length
    angle = math.degrees(math.atan2(axis[1], axis[0]))
    rect = shapely.box(-pusher.depth / 2, -pusher.width / 2,
                       length + pusher.depth / 2, pusher.width / 2)
    rect = affinity.rotate(rect, angle, origin=(0, 0))
    return affinity.translate(rect, start[0], start[1])


def _check_push_is_safe(scene, plan, config):
    """No start inside an object, no wall crossed, no non-target object swept."""
    pusher = config.pusher
    obstacles = {o.id: shapely.Polygon(o.footprint) for o in scene.objects
                 if o.height > config.push_height}
    start_box = _pusher_rectangle(plan.start, plan.end, pusher, length=0.0)
    sweep = _pusher_rectangle(plan.start, plan.end, pusher)
    half = scene.bin.half_extents
    interior = shapely.box(-half[0], -half[1], half[0], half[1]).buffer(1e-9)
    assert interior.contains(sweep), 'push crosses a wall'
    for object_id, polygon in obstacles.items():
        assert not start_box.intersects(polygon), f'start inside object {object_id}'
        if object_id != plan.object_id:
            assert not sweep.intersects(polygon), f'sweeps through object {object_id}'
    assert plan.start[2] == plan.end[2] == config.push_height
    assert np.linalg.norm(plan.end - plan.start) >= config.approach_clearance + (
        config.min_travel) - 1e-9


@pytest.mark.parametrize('meshes', [False, True])
@pytest.mark.parametrize('name', NAMES)
def test_no_push_starts_in_an_object_crosses_a_wall_or_sweeps_an_object(name, meshes):
    planned = 0
    for seed in range(12):
        rng = np.random.default_rng(1000 + seed)
        scene = random_box_scene(int(rng.integers(2, 11)), rng, spread=rng.uniform(0.5, 1.0),
                                 max_tries=10000)
        scene = _with_meshes(scene) if meshes else scene
        result = plan_push(scene, name, CONFIG, rng)
        if isinstance(result, PushPlan):
            planned += 1
            _check_push_is_safe(scene, result, CONFIG)
            assert result.object_id in scene.ids and result.policy == name
        else:
            assert result.reason.startswith(name)
    # Random heaps do leave room: the check above must have run on most of them.
    assert planned >= 6


def _packed_bin():
    """Two boxes filling a small bin: no place for the jaws anywhere."""
    bin_geometry = BinGeometry((0.10, 0.06, 0.10))
    return Scene((box_object(0, [-0.025, 0.0], [0.025, 0.03], 0.04),
                  box_object(1, [0.025, 0.0], [0.025, 0.03], 0.04)), bin_geometry)


# And the paper-literal ones (test_paper_policies.py) but quasi_random_paper, which is not
# collision-checked (Section V.A).
@pytest.mark.parametrize('name', NAMES + ['boundary_shear_paper', 'free_space_paper',
                                          'max_clearance_paper', 'cluster_diffusion_paper'])
def test_no_collision_free_push_is_a_failure_with_reason(name):
    result = plan_push(_packed_bin(), name, CONFIG)
    assert isinstance(result, PlanFailure) and result.policy == name
    assert result.reason.startswith(f'{name}: ')
    assert 'no collision-free push among' in result.reason


def test_touching_row_cannot_be_diffused():
    result = plan_push(_touching_pair(), 'cluster_diffusion', CONFIG)
    assert isinstance(result, PlanFailure)
    assert 'no collision-free push among 2 candidates' in result.reason
    assert '2 collide' in result.reason


@pytest.mark.parametrize('name', ['boundary_shear', 'cluster_diffusion'])
def test_single_object_policies_that_need_two(name):
    scene = Scene((box_object(0, [0.0, 0.0], [0.02, 0.02], 0.04),))
    result = plan_push(scene, name, CONFIG)
    assert result == PlanFailure(f'{name} needs at least two objects, got 1', name)


@pytest.mark.parametrize('name', ['quasi_random', 'free_space', 'max_clearance'])
def test_single_object_policies_that_plan(name):
    scene = Scene((box_object(0, [0.05, 0.05], [0.02, 0.02], 0.04),))
    plan = plan_push(scene, name, CONFIG)
    assert isinstance(plan, PushPlan) and plan.object_id == 0
    _check_push_is_safe(scene, plan, CONFIG)


def test_far_apart_objects_have_no_cluster():
    scene = Scene((box_object(0, [-0.12, 0.0], [0.02, 0.02], 0.04),
                   box_object(1, [0.12, 0.0], [0.02, 0.02], 0.04)))
    result = plan_push(scene, 'cluster_diffusion', CONFIG)
    assert 'no cluster of two or more objects within cluster_distance 0.1 m' in result.reason


@pytest.mark.parametrize('name', NAMES)
def test_same_input_same_push(name):
    scene = random_box_scene(10, np.random.default_rng(3))
    first = plan_push(scene, name, CONFIG, np.random.default_rng(9))
    second = plan_push(scene, name, CONFIG, np.random.default_rng(9))
    assert type(first) is type(second)
    if isinstance(first, PushPlan):
        assert_allclose(first.start, second.start)
        assert_allclose(first.end, second.end)
        assert (first.object_id, first.score) == (second.object_id, second.score)


@pytest.mark.parametrize('name', ['boundary_shear', 'max_clearance', 'cluster_diffusion'])
def test_fcl_and_image_backends_agree_on_clear_scenes(name):
    # (free_space is left out: its best direction is often the first one clear of a
    # neighbour, where the image check's one-pixel margin picks the next direction.)
    for scene in (_clump(), _touching_pair(0.3)):
        image = plan_push(scene, name, CONFIG)
        full = plan_push(_with_meshes(scene), name, CONFIG)
        assert type(image) is type(full)
        if isinstance(image, PushPlan):
            assert image.object_id == full.object_id
            assert_allclose(image.direction, full.direction, atol=0.05)


def test_bad_inputs_raise():
    scene = _clump()
    with pytest.raises(ValueError, match=r"expected policy one of \[.*'quasi_random'.*\], "
                                         r"got 'shove'"):
        plan_push(scene, 'shove', CONFIG)
    with pytest.raises(ValueError, match='expected policy one of .* got None'):
        plan_push(scene, None, CONFIG)
    with pytest.raises(ValueError, match='expected scene as Scene, got list'):
        plan_push(list(scene.objects), 'free_space', CONFIG)
    with pytest.raises(ValueError, match='expected config as PlannerConfig, got dict'):
        plan_push(scene, 'free_space', {'push_length': 0.1})


@pytest.mark.parametrize('name', NAMES)
def test_objects_below_push_height_are_not_targets(name):
    # A 1 cm plate beside a 4 cm box: the jaws at 1.5 cm pass over the plate.
    scene = Scene((box_object(0, [-0.03, 0.0], [0.03, 0.02], 0.01),
                   box_object(1, [0.03, 0.0], [0.03, 0.02], 0.04),
                   box_object(2, [0.03, 0.06], [0.02, 0.02], 0.04)))
    result = plan_push(scene, name, CONFIG)
    if isinstance(result, PushPlan):
        assert result.object_id != 0
        _check_push_is_safe(scene, result, CONFIG)
    else:
        # Box 1's two shear pushes (the closest pair is plate 0 and box 1) run into box 2.
        assert name == 'boundary_shear'
        assert '2 target an object no taller than push_height' in result.reason
        assert '2 collide' in result.reason


def test_only_flat_objects_fail_naming_push_height():
    scene = Scene((box_object(0, [0.0, 0.0], [0.03, 0.02], 0.01),))
    result = plan_push(scene, 'max_clearance', CONFIG)
    assert isinstance(result, PlanFailure)
    assert '16 target an object no taller than push_height 0.015 m' in result.reason
