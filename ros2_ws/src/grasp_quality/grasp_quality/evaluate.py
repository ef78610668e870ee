"""Scene-level grasp evaluation: Q_j*, Q_s*, Q_o* = max(Q_j*, Q_s*) and the best grasps.

The in-process API for the simulator, the planner and the experiment runner:
:func:`evaluate_mesh_scene` (ground-truth meshes) and :func:`evaluate_observed_scene`
(observed clusters); both reduce to :func:`evaluate_bodies`. For every object:
sample grasps, reject those whose gripper collides at the nominal pose (python-fcl
confirmed), and compute the robust quality of the rest; Q_j* (Q_s*) is the largest
robust parallel-jaw (suction) quality over all objects [Danielczuk et al. 2018,
Sec. IV]. An empty scene has Q = 0 and no grasps.
"""

from dataclasses import dataclass, field
import functools
import time
from typing import Sequence

from grasp_quality import jaw_rerank, observed, parallel_jaw, suction
from grasp_quality.calibration import calibrated, check_calibration_map, IDENTITY_MAP
from grasp_quality.collision import obstacle_from_body, Obstacles, wall_obstacles
from grasp_quality.geometry import Body
from grasp_quality.grippers import Uncertainty
from grasp_quality.heightmap import HeightMap, HeightMapParams
from grasp_quality.observed import Candidates
from grasp_quality.scene import (body_from_mesh_object, body_from_observed,
                                 DEFAULT_DENSITY, MeshObject, MIN_OBJECT_POINTS,
                                 ObservedObject)
import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.constants import DEFAULT_BIN_SIZE
from push_core.gripper import ParallelJawGripper, SuctionGripper
from push_core.reach import GraspReach, within_reach
from push_core.validation import check_bin_size, check_points, check_positive
from scipy.special import ndtri
from scipy.stats import qmc


@dataclass(frozen=True)
class QualityParams:
    """Everything evaluation depends on (the node reads it once from its parameters).

    Attributes
    ----------
    jaw, suction, uncertainty
        Gripper and perturbation models, see :mod:`grasp_quality.grippers`.
    friction : float
        Mean Coulomb friction coefficient [Dex-Net 2.0: 0.5].
    num_samples : int
        Perturbation samples per grasp for robust quality [ours: 32; see the
        convergence test].
    screen_samples : int
        Samples of the screening pass over all collision-free grasps [ours: 4].
    refine_count : int
        Grasps per object and gripper whose quality is then computed with all
        ``num_samples`` (the best by screening) [ours: 5]. Q* is the largest refined
        quality; unrefined grasps report 0.
    grasps_per_object : int
        Grasps sampled per object and gripper [issue 3: about 100].
    density : float
        kg/m^3 for observed objects without a mass.
    max_best_grasps : int
        Length of ``QualityResult.best_grasps`` (the best grasp of each kind per object).
    uncertain_collisions : bool
        Count collisions of perturbed grippers as failures (see robust_jaw_quality).
    observed_model : str
        Observed input: 'points' plans on the observed points
        (:mod:`grasp_quality.observed`, the default); 'prism' on the footprint prisms
        of issue 3 (kept as the benchmark's baseline).
    heightmap : HeightMapParams
        Grid of the 'points' model (pitch, camera position, ...).
    jaw_calibration, suction_calibration : (knots_x, knots_y)
        Monotone maps of the 'points' model's robust quality to a success probability
        (:func:`grasp_quality.calibration.calibrated`), fitted on executed grasps of
        the fit split (``push_experiment.grasp_calibration calibrate``); the identity
        ((0, 1), (0, 1)) leaves the robust quality as it is.
    include_zero_quality : bool
        Also report, after every grasp of quality above 0, each object and gripper's
        best executable grasp whose robust quality is 0 (:func:`zero_quality_grasp`;
        the cell cycle's ``grasp_only`` asks for them: it grasps whatever the quality).
        Q_j*, Q_s*, Q_o* and the grasps of quality above 0 are the same either way.
    reach : push_core.reach.GraspReach or None
        The driver's workspace rule (:func:`push_core.reach.within_reach`): the 'points'
        model's grasps whose fingertip or pre-grasp point leaves the workspace's
        footprint (a cup tilted towards a wall near it) are not collision-free and get
        no quality, since the driver refuses them. None: no such check. The mesh and
        prism models do not apply it.
    jaw_rerank : bool
        The 'points' model's refined jaw candidates of each object are rescored by the
        committed boosted trees (:mod:`grasp_quality.jaw_rerank`): the best jaw grasp is
        the one they rate highest and its quality is their probability (the jaw map is
        not applied; adopted: docs/results/grasp_calibration_points13). False: the
        robust quality through ``jaw_calibration``.
    """

    jaw: ParallelJawGripper = field(default_factory=ParallelJawGripper)
    suction: SuctionGripper = field(default_factory=SuctionGripper)
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    friction: float = 0.5
    num_samples: int = 32
    screen_samples: int = 4
    refine_count: int = 5
    grasps_per_object: int = 100
    density: float = DEFAULT_DENSITY
    max_best_grasps: int = 20
    uncertain_collisions: bool = True
    observed_model: str = 'points'
    heightmap: HeightMapParams = field(default_factory=HeightMapParams)
    jaw_calibration: tuple = IDENTITY_MAP
    suction_calibration: tuple = IDENTITY_MAP
    include_zero_quality: bool = False
    reach: GraspReach | None = field(default_factory=GraspReach)
    jaw_rerank: bool = True

    def __post_init__(self):
        for name in ('jaw_calibration', 'suction_calibration'):
            value = getattr(self, name)
            if len(value) != 2:
                raise ValueError(f'expected {name} (knots_x, knots_y), got {value!r}')
            check_calibration_map(*value)
        if self.observed_model not in ('points', 'prism'):
            raise ValueError(f"expected observed_model 'points' or 'prism', got "
                             f'{self.observed_model!r}')
        if not (np.isfinite(self.friction) and self.friction > 0.0):
            raise ValueError(f'expected friction > 0, got {self.friction}')
        for name in ('num_samples', 'screen_samples', 'refine_count', 'grasps_per_object',
                     'max_best_grasps'):
            if int(getattr(self, name)) < 1:
                raise ValueError(f'expected {name} >= 1, got {getattr(self, name)}')


@dataclass(frozen=True)
class GraspResult:
    """One grasp. ``rotation`` columns: x = jaw axis (suction: any), z = approach."""

    kind: str
    object_id: int
    position: NDArray[np.float64]
    rotation: NDArray[np.float64]
    width: float
    quality: float


@dataclass(frozen=True)
class ObjectQuality:
    """Per-object summary: best robust qualities and grasp counts."""

    object_id: int
    q_jaw: float
    q_suction: float
    jaw_sampled: int
    jaw_collision_free: int
    suction_sampled: int
    suction_collision_free: int


@dataclass(frozen=True)
class QualityResult:
    """Outcome of one scene evaluation; ``timings`` holds seconds per stage."""

    q_jaw: float
    q_suction: float
    q_overall: float
    best_grasps: tuple
    objects: tuple
    timings: dict


def _stage(timings, name, start):
    now = time.perf_counter()
    timings[name] = timings.get(name, 0.0) + now - start
    return now


def perturbation_normals(rng: np.random.Generator, count: int, samples: int, columns: int
                         ) -> 'PerturbationTable':
    """Randomised quasi-Monte Carlo standard normals for ``count`` grasps x ``samples``.

    One Sobol' block of ``samples`` points in ``columns`` dimensions (unscrambled,
    computed once and cached) is shared by all grasps, each grasp shifting it by its own
    uniform vector modulo 1 (Cranley-Patterson rotation, which makes every estimate
    unbiased), then mapped through the normal quantile. Every grasp's
    samples are stratified in each coordinate (and its first 2^k samples too), which
    cuts the variance of a success probability estimate against plain Monte Carlo; the
    grasps stay independent, and the same seed gives the same table.
    """
    return PerturbationTable(rng, count, samples, columns)


class PerturbationTable:
    """Lazily evaluated (count * samples, columns) table, rows grasp-major."""

    def __init__(self, rng, count, samples, columns):
        self.block = _sobol_block(samples, columns)
        self.shifts = rng.random((count, columns))
        self.samples = samples
        self.values = np.zeros((count * samples, columns))

    def fill(self, mask: NDArray) -> NDArray:
        """Evaluate the rows in ``mask`` (idempotent) and return the whole table."""
        rows = np.flatnonzero(mask)
        u = self.block[rows % self.samples] + self.shifts[rows // self.samples]
        u = np.clip(u - np.floor(u), 1e-12, 1.0 - 1e-12)
        self.values[rows] = ndtri(u)
        return self.values


@functools.lru_cache(maxsize=16)
def _sobol_block(samples: int, columns: int) -> NDArray:
    # The first 2^m points of the sequence (a balanced net), cut to ``samples``.
    engine = qmc.Sobol(columns, scramble=False)
    return engine.random_base2(int(np.ceil(np.log2(max(samples, 1)))))[:samples]


def _race(robust, free, params, rng, columns):
    """Screen all free grasps with few samples, refine the best with all of them.

    The perturbations (:func:`perturbation_normals`) are evaluated lazily: the screening
    samples of every sampled grasp (free or not), then the remaining samples of the
    refined grasps, so a refined grasp's first ``screen_samples`` samples are the ones
    it was screened with.
    """
    n, s = len(free), params.num_samples
    used = min(params.screen_samples, s)
    table = perturbation_normals(rng, n, s, columns)
    first = parallel_jaw.sample_mask(n, s, None, used)
    screen = robust(table.fill(first), free, used, 0)
    order = np.argsort(-screen, kind='stable')
    top = np.zeros(n, dtype=bool)
    top[order[:params.refine_count]] = True
    top &= free & (screen > 0.0)
    if not top.any():
        return np.zeros(n)
    if used == s:
        return np.where(top, screen, 0.0)
    rest = parallel_jaw.sample_mask(n, s, top, None, used)
    # The refined mean: the screening samples' mean and the remaining samples' mean.
    more = robust(table.fill(rest), top, s, used)
    return np.where(top, (used * screen + (s - used) * more) / s, 0.0)


def _jaw(body, obstacles, params, rng, timings):
    t = time.perf_counter()
    grasps = parallel_jaw.sample_antipodal_grasps(body, params.jaw, params.friction,
                                                  params.grasps_per_object, rng)
    t = _stage(timings, 'jaw_sampling', t)
    free = ~parallel_jaw.jaw_collisions(grasps, params.jaw, obstacles)
    t = _stage(timings, 'jaw_collision', t)
    quality = _race(lambda noise, active, used, start: parallel_jaw.robust_jaw_quality(
        body, grasps, params.jaw, params.friction, params.uncertainty, params.num_samples,
        rng, obstacles if params.uncertain_collisions else None, active, used, noise,
        start),
        free, params, rng, parallel_jaw.POSE_NOISE_COLUMNS)
    _stage(timings, 'jaw_quality', t)
    return grasps, quality, free


def _suction(body, obstacles, params, rng, timings):
    t = time.perf_counter()
    grasps = suction.sample_suction_grasps(body, params.suction, params.grasps_per_object,
                                           rng)
    t = _stage(timings, 'suction_sampling', t)
    free = ~suction.suction_collisions(grasps.points, grasps.frames, params.suction,
                                       obstacles, exact=True)
    t = _stage(timings, 'suction_collision', t)
    quality = _race(lambda noise, active, used, start: suction.robust_suction_quality(
        body, grasps, params.suction, params.friction, params.uncertainty,
        params.num_samples, rng, obstacles if params.uncertain_collisions else None,
        active, used, noise, start), free, params, rng, suction.SUCTION_NOISE_COLUMNS)
    _stage(timings, 'suction_quality', t)
    return grasps, quality, free


def evaluate_bodies(bodies: Sequence[Body], bin_size: ArrayLike = DEFAULT_BIN_SIZE,
                    params: QualityParams | None = None,
                    rng: np.random.Generator | None = None,
                    rest_points: ArrayLike | None = None,
                    timings: dict | None = None) -> QualityResult:
    """Evaluate both grippers on every body; see the module docstring.

    Each object and gripper gets its own random stream (``rng.spawn``), and every
    sampled grasp draws its screening perturbations whether or not it collides, so an
    object's grasps and their noise do not depend on the rest of the scene: moving a
    neighbour changes a quality only through the collisions it causes (and through
    which grasps are refined).
    """
    params = QualityParams() if params is None else params
    rng = np.random.default_rng() if rng is None else rng
    timings = {} if timings is None else timings
    best, zero, summaries = [], [], []
    scene = scene_obstacles(bodies, bin_size, rest_points)   # validates both
    for body, obs, stream in zip(bodies, scene, rng.spawn(len(bodies))):
        jaw_rng, cup_rng = stream.spawn(2)
        jaw, q_jaw, free_jaw = _jaw(body, obs, params, jaw_rng, timings)
        cup, q_cup, free_cup = _suction(body, obs, params, cup_rng, timings)
        best += _best(body.object_id, 'parallel_jaw', q_jaw, jaw.centres, jaw.frames,
                      jaw.widths)
        best += _best(body.object_id, 'suction', q_cup, cup.points, cup.frames,
                      np.zeros(len(cup)))
        if params.include_zero_quality:
            jaw_c = Candidates(jaw.centres, jaw.frames, jaw.widths)
            cup_c = Candidates(cup.points, cup.frames, np.zeros(len(cup)))
            # Mesh candidates carry no unperturbed success here: the first in sample
            # order of the collision-free ones within the limits.
            zero += _zero(body.object_id, 'parallel_jaw', q_jaw, free_jaw, jaw_c, params)
            zero += _zero(body.object_id, 'suction', q_cup, free_cup, cup_c, params)
        summaries.append(ObjectQuality(body.object_id, _max(q_jaw), _max(q_cup), len(jaw),
                                       int(free_jaw.sum()), len(cup), int(free_cup.sum())))
    return _result(summaries, best, zero, params, timings)


def _result(summaries: list, best: list, zero: list, params: QualityParams,
            timings: dict) -> QualityResult:
    """The QualityResult: ``best`` (quality above 0) sorted best first, then ``zero``
    (:func:`zero_quality_grasp` pairs, the unperturbed successes first), cut to
    ``params.max_best_grasps``; both sorts are stable (first of equals: object order,
    jaws before suction)."""
    best = sorted(best, key=lambda g: -g.quality)
    best += [g for _, g in sorted(zero, key=lambda pair: -pair[0])]
    q_jaw = max((s.q_jaw for s in summaries), default=0.0)
    q_cup = max((s.q_suction for s in summaries), default=0.0)
    return QualityResult(q_jaw, q_cup, max(q_jaw, q_cup),
                         tuple(best[:params.max_best_grasps]), tuple(summaries), timings)


def scene_obstacles(bodies: Sequence[Body], bin_size: ArrayLike = DEFAULT_BIN_SIZE,
                    rest_points: ArrayLike | None = None) -> list:
    """Per body, the :class:`~grasp_quality.collision.Obstacles` its grasps are checked
    against: the other bodies, its own body, the bin's walls and ``rest_points``."""
    size = check_bin_size(bin_size)
    points = None if rest_points is None else check_points(rest_points, 'rest_points')
    walls = wall_obstacles(size)
    obstacles = [obstacle_from_body(b) for b in bodies]
    return [Obstacles(obstacles[:i] + obstacles[i + 1:], obstacles[i], walls, points)
            for i in range(len(bodies))]


def grasp_qualities(body: Body, obstacles: Obstacles, kind: str, positions: ArrayLike,
                    frames: ArrayLike, widths: ArrayLike, params: QualityParams,
                    rng: np.random.Generator) -> NDArray[np.float64]:
    """Robust quality of given grasps on ``body`` with all ``params.num_samples``
    perturbations (no screening), as :func:`evaluate_bodies` computes it for the grasps
    it refines; plain Monte Carlo normals from ``rng`` (so the same ``rng`` state gives
    every ``params`` the same standard normals: common random numbers).

    Parameters
    ----------
    kind : 'parallel_jaw' or 'suction'
    positions : (n, 3) jaw centres or contact points; frames : (n, 3, 3), as in
        :class:`GraspResult`; widths : (n,) (ignored for suction)
    """
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    frames = np.asarray(frames, dtype=np.float64).reshape(-1, 3, 3)
    obs = obstacles if params.uncertain_collisions else None
    n, s = len(positions), params.num_samples
    if kind == 'parallel_jaw':
        grasps = parallel_jaw.JawGrasps(positions, frames,
                                        np.asarray(widths, dtype=np.float64).reshape(-1))
        noise = parallel_jaw.standard_normals(rng, n * s, parallel_jaw.POSE_NOISE_COLUMNS)
        return parallel_jaw.robust_jaw_quality(body, grasps, params.jaw, params.friction,
                                               params.uncertainty, s, rng, obs, noise=noise)
    if kind == 'suction':
        grasps = suction.SuctionGrasps(positions, frames)
        noise = parallel_jaw.standard_normals(rng, n * s, suction.SUCTION_NOISE_COLUMNS)
        return suction.robust_suction_quality(body, grasps, params.suction, params.friction,
                                              params.uncertainty, s, rng, obs, noise=noise)
    raise ValueError(f"expected kind 'parallel_jaw' or 'suction', got {kind!r}")


def _max(values):
    return float(values.max()) if len(values) else 0.0


def _best(object_id, kind, quality, positions, frames, widths, calibration=IDENTITY_MAP):
    if len(quality) == 0 or quality.max() <= 0.0:
        return []
    i = int(np.argmax(quality))
    q = float(calibrated(quality[i], *calibration))
    return [GraspResult(kind, int(object_id), positions[i].copy(), frames[i].copy(),
                        float(widths[i]), q)]


def within_limits(kind: str, frames: ArrayLike, widths: ArrayLike, params: QualityParams
                  ) -> NDArray[np.bool_]:
    """(n,) bool: grasps the arm executes as planned: the approach (frame z) at most the
    gripper's ``max_approach_angle`` (the driver's tilt limit) from straight down, and
    for parallel jaws a width within the stroke [``min_width``, ``max_width``].

    Parameters
    ----------
    kind : 'parallel_jaw' or 'suction'
    frames : (n, 3, 3) float64, columns x = jaw axis, z = approach, bin frame
    widths : (n,) float64, metres (ignored for suction)
    """
    frames = np.asarray(frames, dtype=np.float64).reshape(-1, 3, 3)
    widths = np.asarray(widths, dtype=np.float64).reshape(-1)
    if kind not in ('parallel_jaw', 'suction'):
        raise ValueError(f"expected kind 'parallel_jaw' or 'suction', got {kind!r}")
    gripper = params.jaw if kind == 'parallel_jaw' else params.suction
    ok = -frames[:, 2, 2] >= np.cos(gripper.max_approach_angle) - 1e-9
    if kind == 'parallel_jaw':
        ok &= ((widths >= params.jaw.min_width - 1e-12)
               & (widths <= params.jaw.max_width + 1e-12))
    return ok


def zero_quality_grasp(object_id: int, kind: str, free: ArrayLike, grasps: Candidates,
                       params: QualityParams, nominal: ArrayLike | None = None
                       ) -> tuple | None:
    """(rank, GraspResult at quality 0) of an object and gripper whose robust qualities
    are all 0, or None when every candidate collides or lies outside the limits.

    The grasp is the first in sample order (the seeded draw: deterministic) among the
    collision-free candidates (``free``, (n,) bool, the nominal pose) within
    :func:`within_limits` whose unperturbed grasp succeeds (``nominal``, (n,) bool;
    None: unknown), else the first of them; ``rank`` is 1.0 when it succeeds unperturbed,
    0.0 otherwise (the order of such grasps across objects).
    """
    ok = np.asarray(free, dtype=bool).reshape(-1) & within_limits(kind, grasps.frames,
                                                                  grasps.widths, params)
    idx = np.flatnonzero(ok)
    if len(idx) == 0:
        return None
    good = np.zeros(len(ok), dtype=bool) if nominal is None else \
        np.asarray(nominal, dtype=bool).reshape(-1)
    i = int(idx[np.argmax(good[idx])])
    return float(good[i]), GraspResult(kind, int(object_id), grasps.positions[i].copy(),
                                       grasps.frames[i].copy(), float(grasps.widths[i]),
                                       0.0)


def _zero(object_id, kind, quality, free, grasps, params, nominal=None) -> list:
    """[zero_quality_grasp pair] when no candidate has quality above 0, else [];
    ``nominal()`` (optional) computes the unperturbed successes only then."""
    if len(quality) and quality.max() > 0.0:
        return []
    pair = zero_quality_grasp(object_id, kind, free, grasps, params,
                              None if nominal is None else nominal())
    return [] if pair is None else [pair]


def evaluate_mesh_scene(objects: Sequence, bin_size: ArrayLike = DEFAULT_BIN_SIZE,
                        params: QualityParams | None = None,
                        rng: np.random.Generator | None = None) -> QualityResult:
    """Q_j*, Q_s*, Q_o* and best grasps of a ground-truth scene.

    Parameters
    ----------
    objects : sequence of MeshObject or (mesh, pose[, mass[, center_of_mass]])
        Watertight ``trimesh`` meshes in their object frame, (4, 4) poses in the bin
        frame, mass in kg (default 0.1), centre of mass in the object frame.
    bin_size : (3,) float64, [L, W, H] metres
    params : QualityParams or None
    rng : numpy.random.Generator or None

    Raises
    ------
    ValueError
        A mesh that is not watertight, a mass not > 0, a bad pose or bin size.
    """
    items = [o if isinstance(o, MeshObject) else MeshObject(*o) for o in objects]
    timings = {}
    start = time.perf_counter()
    bodies = [body_from_mesh_object(o, i) for i, o in enumerate(items)]
    _stage(timings, 'bodies', start)
    return evaluate_bodies(bodies, bin_size, params, rng, timings=timings)


def evaluate_observed_scene(objects: Sequence[ObservedObject],
                            rest_points: ArrayLike | None = None,
                            bin_size: ArrayLike = DEFAULT_BIN_SIZE,
                            params: QualityParams | None = None,
                            rng: np.random.Generator | None = None) -> QualityResult:
    """Q_j*, Q_s*, Q_o* and best grasps from observed clusters (no meshes).

    Parameters
    ----------
    objects : sequence of ObservedObject
        Points (bin frame) per object, optional footprint, height, normals, mass.
    rest_points : (k, 3) float64 or None
        Points of the scene that belong to no object (obstacles for the gripper).

    Raises
    ------
    ValueError
        An object with fewer than ``scene.MIN_OBJECT_POINTS`` points, NaNs, a
        degenerate footprint.
    """
    params = QualityParams() if params is None else params
    if params.observed_model == 'points':
        return evaluate_observed_points(objects, rest_points, bin_size, params, rng)
    timings = {}
    start = time.perf_counter()
    bodies = [body_from_observed(o, params.density, params.suction.hole_tolerance)
              for o in objects]
    _stage(timings, 'bodies', start)
    return evaluate_bodies(bodies, bin_size, params, rng, rest_points, timings)


def _observed_points(obj: ObservedObject) -> NDArray[np.float64]:
    """The cluster's points, refused (ValueError naming the object) when fewer than
    :data:`MIN_OBJECT_POINTS` distinct ones, not above the floor, or with a given mass
    not finite and > 0 (the prism model's rules)."""
    oid = int(obj.object_id)
    pts = check_points(obj.points, f'points of object {oid}', min_count=MIN_OBJECT_POINTS)
    # Distinct rows are at least the distinct values of any one coordinate (a 1-D sort,
    # cheap); the rows themselves are compared only when every coordinate repeats.
    if not any(len(np.unique(pts[:, c])) >= MIN_OBJECT_POINTS for c in range(3)):
        distinct = len(np.unique(pts, axis=0))
        if distinct < MIN_OBJECT_POINTS:
            raise ValueError(f'expected at least {MIN_OBJECT_POINTS} distinct points of '
                             f'object {oid}, got {distinct} (of {len(pts)})')
    if float(pts[:, 2].max()) <= 1e-3:
        raise ValueError(f'expected object {oid} height > 1 mm above the floor, got '
                         f'{float(pts[:, 2].max())}')
    if obj.mass is not None:
        check_positive(obj.mass, f'mass of object {oid} (kg)')
    return pts


def observed_object_grasps(hm: HeightMap, k: int, mass: float, com: NDArray,
                           params: QualityParams, stream: np.random.Generator,
                           timings: dict | None = None) -> tuple:
    """(jaw, q_jaw, free_jaw, cup, q_cup, free_cup) of object ``k`` of ``hm``: both
    grippers' candidates (:class:`observed.Candidates`), robust qualities (before the
    calibration maps) and collision-free flags, drawn from the object's ``stream`` as
    :func:`evaluate_observed_points` draws them (stage times added to ``timings``)."""
    p, timings = params, {} if timings is None else timings
    t = time.perf_counter()
    jaw_rng, cup_rng = stream.spawn(2)
    jaw = observed.sample_jaw_grasps(hm, k, p.jaw, p.friction, p.grasps_per_object,
                                     jaw_rng)
    t = _stage(timings, 'jaw_sampling', t)
    q_jaw, free_jaw = observed.jaw_quality(hm, k, jaw, p.jaw, p.friction, p.uncertainty,
                                           p.num_samples, p.screen_samples,
                                           p.refine_count, jaw_rng,
                                           allowed=_reachable('parallel_jaw', jaw, p))
    t = _stage(timings, 'jaw_quality', t)
    cup = observed.sample_suction_grasps(hm, k, p.suction, p.grasps_per_object, cup_rng)
    t = _stage(timings, 'suction_sampling', t)
    q_cup, free_cup = observed.suction_quality(
        hm, k, cup, com, max(mass, 1e-6), p.suction, p.friction, p.uncertainty,
        p.num_samples, p.screen_samples, p.refine_count, cup_rng,
        allowed=_reachable('suction', cup, p))
    _stage(timings, 'suction_quality', t)
    return jaw, q_jaw, free_jaw, cup, q_cup, free_cup


def reranked_jaw_quality(hm: HeightMap, k: int, jaw: Candidates, q_jaw: NDArray,
                         params: QualityParams, mass: float, com: NDArray
                         ) -> NDArray[np.float64]:
    """(n,) object ``k``'s jaw candidates' qualities with the refined ones (those above 0)
    replaced by the rerank trees' probability (kept above 0: they stay the object's
    grasps), as :func:`evaluate_observed_points` reports them with ``jaw_rerank``."""
    rows, prob = jaw_rerank.rerank(hm, k, jaw, q_jaw, params.refine_count, params.jaw,
                                   mass, com, jaw_rerank.default_model())
    out = np.zeros(len(q_jaw))
    out[rows] = np.maximum(prob, 1e-6)
    return out


def _reachable(kind: str, grasps: Candidates, params: QualityParams) -> NDArray | None:
    """(n,) bool: candidates the driver's workspace rule allows (None: no rule)."""
    if params.reach is None or len(grasps) == 0:
        return None
    return within_reach(kind, grasps.positions, grasps.frames, params.jaw.finger_length,
                        params.reach)


def evaluate_observed_points(objects: Sequence[ObservedObject],
                             rest_points: ArrayLike | None = None,
                             bin_size: ArrayLike = DEFAULT_BIN_SIZE,
                             params: QualityParams | None = None,
                             rng: np.random.Generator | None = None) -> QualityResult:
    """Q_j*, Q_s*, Q_o* and best grasps planned on the observed points
    (:mod:`grasp_quality.observed`); what :func:`evaluate_observed_scene` does with
    ``params.observed_model == 'points'``.

    Each object and gripper gets its own spawned stream, as in :func:`evaluate_bodies`.

    Raises
    ------
    ValueError
        An object with fewer than ``scene.MIN_OBJECT_POINTS`` points, NaNs, a height
        not above 1 mm.
    """
    params = QualityParams() if params is None else params
    rng = np.random.default_rng() if rng is None else rng
    timings = {}
    t = time.perf_counter()
    points = [_observed_points(o) for o in objects]
    hm = HeightMap(points, rest_points, bin_size, params.heightmap)
    masses, coms = hm.mass_properties(len(points), params.density)
    given = [o.mass for o in objects]
    t = _stage(timings, 'bodies', t)
    best, zero, summaries = [], [], []
    p = params
    for k, (obj, stream) in enumerate(zip(objects, rng.spawn(len(objects)))):
        oid = int(obj.object_id)
        mass = masses[k] if given[k] is None else float(given[k])
        jaw, q_jaw, free_jaw, cup, q_cup, free_cup = observed_object_grasps(
            hm, k, mass, coms[k], p, stream, timings)
        jaw_map = p.jaw_calibration
        if p.jaw_rerank:
            t = time.perf_counter()
            q_jaw = reranked_jaw_quality(hm, k, jaw, q_jaw, p, mass, coms[k])
            jaw_map = IDENTITY_MAP
            _stage(timings, 'jaw_rerank', t)
        # The best grasp is chosen on the robust quality (the jaws' on the trees'
        # probability with jaw_rerank), then reported as a success probability: the
        # maps are monotone but flat beyond their end knots.
        best += _best(oid, 'parallel_jaw', q_jaw, jaw.positions, jaw.frames, jaw.widths,
                      jaw_map)
        best += _best(oid, 'suction', q_cup, cup.positions, cup.frames, cup.widths,
                      p.suction_calibration)
        if p.include_zero_quality:
            zero += _zero(oid, 'parallel_jaw', q_jaw, free_jaw, jaw, p,
                          lambda: observed.jaw_nominal_success(hm, k, jaw, p.jaw, p.friction))
            zero += _zero(oid, 'suction', q_cup, free_cup, cup, p,
                          lambda: observed.suction_nominal_success(
                              hm, k, cup, coms[k], max(mass, 1e-6), p.suction, p.friction))
        q_jaw = calibrated(q_jaw, *jaw_map)
        q_cup = calibrated(q_cup, *p.suction_calibration)
        summaries.append(ObjectQuality(oid, _max(q_jaw), _max(q_cup), len(jaw),
                                       int(free_jaw.sum()), len(cup), int(free_cup.sum())))
    return _result(summaries, best, zero, params, timings)
