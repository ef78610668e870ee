"""Policies of the study: push_planner's registry (the five of Section V) and ours.

Importing this module registers the study's own policies, ``finger_clearance``,
``quality_lookahead`` and ``sim_lookahead``, into push_planner's registry with its
``register_policy`` decorator, so ``plan_push`` and ``push_experiment --policies``
accept them like the five of the paper.

``sim_lookahead`` (ours, the one that beats boundary shear; README "Beyond the paper").
Every policy of Section V bets on a geometric proxy of what a push will do; the proxy
fails when the target rotates, rolls or drags a neighbour. ``sim_lookahead`` instead
collects the candidate pushes of all five policies and the best ``finger_clearance``
pushes, replays each in a pybullet forward model of the planner's scene
(``push_lookahead.forward_model.PushModel``: a box pusher, nominal masses, and a friction
the planner cannot know, so it averages over 0.45, 0.6 and 0.75) and keeps the push
whose predicted scene gets the highest mean Q_o* from grasp_quality (cheaper settings
than the study's measurement, a fixed seed so candidates differ only by geometry). It
optimises the objective the study measures, so it can only lose where the model errs.
Cost: about 1 to 4 s of planning per push on this machine (10 candidates x 3 frictions).

``finger_clearance`` (ours). Grasps are lost when a neighbour or a wall is closer to an
object than the gripper needs: parallel-jaw fingers (about 10 mm pads) must fit beside
the object, a suction cup and its arm must not touch a neighbour. The policy therefore
scores a push by the *finger clearance* it creates over the whole heap: with
``gap_j`` the distance from footprint j to the nearest other footprint or wall and
``c`` the clearance a gripper needs (default 20 mm, one finger diameter),

    score(i, d) = sum_j min(gap_j after, c) - sum_j min(gap_j before, c),

where "after" moves footprint i by the distance it can travel along d before it would
touch anything (``clearance_table``), capped by the push length. Each candidate push
is shortened so that the object stops there instead of being driven into a neighbour
(unlike boundary shear, whose fixed-length push along the boundary often shoves the
pair into a third object or a wall). All objects and ``n_directions`` directions are
candidates; the best collision-free one wins (ties: larger travel, then candidate
order). The capped sum rewards freeing a crowded object and ignores space that no
gripper needs, so the policy does not spread objects that are already graspable.
"""

import numpy as np

from yumi_driver_sim.objects import ObjectParams

#: Clearance a gripper needs beside an object, metres (one YuMi finger diameter).
FINGER_CLEARANCE = 0.02


def registered_policies() -> list[str]:
    """Names of every policy ``plan_push`` accepts (the study's own included), sorted."""
    from push_planner.policies import POLICIES
    return sorted(POLICIES)


def footprint_gaps(footprints: list, half_extents) -> np.ndarray:
    """(n,) distance of each footprint to the nearest other footprint or wall, metres."""
    from push_planner.grouping import footprint_distances
    n = len(footprints)
    walls = np.array([np.min(np.asarray(half_extents)[None, :] - np.abs(f)) for f in footprints])
    if n < 2:
        return np.maximum(walls, 0.0)
    pair = footprint_distances(footprints) + np.diag(np.full(n, np.inf))
    return np.maximum(np.minimum(pair.min(axis=1), walls), 0.0)


def clearance_scores(footprints: list, half_extents, directions, travel,
                     cap: float = FINGER_CLEARANCE) -> np.ndarray:
    """Capped finger-clearance gain of moving footprint i by ``travel[i, k] * d_k``.

    Parameters
    ----------
    footprints : list of n (k_i, 2) float64, metres
    half_extents : (2,) float64
    directions : (m, 2) float64, unit
    travel : (n, m) float64, metres
    cap : float, metres

    Returns
    -------
    (n, m) float64, metres summed over objects
    """
    before = np.minimum(footprint_gaps(footprints, half_extents), cap).sum()
    scores = np.zeros(np.shape(travel))
    for i in range(len(footprints)):
        for k, d in enumerate(directions):
            moved = list(footprints)
            moved[i] = footprints[i] + travel[i, k] * np.asarray(d)
            scores[i, k] = np.minimum(footprint_gaps(moved, half_extents), cap).sum() - before
    return scores


#: Candidates of quality_lookahead: the best finger_clearance pushes and the pushes of
#: these Section V policies.
LOOKAHEAD_POLICIES = ('boundary_shear', 'free_space', 'max_clearance')
LOOKAHEAD_TOP = 6
#: Cheaper grasp evaluation inside the planner (the study measures with its own).
LOOKAHEAD_GRASPS, LOOKAHEAD_SAMPLES = 40, 16
#: Density (kg/m^3) and mass bounds of the sim's objects, for the predicted scene.
DENSITY, MASS_RANGE = ObjectParams.density, ObjectParams.mass_range


def predicted_scene_quality(scene, meshes: list, poses: list, key: int = 0) -> float:
    """Q_o* of ``scene``'s objects as ``meshes`` at ``poses`` (4, 4), the planner's way.

    Masses from the sim's density; the cheaper grasp evaluation of the lookahead
    policies (LOOKAHEAD_GRASPS, LOOKAHEAD_SAMPLES). Every call uses the same seed
    (common random numbers), so candidates differ only by the geometry they predict.
    """
    from grasp_quality.evaluate import evaluate_mesh_scene, QualityParams
    from grasp_quality.scene import MeshObject
    items = [MeshObject(mesh=mesh, pose=pose,
                        mass=float(np.clip(DENSITY * abs(float(mesh.volume)), *MASS_RANGE)),
                        object_id=obj.id)
             for obj, mesh, pose in zip(scene.objects, meshes, poses)]
    params = QualityParams(grasps_per_object=LOOKAHEAD_GRASPS, num_samples=LOOKAHEAD_SAMPLES)
    result = evaluate_mesh_scene(items, scene.bin.size, params, np.random.default_rng(key))
    return float(result.q_overall)


def predicted_quality(scene, row: int, shift, key: int = 0) -> float:
    """Q_o* of ``scene`` with object ``row`` translated by ``shift`` (2,), metres.

    Ground-truth meshes only (``SceneObject.mesh``); see :func:`predicted_scene_quality`.
    """
    poses = [np.eye(4) for _ in scene.objects]
    poses[row][:2, 3] = shift
    return predicted_scene_quality(scene, [o.mesh for o in scene.objects], poses, key)


def clearance_candidates(context) -> tuple:
    """Every object x direction push stopped 2 mm short of contact (finger_clearance's).

    Returns
    -------
    candidates : push_planner.policies.Candidates
        Row-major over (object, direction), ``config.n_directions`` directions.
    scores : (n * m,) float64
        :func:`clearance_scores` of each candidate.
    travel : (n, m) float64
        The target's travel, metres.
    room : (n, m) float64
        ``clearance_table``: how far each object can move along each direction.
    """
    from push_planner import policies as pp
    from push_planner.clearance import clearance_table
    cfg = context.config
    directions = pp.unit_directions(cfg.n_directions)
    half = context.scene.bin.half_extents
    room = clearance_table(context.footprints, half, directions)
    # Stop 2 mm short of contact so the target never shoves a neighbour.
    travel = np.clip(np.minimum(room - 0.002, cfg.push_length - cfg.approach_clearance),
                     0.0, None)
    scores = clearance_scores(context.footprints, half, directions, travel).ravel()
    n, m = travel.shape
    lengths = cfg.approach_clearance + np.maximum(travel.ravel(), cfg.min_travel)
    candidates = pp.candidate_pushes(context, np.repeat(np.arange(n), m),
                                     np.tile(directions, (n, 1)), lengths)
    return candidates, scores, travel, room


#: Candidates of sim_lookahead: these policies' pushes and the best finger_clearance ones.
SIM_LOOKAHEAD_POLICIES = ('quasi_random', 'boundary_shear', 'free_space', 'max_clearance',
                          'cluster_diffusion')
SIM_LOOKAHEAD_TOP = 5
#: Friction coefficients the forward model tries (the heap prior is U(0.4, 0.8), unknown
#: to the planner); a candidate's score is its mean predicted Q_o* over them.
SIM_LOOKAHEAD_FRICTIONS = (0.45, 0.6, 0.75)

_MODEL = None


def push_model():
    """This process's forward model (one pybullet DIRECT client, made on first use)."""
    global _MODEL
    if _MODEL is None:
        from push_lookahead.forward_model import PushModel
        _MODEL = PushModel()
    return _MODEL


def lookahead_candidates(context, rng, policies, top: int, clearance=None) -> list:
    """Distinct collision-free PushPlans: the ``top`` best finger_clearance, then ``policies``.

    ``clearance``: :func:`clearance_candidates` of ``context`` if already computed.
    """
    from push_planner import policies as pp
    cands, scores, _, _ = clearance if clearance is not None else clearance_candidates(context)
    plans = []
    for index in np.lexsort((np.arange(len(scores)), -np.round(scores, 9))):
        if len(plans) >= top:
            break
        if isinstance(pp.first_collision_free(context, cands, np.array([index])), int):
            plans.append(pp.plan_from_candidate(context, cands, int(index), 'candidate', 0.0))
    for name in policies:
        found = pp.POLICIES[name](context, rng)
        if isinstance(found, pp.PushPlan):
            plans.append(found)
    distinct = []
    for plan in plans:
        if not any(np.allclose(plan.start, o.start, atol=1e-6)
                   and np.allclose(plan.end, o.end, atol=1e-6) for o in distinct):
            distinct.append(plan)
    return distinct


def simulated_quality(scene, transforms, key: int = 0) -> float:
    """Q_o* of ``scene`` after the predicted rigid ``transforms`` (n, 4, 4).

    Objects with a mesh keep it; others are footprint prisms; see
    :func:`predicted_scene_quality`.
    """
    from push_lookahead.forward_model import moved_meshes
    return predicted_scene_quality(scene, moved_meshes(scene, transforms),
                                   [np.eye(4) for _ in scene.objects], key)


def _register() -> None:
    from push_planner import policies as pp

    @pp.register_policy('finger_clearance')
    def finger_clearance(context, rng):
        """Push the object whose bounded move frees the most finger clearance (ours)."""
        candidates, flat, travel, _ = clearance_candidates(context)
        order = np.lexsort((np.arange(len(flat)), -np.round(travel.ravel(), 6),
                            -np.round(flat, 9)))
        found = pp.first_collision_free(context, candidates, order)
        if isinstance(found, str):
            return pp.PlanFailure(f'finger_clearance: {found}', 'finger_clearance')
        return pp.plan_from_candidate(context, candidates, found, 'finger_clearance', flat[found])

    @pp.register_policy('quality_lookahead')
    def quality_lookahead(context, rng):
        """Choose among candidate pushes by the grasp quality they are predicted to give.

        Candidates: the LOOKAHEAD_TOP best collision-free finger_clearance pushes and
        the pushes of LOOKAHEAD_POLICIES. Prediction: the target translated by the
        distance it can travel before contact (no rotation, no neighbour motion), then
        grasp_quality on the predicted meshes. Needs ground-truth meshes.
        """
        scene, cfg = context.scene, context.config
        if any(o.mesh is None for o in scene.objects):
            return pp.PlanFailure('quality_lookahead needs ground-truth meshes (state input)',
                                  'quality_lookahead')
        directions = pp.unit_directions(cfg.n_directions)
        clearance = clearance_candidates(context)
        room = clearance[3]
        # Duplicates are dropped: a duplicate predicts the same quality and never wins.
        plans = lookahead_candidates(context, rng, LOOKAHEAD_POLICIES, LOOKAHEAD_TOP, clearance)
        if not plans:
            return pp.PlanFailure('quality_lookahead: no collision-free candidate push',
                                  'quality_lookahead')
        best, best_q = None, -1.0
        for plan in plans:
            row = scene.ids.index(plan.object_id)
            toward = plan.direction
            k = int(np.argmax(directions @ toward))
            shift = toward * float(min(room[row, k], np.linalg.norm(plan.end[:2] - plan.start[:2])
                                       - cfg.approach_clearance))
            q = predicted_quality(scene, row, shift)
            if q > best_q + 1e-12:
                best, best_q = plan, q
        return pp.PushPlan(start=best.start, end=best.end, object_id=best.object_id,
                           policy='quality_lookahead', score=best_q)

    @pp.register_policy('sim_lookahead')
    def sim_lookahead(context, rng):
        """Simulate every candidate push in a forward model; keep the best predicted Q_o*.

        Candidates: the pushes of SIM_LOOKAHEAD_POLICIES and the SIM_LOOKAHEAD_TOP best
        finger_clearance pushes. Prediction: ``push_lookahead.forward_model.PushModel``
        (nominal friction, a box pusher), then grasp_quality on the moved meshes.
        """
        scene, cfg = context.scene, context.config
        plans = lookahead_candidates(context, rng, SIM_LOOKAHEAD_POLICIES, SIM_LOOKAHEAD_TOP)
        if not plans:
            return pp.PlanFailure('sim_lookahead: no collision-free candidate push',
                                  'sim_lookahead')
        model = push_model()
        try:
            model.load(scene, cfg.pusher)
        except ValueError as err:
            return pp.PlanFailure(f'sim_lookahead: {err}', 'sim_lookahead')
        best, best_q = None, -1.0
        for plan in plans:
            q = float(np.mean([simulated_quality(scene, model.predict(plan.start, plan.end, mu))
                               for mu in SIM_LOOKAHEAD_FRICTIONS]))
            if q > best_q + 1e-12:
                best, best_q = plan, q
        return pp.PushPlan(start=best.start, end=best.end, object_id=best.object_id,
                           policy='sim_lookahead', score=best_q)


_register()
