"""Policies that predict a push before choosing it: ``sim_lookahead`` and ``quality_lookahead``.

Both are plugins of push_planner's registry: push_lookahead's setup.py declares them
as entry points of group ``push_planner.policies``, so ``plan_push``, planner_node's
``/plan_push`` and ``push_experiment --policies`` accept them wherever this package
is installed (importing this module registers nothing).

``sim_lookahead`` (ours, the one that beats boundary shear). Every policy of Section V
bets on a geometric proxy of what a push will do; the proxy fails when the target
rotates, rolls or drags a neighbour. ``sim_lookahead`` instead collects the candidate
pushes of all five policies and the best ``finger_clearance`` pushes
(:func:`lookahead_candidates`), replays each in a pybullet forward model of the
planner's scene (:class:`push_lookahead.forward_model.PushForwardModel`: a box
pusher, nominal masses, and a friction the planner cannot know, so it averages over
SIM_LOOKAHEAD_FRICTIONS 0.45, 0.6 and 0.75) and keeps the push whose predicted scene
gets the highest mean Q_o* from grasp_quality (:func:`simulated_quality`: cheaper
settings than the study's measurement, a fixed seed so candidates differ only by
geometry). It optimises the objective the study measures, so it can only lose where
the model errs. Cost: about 25 predictions per push (about 8 candidates x 3
frictions), median 1.3 s in one process and 0.9 s split over two
(``PlannerConfig.lookahead_workers``, planner_node's default 2) on the project's
2-core machine (benchmarks/bench_lookahead.py).

``quality_lookahead`` (ours): the same choice with a cheaper
prediction, the target translated by the distance it can travel before contact (no
rotation, no neighbour motion; :func:`predicted_quality`).
"""

import time

from grasp_quality.evaluate import evaluate_mesh_scene, QualityParams
from grasp_quality.scene import MeshObject
import numpy as np
from push_lookahead.forward_model import moved_meshes, prism_hulls, PushForwardModel
from push_planner.candidates import (first_collision_free, plan_from_candidate, PlanContext,
                                     PlanFailure, PlanResult, PushPlan, unit_directions)
from push_planner.clearance import clearance_candidates
from push_planner.registry import load_policy
from push_sim.objects import ObjectParams

#: Candidates of quality_lookahead: the best finger_clearance pushes and the pushes of
#: these Section V policies.
LOOKAHEAD_POLICIES = ('boundary_shear', 'free_space', 'max_clearance')
LOOKAHEAD_TOP = 6
#: Cheaper grasp evaluation inside the planner (the study measures with its own).
LOOKAHEAD_GRASPS, LOOKAHEAD_SAMPLES = 40, 16
#: Density (kg/m^3) and mass bounds of the sim's objects, for the predicted scene.
DENSITY, MASS_RANGE = ObjectParams.density, ObjectParams.mass_range

#: Candidates of sim_lookahead: these policies' pushes and the best finger_clearance ones.
SIM_LOOKAHEAD_POLICIES = ('quasi_random', 'boundary_shear', 'free_space', 'max_clearance',
                          'cluster_diffusion')
SIM_LOOKAHEAD_TOP = 5
#: Friction coefficients the forward model tries (the heap prior is U(0.4, 0.8), unknown
#: to the planner); a candidate's score is its mean predicted Q_o* over them.
SIM_LOOKAHEAD_FRICTIONS = (0.45, 0.6, 0.75)

_MODEL = None


def shared_forward_model() -> PushForwardModel:
    """This process's forward model (one pybullet DIRECT client, made on first use)."""
    global _MODEL
    if _MODEL is None:
        _MODEL = PushForwardModel()
    return _MODEL


def predicted_scene_quality(scene, meshes: list, poses: list, key: int = 0) -> float:
    """Q_o* of ``scene``'s objects as ``meshes`` at ``poses`` (4, 4), the planner's way.

    Masses from the sim's density; the cheaper grasp evaluation of the lookahead
    policies (LOOKAHEAD_GRASPS, LOOKAHEAD_SAMPLES). Every call uses the same seed
    (common random numbers), so candidates differ only by the geometry they predict.
    """
    items = [MeshObject(mesh=mesh, pose=pose,
                        mass=float(np.clip(DENSITY * abs(float(mesh.volume)), *MASS_RANGE)),
                        object_id=obj.id)
             for obj, mesh, pose in zip(scene.objects, meshes, poses)]
    params = QualityParams(grasps_per_object=LOOKAHEAD_GRASPS, num_samples=LOOKAHEAD_SAMPLES)
    result = evaluate_mesh_scene(items, scene.bin.size, params, np.random.default_rng(key))
    return float(result.q_overall)


def predicted_quality(scene, row: int, shift, key: int = 0, hulls: list | None = None
                      ) -> float:
    """Q_o* of ``scene`` with object ``row`` translated by ``shift`` (2,), metres.

    Objects with a mesh keep it; others are footprint prisms (``hulls``: their
    ``forward_model.prism_hulls``, None: computed here), as :func:`simulated_quality`;
    see :func:`predicted_scene_quality`.
    """
    hulls = prism_hulls(scene) if hulls is None else hulls
    meshes = [o.mesh if o.mesh is not None else hull for o, hull in zip(scene.objects, hulls)]
    poses = [np.eye(4) for _ in scene.objects]
    poses[row][:2, 3] = shift
    return predicted_scene_quality(scene, meshes, poses, key)


def simulated_quality(scene, transforms, key: int = 0, hulls: list | None = None) -> float:
    """Q_o* of ``scene`` after the predicted rigid ``transforms`` (n, 4, 4).

    Objects with a mesh keep it; others are footprint prisms (``hulls``: their
    ``forward_model.prism_hulls``, None: computed here); see
    :func:`predicted_scene_quality`.
    """
    return predicted_scene_quality(scene, moved_meshes(scene, transforms, hulls),
                                   [np.eye(4) for _ in scene.objects], key)


def lookahead_candidates(context: PlanContext, rng: np.random.Generator, policies,
                         top: int, clearance=None) -> list:
    """Distinct collision-free PushPlans: the ``top`` best finger_clearance, then ``policies``.

    ``policies`` are names of installed policies, planned in order with ``rng``;
    ``clearance``: :func:`push_planner.clearance.clearance_candidates` of ``context`` if
    already computed.
    """
    cands, scores, _, _ = clearance if clearance is not None else clearance_candidates(context)
    plans = []
    for index in np.lexsort((np.arange(len(scores)), -np.round(scores, 9))):
        if len(plans) >= top:
            break
        if isinstance(first_collision_free(context, cands, np.array([index])), int):
            plans.append(plan_from_candidate(context, cands, int(index), 'candidate', 0.0))
    for name in policies:
        found = load_policy(name)(context, rng)
        if isinstance(found, PushPlan):
            plans.append(found)
    distinct = []
    for plan in plans:
        if not any(np.allclose(plan.start, o.start, atol=1e-6)
                   and np.allclose(plan.end, o.end, atol=1e-6) for o in distinct):
            distinct.append(plan)
    return distinct


def quality_lookahead(context: PlanContext, rng: np.random.Generator) -> PlanResult:
    """Choose among candidate pushes by the grasp quality they are predicted to give.

    Candidates: the LOOKAHEAD_TOP best collision-free finger_clearance pushes and
    the pushes of LOOKAHEAD_POLICIES. Prediction: the target translated by the
    distance it can travel before contact (no rotation, no neighbour motion), then
    grasp_quality on the predicted meshes: ground-truth meshes (state input), or for
    segmented objects the prisms of their footprints (as sim_lookahead's model).
    """
    scene, cfg = context.scene, context.config
    hulls = prism_hulls(scene)
    directions = unit_directions(cfg.n_directions)
    clearance = clearance_candidates(context)
    room = clearance[3]
    # Duplicates are dropped: a duplicate predicts the same quality and never wins.
    plans = lookahead_candidates(context, rng, LOOKAHEAD_POLICIES, LOOKAHEAD_TOP, clearance)
    if not plans:
        return PlanFailure('quality_lookahead: no collision-free candidate push',
                           'quality_lookahead')

    deadline = deadline_of(cfg)

    def quality(plan: PushPlan) -> float:
        if deadline is not None and time.monotonic() >= deadline:
            return float('nan')
        row = scene.ids.index(plan.object_id)
        toward = plan.direction
        k = int(np.argmax(directions @ toward))
        shift = toward * float(min(room[row, k], np.linalg.norm(plan.end[:2] - plan.start[:2])
                                   - cfg.approach_clearance))
        return predicted_quality(scene, row, shift, hulls=hulls)

    return chosen('quality_lookahead', plans, [quality(plan) for plan in plans], cfg,
                  len(scene.objects))


def sim_lookahead_candidates(context: PlanContext, rng: np.random.Generator) -> list:
    """sim_lookahead's candidate pool: distinct collision-free PushPlans, in its order.

    The SIM_LOOKAHEAD_TOP best finger_clearance pushes, then the pushes of
    SIM_LOOKAHEAD_POLICIES planned in order with ``rng`` (:func:`lookahead_candidates`).
    """
    return lookahead_candidates(context, rng, SIM_LOOKAHEAD_POLICIES, SIM_LOOKAHEAD_TOP)


def sim_lookahead_scores(scene, pusher, plans: list, model: PushForwardModel | None = None,
                         workers: int = 1, deadline: float | None = None) -> list:
    """sim_lookahead's score of each plan: mean predicted Q_o* over SIM_LOOKAHEAD_FRICTIONS.

    ``model`` defaults to :func:`shared_forward_model`; it is loaded with ``scene`` and
    ``pusher`` (push_planner ``PusherGeometry``) here. ``workers`` > 1 (and no
    ``model``): the (plan, friction) predictions are split between this process and
    ``workers - 1`` helpers (:mod:`push_lookahead.parallel`), with the same scores.

    Raises
    ------
    ValueError
        If an object of ``scene`` has no geometry to simulate.
    """
    frictions = SIM_LOOKAHEAD_FRICTIONS
    jobs = [(plan.start, plan.end, mu) for plan in plans for mu in frictions]
    if model is None and workers > 1:
        from push_lookahead.parallel import parallel_scores
        q = parallel_scores(scene, pusher, jobs, workers, deadline)
    else:
        q = predicted_qualities(scene, pusher, jobs, model, deadline)
    # A plan not predicted at every friction before the deadline has no score (NaN).
    return [float(np.mean(q[i * len(frictions):(i + 1) * len(frictions)]))
            for i in range(len(plans))]


def predicted_qualities(scene, pusher, jobs: list, model: PushForwardModel | None = None,
                        deadline: float | None = None) -> list:
    """Predicted Q_o* of each (start, end, friction) job, ``model`` loaded with ``scene``;
    NaN for the jobs not started by ``deadline`` (``time.monotonic()``; None: all).

    The one prediction loop of :func:`sim_lookahead_scores`, in this process or in a
    helper of :mod:`push_lookahead.parallel`; ``model`` defaults to
    :func:`shared_forward_model`.
    """
    model = model or shared_forward_model()
    model.load(scene, pusher)
    hulls = prism_hulls(scene)
    out = []
    for start, end, mu in jobs:
        if deadline is not None and time.monotonic() >= deadline:
            out.append(float('nan'))
            continue
        out.append(simulated_quality(scene, model.predict(start, end, mu), hulls=hulls))
    return out


def deadline_of(config) -> float | None:
    """``time.monotonic()`` at which ``config.lookahead_budget`` runs out (None: no limit)."""
    budget = float(config.lookahead_budget)
    return time.monotonic() + budget if np.isfinite(budget) else None


def chosen(policy: str, plans: list, scores: list, config, objects: int) -> PlanResult:
    """The first plan of highest score relabelled as ``policy``'s (:func:`best_index`),
    its note saying how many candidates the budget let be predicted; a failure when
    none has a finite score."""
    predicted, n = int(np.isfinite(scores).sum()), len(plans)
    budget = float(config.lookahead_budget)
    within = (f'within lookahead_budget {budget:g} s' if np.isfinite(budget)
              else 'with a finite quality')
    if predicted == 0:
        return PlanFailure(f'{policy}: no candidate predicted {within} ({n} candidates, '
                           f'{objects} objects)', policy)
    index = best_index(scores)
    best = plans[index]
    note = '' if predicted >= n else f'{predicted} of {n} candidates predicted {within}'
    return PushPlan(start=best.start, end=best.end, object_id=best.object_id,
                    policy=policy, score=scores[index], note=note)


def best_index(scores) -> int:
    """Index of the first highest score (how the lookahead policies break ties; a NaN,
    a candidate not predicted, never wins)."""
    best, best_q = 0, -1.0
    for i, q in enumerate(scores):
        if q > best_q + 1e-12:
            best, best_q = i, q
    return best


def sim_lookahead(context: PlanContext, rng: np.random.Generator) -> PlanResult:
    """Simulate every candidate push in a forward model; keep the best predicted Q_o*.

    Candidates: :func:`sim_lookahead_candidates` (the pushes of SIM_LOOKAHEAD_POLICIES
    and the SIM_LOOKAHEAD_TOP best finger_clearance pushes). Prediction:
    :class:`PushForwardModel` (a box pusher, each of SIM_LOOKAHEAD_FRICTIONS), then
    grasp_quality on the moved meshes; the score is the mean over the frictions
    (:func:`sim_lookahead_scores`, over ``config.lookahead_workers`` processes).
    """
    scene, cfg = context.scene, context.config
    plans = sim_lookahead_candidates(context, rng)
    if not plans:
        return PlanFailure('sim_lookahead: no collision-free candidate push', 'sim_lookahead')
    try:
        scores = sim_lookahead_scores(scene, cfg.pusher, plans, workers=cfg.lookahead_workers,
                                      deadline=deadline_of(cfg))
    except ValueError as err:
        return PlanFailure(f'sim_lookahead: {err}', 'sim_lookahead')
    return chosen('sim_lookahead', plans, scores, cfg, len(scene.objects))


def _prepare_sim_lookahead(config) -> str:
    """sim_lookahead's one-off set-up (``push_planner.registry.prepare_policy``): the
    helper processes of ``config.lookahead_workers`` (about 1 to 2 s to start)."""
    from push_lookahead.parallel import warm_up
    helpers = warm_up(config.lookahead_workers)
    if not helpers:
        return f'no helper process (lookahead_workers {config.lookahead_workers})'
    return f'{helpers} helper process{"" if helpers == 1 else "es"} started'


sim_lookahead.prepare = _prepare_sim_lookahead
