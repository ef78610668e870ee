"""The five linear push policies of Section V and the ``plan_push`` dispatcher.

Every policy maps a scene to one linear push through a target's centre of mass, or to
a failure with the reason. All candidate pushes of a policy are generated as arrays,
ranked by the policy's criterion, and collision-checked best first (``collision.py``)
so the first collision-free candidate is returned and the rest are never checked.

Objects no taller than ``push_height`` are never targets (the jaws would pass over
them) nor obstacles.

Single-object scenes: ``quasi_random``, ``free_space`` (the only object is "the
closest") and ``max_clearance`` plan normally; ``boundary_shear`` and
``cluster_diffusion`` need two objects and return a PlanFailure saying so.

``plan_push`` finds a policy by name in the registry (``push_planner.registry``):
every Python entry point of group ``push_planner.policies``. This package declares
these five, their paper-literal versions (``push_planner.paper_policies``) and
``finger_clearance`` (``push_planner.clearance``) in its setup.py;
other packages add theirs the same way (README "Adding a policy"). The building
blocks of a policy (PlanContext, candidate_pushes, first_collision_free,
plan_from_candidate, PushPlan, PlanFailure) are in ``push_planner.candidates`` and
re-exported here.
"""

import math
from typing import Optional

import numpy as np
from push_planner.candidates import (candidate_pushes, Candidates, first_collision_free,
                                     plan_from_candidate, PlanContext, PlanFailure, PlanResult,
                                     PushPlan, rank_order, unit_directions)
from push_planner.clearance import clearance_table
from push_planner.grouping import closest_pair, cluster_objects
from push_planner.registry import check_policy_name, load_policy
from push_planner.scene import PlannerConfig, Scene, simplify_convex

__all__ = ['boundary_shear', 'candidate_pushes', 'Candidates', 'check_policy_name',
           'cluster_diffusion', 'first_collision_free', 'free_space', 'max_clearance',
           'plan_from_candidate', 'plan_push', 'PlanContext', 'PlanFailure', 'PlanResult',
           'PushPlan', 'quasi_random', 'rank_order', 'shear_pair', 'unit_directions']


def quasi_random(context: PlanContext, rng: np.random.Generator) -> PlanResult:
    """Section V quasi-random: a random object pushed in a random direction.

    The push passes through the object's centre of mass, has length ``push_length``
    clipped to the bin; draws that start outside the bin or collide are redrawn, up to
    ``random_tries`` draws (all drawn at once so a seed fixes the push). Score 0.
    """
    tries = context.config.random_tries
    rows = rng.integers(len(context.footprints), size=tries)
    angles = rng.uniform(0.0, 2.0 * math.pi, size=tries)
    candidates = candidate_pushes(context, rows, np.column_stack([np.cos(angles), np.sin(angles)]))
    found = first_collision_free(context, candidates, np.arange(tries))
    if isinstance(found, str):
        return PlanFailure(f'quasi_random: {found}', 'quasi_random')
    return plan_from_candidate(context, candidates, found, 'quasi_random', 0.0)


def boundary_shear(context: PlanContext, rng: np.random.Generator) -> PlanResult:
    """Section V boundary shear: separate the two closest objects along their boundary.

    Four candidates: both directions along the perpendicular of the line joining the
    two centres, through each centre. The collision-free one most aligned with the
    direction of free space of its target (unit vector to the target's free-space
    point) wins; score = that cosine.
    """
    if len(context.footprints) < 2:
        return PlanFailure('boundary_shear needs at least two objects, got 1',
                           'boundary_shear')
    first, second = closest_pair(context.footprints, context.centroids)
    return shear_pair(context, first, second, 'linear', 'boundary_shear')


def shear_pair(context: PlanContext, first: int, second: int, penalty: str,
               policy: str) -> PlanResult:
    """Steps 2 to 4 of Section V boundary shear for the pair of rows (first, second).

    The four pushes along the perpendicular of the line joining the two centroids
    (on the floor), both ways, through each centroid; the collision-free one most
    aligned with its target's direction of free space (free-space point with
    ``penalty``, see ``PlanContext.free_space``) wins; score = that cosine.
    """
    line = context.centroids[second] - context.centroids[first]
    if np.linalg.norm(line) < 1e-9:
        return PlanFailure(f'{policy}: objects {context.scene.ids[first]} and '
                           f'{context.scene.ids[second]} have the same centroid', policy)
    perpendicular = np.array([-line[1], line[0]]) / np.linalg.norm(line)
    rows = np.array([first, first, second, second])
    directions = np.array([perpendicular, -perpendicular, perpendicular, -perpendicular])
    scores = np.array([d @ context.free_space(r, penalty).direction
                       for r, d in zip(rows, directions)])
    candidates = candidate_pushes(context, rows, directions)
    found = first_collision_free(context, candidates, rank_order(scores))
    if isinstance(found, str):
        return PlanFailure(f'{policy}: {found}', policy)
    return plan_from_candidate(context, candidates, found, policy, scores[found])


def free_space(context: PlanContext, rng: np.random.Generator) -> PlanResult:
    """Section V free space: push one of the two closest objects towards its free space.

    For each of the two closest objects (the only object in a one-object scene), the
    collision-free direction among ``n_directions`` uniform ones plus the exact one
    closest to the line to its free-space point; the push ends when the object is
    nearest that point (at most ``push_length``). Of the two, the push leaving its
    object closer to its free-space point wins; score = minus that distance (metres).
    """
    if len(context.footprints) == 1:
        pair = (0,)
    else:
        pair = closest_pair(context.footprints, context.centroids)
    best, reasons = None, []
    for row in pair:
        target = context.free_space(row)
        directions = unit_directions(context.config.n_directions)
        if target.distance > 0.0 and np.any(target.direction):
            directions = np.vstack([target.direction, directions])
        toward = (target.point - context.centroids[row]) @ directions.T
        lengths = np.minimum(context.config.push_length, context.config.approach_clearance
                             + np.maximum(toward, context.config.min_travel))
        candidates = candidate_pushes(context, np.full(len(directions), row), directions, lengths)
        order = rank_order(directions @ target.direction)
        found = first_collision_free(context, candidates, order)
        if isinstance(found, str):
            reasons.append(f'object {context.scene.ids[row]}: {found}')
            continue
        moved = context.centroids[row] + candidates.travel[found] * directions[found]
        miss = float(np.linalg.norm(moved - target.point))
        if best is None or miss < best[0]:
            best = (miss, plan_from_candidate(context, candidates, found, 'free_space', -miss))
    if best is None:
        return PlanFailure('free_space: ' + '; '.join(reasons), 'free_space')
    return best[1]


def max_clearance(context: PlanContext, rng: np.random.Generator) -> PlanResult:
    """Section V maximum clearance: push where there is room ahead and none behind.

    For every object and ``n_directions`` uniform directions, the footprint is moved
    forward and backward until it hits another object or a wall (``clearance`` module,
    exact for the footprints simplified within ``footprint_tolerance``); the
    collision-free push maximising forward / max(backward,
    ``clearance_eps``) wins; score = that ratio.
    """
    directions = unit_directions(context.config.n_directions)
    half = context.scene.bin.half_extents
    n = len(context.footprints)
    coarse = [simplify_convex(f, context.config.footprint_tolerance)
              for f in context.footprints]
    table = clearance_table(coarse, half, np.vstack([directions, -directions]))
    forwards, backwards = table[:, :len(directions)], table[:, len(directions):]
    ratios = (forwards / np.maximum(backwards, context.config.clearance_eps)).ravel()
    forwards = forwards.ravel()
    rows = np.repeat(np.arange(n), len(directions))
    all_directions = [directions] * n
    candidates = candidate_pushes(context, rows, np.vstack(all_directions))
    order = np.lexsort((np.arange(len(ratios)), -np.round(forwards, 9), -np.round(ratios, 9)))
    found = first_collision_free(context, candidates, order)
    if isinstance(found, str):
        return PlanFailure(f'max_clearance: {found}', 'max_clearance')
    return plan_from_candidate(context, candidates, found, 'max_clearance', ratios[found])


def cluster_diffusion(context: PlanContext, rng: np.random.Generator) -> PlanResult:
    """Section V cluster diffusion: push objects of small clusters apart.

    Objects are grouped by centroid position into clusters of one to
    ``max_cluster_size`` (complete linkage, ``cluster_distance``); each object of a
    cluster of two or more is a candidate pushed directly away from its cluster's
    centre, scored by the cosine between that direction and the object's direction
    of most free space (towards its free-space point). The best collision-free one
    wins; score = that cosine.
    """
    if len(context.footprints) < 2:
        return PlanFailure('cluster_diffusion needs at least two objects, got 1',
                           'cluster_diffusion')
    clusters = cluster_objects(context.centroids, context.config.cluster_distance,
                               context.config.max_cluster_size)
    rows, directions, grouped = [], [], False
    for cluster in clusters:
        if len(cluster) < 2:
            continue
        grouped = True
        centre = context.centroids[cluster].mean(axis=0)
        for row in cluster:
            away = context.centroids[row] - centre
            if np.linalg.norm(away) > 1e-9:
                rows.append(row)
                directions.append(away / np.linalg.norm(away))
    if not rows:
        why = ('every clustered object has its centroid at its cluster centre (no way '
               'away from it)' if grouped else 'no cluster of two or more objects within '
               f'cluster_distance {context.config.cluster_distance} m')
        return PlanFailure(f'cluster_diffusion: {why}', 'cluster_diffusion')
    rows, directions = np.array(rows), np.array(directions)
    scores = np.array([d @ context.free_space(r).direction for r, d in zip(rows, directions)])
    candidates = candidate_pushes(context, rows, directions)
    found = first_collision_free(context, candidates, rank_order(scores))
    if isinstance(found, str):
        return PlanFailure(f'cluster_diffusion: {found}', 'cluster_diffusion')
    return plan_from_candidate(context, candidates, found, 'cluster_diffusion', scores[found])


def plan_push(scene: Scene, policy: str, config: Optional[PlannerConfig] = None,
              rng: Optional[np.random.Generator] = None) -> PlanResult:
    """Plan one linear push with a Section V policy (in-process API).

    Parameters
    ----------
    scene : Scene
        Objects (ground-truth meshes or segmented footprints) in the bin frame.
    policy : str
        The name of an installed policy (``push_planner.registry``): the five of
        Section V, ``finger_clearance``, and any plugin's (``sim_lookahead``...).
    config : PlannerConfig, optional
        Defaults to ``PlannerConfig()``.
    rng : numpy.random.Generator, optional
        Used by quasi_random (and plugins that draw); defaults to
        ``default_rng(config.seed)``.

    Returns
    -------
    PushPlan or PlanFailure
        A collision-free push inside the bin, or the reason there is none.

    Raises
    ------
    ValueError
        Unknown policy (the message lists the installed ones), or ``scene``/``config``
        of the wrong type. Invalid objects (NaN centroids, degenerate footprints,
        outside the bin, repeated ids) are already rejected by ``SceneObject`` and
        ``Scene``.
    PolicyLoadError
        The policy is installed but its entry point fails to import.
    """
    check_policy_name(policy)
    if not isinstance(scene, Scene):
        raise ValueError(f'expected scene as Scene, got {type(scene).__name__}')
    config = PlannerConfig() if config is None else config
    if not isinstance(config, PlannerConfig):
        raise ValueError(f'expected config as PlannerConfig, got {type(config).__name__}')
    rng = np.random.default_rng(config.seed) if rng is None else rng
    return load_policy(policy)(PlanContext(scene, config), rng)
