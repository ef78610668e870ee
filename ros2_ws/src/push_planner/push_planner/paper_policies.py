"""The five policies of Section V as the paper's text states them (``<policy>_paper``).

``policies.py`` holds the project's versions of the five, which the study's committed
rollouts use; they differ from the text in ways a reader of the paper would object to
(issue 14). The versions here follow Section V of Danielczuk et al. (CASE 2018)
sentence by sentence:

- ``quasi_random_paper``: one object and one direction drawn once, a fixed-length push
  through the centre of mass, clipped to the bin; not collision-checked, not redrawn.
- ``boundary_shear_paper``, ``free_space_paper``: the two objects with the closest
  centres of mass (ours: the smallest footprint gap).
- ``free_space_paper``: the free-space point with the squared L2 penalty, a push of
  the fixed push length, the object chosen by the current distance to its point.
- ``max_clearance_paper``: forward / backward clearance with no floor on the
  backward clearance.
- ``cluster_diffusion_paper``: clusters of one to three objects, singletons
  included; where the cluster vector is zero the push goes along the direction of
  most free space.

The "free space point" is defined once for the whole section ("penalizing distance
from the starting location with an L2 regularization term"), so every paper policy
that uses it (boundary shear, free space, cluster diffusion) uses the squared
penalty (``PlanContext.free_space(row, 'squared')``). Where the text is ambiguous the
choice made is stated in the policy's docstring with the sentence it reads. They run
on ground-truth and segmented-cloud scenes alike (the section: "references to
'object' can be replaced with segmented cluster"), with the same collision checkers,
candidates and failures as the project's policies (``push_planner.candidates``).
"""

import math

import numpy as np
from push_planner.candidates import (candidate_pushes, first_collision_free,
                                     plan_from_candidate, PlanContext, PlanFailure, PlanResult,
                                     PushPlan, rank_order, unit_directions)
from push_planner.clearance import clearance_table
from push_planner.collision import pusher_bounds
from push_planner.grouping import cluster_objects
from push_planner.policies import shear_pair
from push_planner.scene import FloatArray

__all__ = ['boundary_shear_paper', 'closest_centre_pair', 'clearance_ratios',
           'clip_segment_to_box', 'cluster_diffusion_paper', 'free_space_paper',
           'max_clearance_paper', 'PAPER_DIRECTIONS', 'quasi_random_paper']

#: Section V.D: "16 uniform directions spanning angles between 0 and 2 pi".
PAPER_DIRECTIONS = 16

#: A clipped quasi-random push shorter than this (metres) is no push.
_MIN_SEGMENT = 1e-6


def closest_centre_pair(centroids: FloatArray) -> tuple:
    """Rows of the two objects with the closest centres of mass (Section V.B, V.C).

    Parameters
    ----------
    centroids : (n, 3) float64, n >= 2
        Centres of mass (ground truth) or cluster centroids (clouds), metres.

    Returns
    -------
    (i, j) : ints with i < j; ties go to the lower rows.

    Raises
    ------
    ValueError
        Fewer than two centroids, or not of shape (n, 3).
    """
    centroids = np.asarray(centroids, dtype=np.float64)
    if centroids.ndim != 2 or centroids.shape[1] != 3 or len(centroids) < 2:
        raise ValueError(f'expected centroids of shape (n, 3) with n >= 2, '
                         f'got {centroids.shape}')
    rows, cols = np.triu_indices(len(centroids), k=1)
    spans = np.linalg.norm(centroids[rows] - centroids[cols], axis=1)
    # 0.1 um is the same distance for choosing; lexsort keeps the lower rows first.
    best = np.lexsort((cols, rows, np.round(spans, 7)))[0]
    return int(rows[best]), int(cols[best])


def clip_segment_to_box(start: FloatArray, end: FloatArray, bounds: FloatArray):
    """The part of segment start-end inside the box ``|x| <= bounds`` (Liang-Barsky).

    Parameters
    ----------
    start, end : (2,) float64, metres
    bounds : (2,) float64, half extents of the box, metres

    Returns
    -------
    (start, end) : two (2,) float64, or None when the segment misses the box.
    """
    delta = end - start
    low, high = 0.0, 1.0
    for axis in range(2):
        for sign in (1.0, -1.0):
            # sign * (start + t delta) <= bounds
            rate, room = sign * delta[axis], bounds[axis] - sign * start[axis]
            if abs(rate) < 1e-15:
                if room < 0.0:
                    return None
                continue
            if rate > 0.0:
                high = min(high, room / rate)
            else:
                low = max(low, room / rate)
    if high < low:
        return None
    return start + low * delta, start + high * delta


def quasi_random_paper(context: PlanContext, rng: np.random.Generator) -> PlanResult:
    """Section V.A quasi-random, as written: one draw, clipped to the bin, unchecked.

    "1) Choose one object in the heap at random, 2) Choose a direction at random, and
    3) Push for a fixed length at the center of mass toward the chosen object in the
    chosen direction. The push action is clipped to the bounds of the bin so that the
    gripper will not collide when executing the action."

    One object (uniform over all objects, ``rng.integers``) and then one direction
    (uniform angle in [0, 2 pi), ``rng.uniform``) are drawn; the push of length
    ``push_length`` along that direction passes through the object's centre of mass,
    and the segment is clipped to the bin interior shrunk by the jaws' half extents and
    ``wall_clearance``.
    It is not collision-checked and not redrawn (ours: collision-checked, up to
    ``random_tries`` draws). Score 0. ``planner_node`` checks the draw before it
    answers (``candidates.plan_problem``) and refuses an unsafe one: no robot gets it.

    Ambiguities, and the choice made:

    - "at the center of mass toward the chosen object": where the push starts is not
      stated. The jaws start where every policy of the package starts them, behind
      the object's footprint by ``approach_clearance`` on the line through the
      centre of mass, and move towards it.
    - "one object in the heap": every object may be drawn, including one no taller
      than ``push_height`` (the jaws then pass over it; the text knows no push
      height).
    - Clipping may cut the start too (an object by a wall pushed away from it); the
      part of the segment inside the bin is the push. When nothing of it is left
      (shorter than 1 um), there is no push: a PlanFailure saying so, not a redraw.
    """
    row = int(rng.integers(len(context.footprints)))
    angle = float(rng.uniform(0.0, 2.0 * math.pi))
    direction = np.array([[math.cos(angle), math.sin(angle)]])
    start = candidate_pushes(context, np.array([row]), direction).starts[0]
    end = start + context.config.push_length * direction[0]
    bounds = pusher_bounds(context.scene.bin, direction, context.config)[0]
    clipped = clip_segment_to_box(start, end, bounds)
    object_id = context.scene.ids[row]
    if clipped is None or np.linalg.norm(clipped[1] - clipped[0]) < _MIN_SEGMENT:
        return PlanFailure(f'quasi_random_paper: the drawn push of object {object_id} at '
                           f'{math.degrees(angle):.1f} deg lies outside the bin once '
                           'clipped (not redrawn, Section V.A)', 'quasi_random_paper')
    height = context.config.push_height
    return PushPlan(start=np.append(clipped[0], height), end=np.append(clipped[1], height),
                    object_id=object_id, policy='quasi_random_paper', score=0.0)


def boundary_shear_paper(context: PlanContext, rng: np.random.Generator) -> PlanResult:
    """Section V.B boundary shear, as written: the pair closest by centre of mass.

    "1) Find the two closest objects in the heap with centers of mass c_i and c_j":
    the pair with the smallest distance between centres of mass (ours: between
    footprints). Steps 2 to 4 are the project's (``policies.shear_pair``): the four
    pushes along the perpendicular of the projected line c_i c_j, through each
    centre, the collision-free one "closest to the direction of free space" wins;
    score = its cosine with that direction.

    Ambiguities, and the choice made:

    - The distance of step 1 is taken between the 3D centres (step 2 says the line
      is "projected to the plane of the bin bottom"; step 1 does not, so the centres
      are not projected for choosing the pair). Ties go to the lower rows.
    - "the direction of free space" is the unit vector from the pushed object's
      centre to its free-space point, the point defined at the head of Section V
      (squared L2 penalty).

    Needs two objects: a one-object scene fails saying so, like ``boundary_shear``.
    """
    if len(context.footprints) < 2:
        return PlanFailure('boundary_shear_paper needs at least two objects, got 1',
                           'boundary_shear_paper')
    first, second = closest_centre_pair(np.array([o.centroid for o in context.scene.objects]))
    return shear_pair(context, first, second, 'squared', 'boundary_shear_paper')


def free_space_paper(context: PlanContext, rng: np.random.Generator) -> PlanResult:
    """Section V.C free space, as written.

    "1) Find the two objects in the heap with closest centers of mass" (3D centres,
    as ``boundary_shear_paper``); "2) For each object, find the free space point"
    (squared L2 penalty, ``PlanContext.free_space(row, 'squared')``); "4) Generate
    two possible push vectors, one for each object, that extend through the centers
    of mass of the objects in the collision-free directions closest to c_i p_i and
    c_j p_j": per object, of ``n_directions`` uniform directions plus the exact
    direction to p_i, the collision-free one closest to it, of length
    ``push_length``; "5) Choose from the two possible collision-free push actions
    based on the minimum distance from the current center of mass of object i to
    p_i": the push of the object whose current centre is nearer its free-space point
    wins; score = minus that distance (metres).

    Differences from ``free_space``: the pair by centre distance, the squared
    penalty, a fixed-length push (ours stops when the object is nearest p_i), the
    choice by the current distance (ours: the distance left after the push), and a
    one-object scene fails (ours pushes the only object).

    Ambiguities, and the choice made:

    - The push length: the section states a length only for quasi-random ("a fixed
      length"); step 4's "push vectors ... that extend through the centers of mass"
      is the wording of boundary shear's step 3, so the push has the same fixed
      ``push_length`` (clipped to the bin).
    - The candidate directions of step 4 are not given: ``n_directions`` uniform
      directions (default 16, the number of Section V.D) and the exact one.
    - Step 5 "based on the minimum distance from the current center of mass": the
      object with the smaller current distance ``||c_i - p_i||`` is pushed (ties:
      the lower row).
    - An object already at its free-space point (closer than one free-space pixel)
      has no direction to it; its uniform directions are tried in index order.
    """
    if len(context.footprints) < 2:
        return PlanFailure('free_space_paper needs at least two objects, got 1',
                           'free_space_paper')
    pair = closest_centre_pair(np.array([o.centroid for o in context.scene.objects]))
    best, reasons = None, []
    for row in pair:
        target = context.free_space(row, 'squared')
        directions = unit_directions(context.config.n_directions)
        if np.any(target.direction):
            directions = np.vstack([target.direction, directions])
        candidates = candidate_pushes(context, np.full(len(directions), row), directions)
        found = first_collision_free(context, candidates, rank_order(directions
                                                                     @ target.direction))
        if isinstance(found, str):
            reasons.append(f'object {context.scene.ids[row]}: {found}')
        elif best is None or target.distance < best[0]:
            best = (target.distance, plan_from_candidate(context, candidates, found,
                                                         'free_space_paper',
                                                         -target.distance))
    if best is None:
        return PlanFailure('free_space_paper: ' + '; '.join(reasons), 'free_space_paper')
    return best[1]


def clearance_ratios(forward: FloatArray, backward: FloatArray) -> FloatArray:
    """Section V.D ratio forward / backward clearance, with no floor on backward.

    Backward clearance 0 (the object touches something behind it): ``inf`` when
    the forward clearance is positive, 0 when it is 0 too (the object cannot move
    either way). Arrays of any matching shape, metres; returns float64.
    """
    forward = np.asarray(forward, dtype=np.float64)
    backward = np.asarray(backward, dtype=np.float64)
    with np.errstate(divide='ignore', invalid='ignore'):
        ratio = forward / backward
    return np.where(backward > 0.0, ratio, np.where(forward > 0.0, np.inf, 0.0))


def max_clearance_paper(context: PlanContext, rng: np.random.Generator) -> PlanResult:
    """Section V.D maximum clearance ratio, as written: no floor on backward clearance.

    "1) Calculate clearance in front of and behind each object for 16 uniform
    directions spanning angles between 0 and 2 pi by moving the objects footprint in
    the given direction and checking for collisions with other objects or the bin,
    and - Choose push action that maximizes ratio of space in the forward direction
    to space in the backward direction and is collision free."

    Every object, 16 directions (``PAPER_DIRECTIONS``, whatever ``n_directions``
    says), clearances exact on the full footprints (``clearance.clearance_table``;
    ours simplifies them within ``footprint_tolerance``); the collision-free push of
    fixed ``push_length`` maximising forward / backward wins; score = that ratio.

    Backward clearance 0 (a touching neighbour or wall behind): the ratio is
    ``inf`` if the forward clearance is positive, so such pushes rank before every
    finite ratio, and 0 if both are 0 (:func:`clearance_ratios`); ours divides by
    max(backward, 1 mm). Ties (e.g. several infinite ratios) go to the larger
    forward clearance, then to the lower (object, direction) index. The score of
    such a push is ``inf``.

    Ambiguity: the push length is not stated; the fixed ``push_length``, clipped to
    the bin, as every fixed-length policy here.
    """
    directions = unit_directions(PAPER_DIRECTIONS)
    table = clearance_table(context.footprints, context.scene.bin.half_extents,
                            np.vstack([directions, -directions]))
    forwards = table[:, :len(directions)].ravel()
    ratios = clearance_ratios(forwards, table[:, len(directions):].ravel())
    n = len(context.footprints)
    candidates = candidate_pushes(context, np.repeat(np.arange(n), len(directions)),
                                  np.tile(directions, (n, 1)))
    order = np.lexsort((np.arange(len(ratios)), -np.round(forwards, 9), -np.round(ratios, 9)))
    found = first_collision_free(context, candidates, order)
    if isinstance(found, str):
        return PlanFailure(f'max_clearance_paper: {found}', 'max_clearance_paper')
    return plan_from_candidate(context, candidates, found, 'max_clearance_paper',
                               ratios[found])


def cluster_diffusion_paper(context: PlanContext, rng: np.random.Generator) -> PlanResult:
    """Section V.E cluster diffusion, as written: clusters of one to three, singletons too.

    "Separate objects into clusters of one to three objects and find the centroid of
    each cluster m_i, - Define pushing vectors m_i c_i that connect center of cluster
    to center of mass c_i of each object in its cluster, and - Score each of the
    potential push actions as their cosine similarity with the direction of most free
    space for the given object, and execute the push action with the highest score."

    Every object of every cluster (one to ``max_cluster_size`` = 3 objects, singletons
    included; ours drops clusters of one) is a candidate pushed along m_i c_i; the
    direction of most free space is the unit vector to its free-space point (squared
    L2 penalty). Score = cosine similarity; the best collision-free one wins.

    Ambiguities, and the choice made:

    - How objects are "separated into clusters ... based on their position" is not
      stated: the project's complete-linkage grouping of centres
      (``grouping.cluster_objects``, within ``cluster_distance``, at most three).
    - For a singleton (or an object at its cluster's centroid) m_i c_i is the zero
      vector and gives no direction. The only direction the text names for an object
      is "the direction of most free space", so that object is pushed along it, and
      its cosine similarity with it, 1, is its score: such pushes rank first. An
      object with no direction at all (at its cluster's centre and at its free-space
      point) is no candidate.
    - The text does not say this push is collision-checked; the section's opening
      ("For a full state input, we performed collision checking using the Flexible
      Collision Library ... an Image Clearance Checker that checks for object and
      gripper collisions") does for all policies, so the highest-scoring
      collision-free push is executed.
    - Push length: the fixed ``push_length``, clipped to the bin.
    """
    rows, directions, scores = [], [], []
    for cluster in cluster_objects(context.centroids, context.config.cluster_distance,
                                   context.config.max_cluster_size):
        centre = context.centroids[cluster].mean(axis=0)
        for row in cluster:
            free = context.free_space(row, 'squared').direction
            away = context.centroids[row] - centre
            norm = float(np.linalg.norm(away))
            direction = away / norm if norm > 1e-9 else free
            if np.any(direction):
                rows.append(row)
                directions.append(direction)
                scores.append(float(direction @ free))
    if not rows:
        return PlanFailure('cluster_diffusion_paper: no push direction: every object sits '
                           'at its cluster centre and at its free-space point',
                           'cluster_diffusion_paper')
    candidates = candidate_pushes(context, np.array(rows), np.array(directions))
    scores = np.array(scores)
    found = first_collision_free(context, candidates, rank_order(scores))
    if isinstance(found, str):
        return PlanFailure(f'cluster_diffusion_paper: {found}', 'cluster_diffusion_paper')
    return plan_from_candidate(context, candidates, found, 'cluster_diffusion_paper',
                               scores[found])
