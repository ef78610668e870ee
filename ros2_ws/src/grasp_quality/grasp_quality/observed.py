"""Grasps planned on the observed points: candidates, contacts, collisions, robust quality.

The scene is a :class:`~grasp_quality.heightmap.HeightMap` of every observed point
(objects, unsegmented points, walls; unseen space below silhouettes and in shadows
occupied). Both grippers approach from above within ``max_approach_angle`` (at most the
real driver's tilt limit, :data:`push_core.gripper.MAX_APPROACH_TILT_DEG`).

Parallel jaws (Dex-Net 2.0 Sec. V-A on a depth image): contact 1 is drawn on the
object's depth edges, the jaw axis inside the friction cone about its inward edge
normal (horizontal: jaws approach straight down); contact 2 is where that line leaves
the object's cells; kept when the line lies in contact 2's cone too and the width is
within the stroke. The grasp height puts the pad centre (radius r) uniformly from 0.2 r
below the lower edge point down to the floor (the tip :data:`FLOOR_CLEARANCE` above
it; a perturbed tip below the floor fails: the fingers jam on it). Closing: both
fingers move in from the full opening at that height; each stops at the first occupied
column that reaches above its tip (the points it meets at the grasp height); a finger
that starts inside a column lands on it. The two contacts must lie on one object and be
in force closure (soft fingers,
:func:`~grasp_quality.force_closure.force_closure_soft_pairs`). The camera sees no side
below the silhouette, so whether the pads hold through the lift is judged from what the
points show at the grasp height (:mod:`grasp_quality.jaw_hold`, a logistic model fitted
on executed grasps, over the robust quality and the points under the pads).

Suction (Dex-Net 3.0 Sec. IV): contact on an observed cell of the object, approach
along the normal of the plane fitted to the points under the cup (clipped into the tilt
cone); the seal as the simulated cup tests it (push_sim.suction_seal), on a quadric
fitted to the surface about the contact (:func:`quadric_patches`): every rim point over
the object's observed cells (rim coverage), the rim's deviation from its plane within
``flatness``, the spring model's strain within ``max_strain``, a smooth patch; then
resistance to the gravity wrench of the object's columns (mass = their volume times a
density).

Collisions: fingers (at the full opening), palm, suction cup and tool shaft against
every occupied column; descending straight down, a column that reaches above a box's
lowest face anywhere under it blocks the box or its way down; a tilted grasp comes in
along its approach from above the highest column, and that path is checked too
(:func:`probes_hit`).

Robust quality: the fraction of perturbed grasps (gripper and object translation and
yaw, friction, the centre of mass) that still succeed and do not collide (jaws: and
whose tips do not end below the floor; a sample that collides or does so scales the
hold probability, :func:`jaw_quality`), screened with
``screen_samples`` and refined with ``num_samples`` for the best ``refine_count``.
Everything is vectorised over grasps x samples x probe points. A monotone map fitted on
executed grasps turns it into a success probability
(``evaluate.QualityParams.jaw_calibration``).
"""

from dataclasses import dataclass
import functools
from typing import Callable

from grasp_quality.force_closure import force_closure_soft_pairs
from grasp_quality.heightmap import HeightMap
from grasp_quality.jaw_hold import (free_scaled_probability, hold_features,
                                    JAW_HOLD_MODEL, JawHoldModel, line_profile)
from grasp_quality.suction import resists_gravity, seal_strain
import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.gripper import ParallelJawGripper, SuctionGripper

#: Rim points of the seal test (a multiple of the spring model's 8 vertices), as the
#: simulated cup casts them (push_sim.suction_seal.SealParams.ring_points).
RIM_POINTS = 16
#: Largest deviation of a rim point from the rim's plane for a seal, m (the simulated
#: cup's flatness, push_sim.suction_seal.SealParams.flatness).
FLATNESS = 0.001
#: Support radius of the seal's surface patch, in cup radii [ours: 1.5: the rim and
#: a ring of cells beyond it, enough samples to average the fused cells' noise].
SEAL_SUPPORT = 1.5
#: Rings of the patch's samples (8 k points on ring k) and the fewest samples on the
#: object for a fit [ours: 3 rings, 49 points; 12].
PATCH_RINGS = 3
PATCH_MIN_SAMPLES = 12
#: A box counts as hitting a column higher than its lowest face by more than this, m
#: [ours: about two sensor sd of a fused cell].
CLEARANCE = 0.001
#: The lowest planned finger tip above the floor, m: a tip below the floor fails
#: (:func:`jaw_success`), and the cell's execution error (2 mm sd in z) put a tip
#: planned 1 mm up below it in a third of the grasps [ours: 2.5 sd].
FLOOR_CLEARANCE = 0.005
#: Most steps of an approach path checked (:func:`probes_hit`; the driver's 20 deg of
#: tilt over a 0.1 m rise is 18 cells of sideways travel).
MAX_PATH_STEPS = 18
#: Columns of the jaw noise table: dx, dy, dz, yaw, friction.
JAW_COLUMNS = 5
#: Columns of the suction noise table: translation (3), rotation vector (3), centre of
#: mass (3), friction.
CUP_COLUMNS = 10


@dataclass(frozen=True)
class Candidates:
    """Grasps of one object: positions (n, 3), frames (n, 3, 3) (x = jaw axis,
    z = approach), widths (n,) (0 for suction)."""

    positions: NDArray[np.float64]
    frames: NDArray[np.float64]
    widths: NDArray[np.float64]

    def __len__(self):
        return len(self.widths)


def _empty() -> Candidates:
    return Candidates(np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros(0))


def jaw_frames(axis_xy: NDArray) -> NDArray[np.float64]:
    """(n, 3, 3) frames of straight-down jaw grasps with horizontal jaw axes (n, 2)."""
    n = len(axis_xy)
    frames = np.zeros((n, 3, 3))
    frames[:, 0, 0], frames[:, 1, 0] = axis_xy[:, 0], axis_xy[:, 1]
    frames[:, 2, 2] = -1.0
    # y = z x x with z = -e_z: (a_y, -a_x, 0).
    frames[:, 0, 1], frames[:, 1, 1] = axis_xy[:, 1], -axis_xy[:, 0]
    return frames


def _rotate(v: NDArray, angle: NDArray) -> NDArray:
    c, s = np.cos(angle), np.sin(angle)
    return np.column_stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]])


def sample_jaw_grasps(hm: HeightMap, index: int, gripper: ParallelJawGripper, mu: float,
                      count: int, rng: np.random.Generator, oversample: int = 4
                      ) -> Candidates:
    """Up to ``count`` antipodal jaw grasps on object ``index``'s depth edges."""
    cells = np.flatnonzero(hm.edge.reshape(-1) & (hm.label.reshape(-1) == index))
    if len(cells) == 0:
        return _empty()
    m = count * oversample
    pick = cells[rng.integers(len(cells), size=m)]
    centres = hm.centres().reshape(-1, 2)
    xy1 = centres[pick] + (rng.random((m, 2)) - 0.5) * hm.pitch
    n1 = hm.normal.reshape(-1, 2)[pick]
    half_angle = np.arctan(mu)
    theta = half_angle * np.square(rng.random(m)) * np.where(rng.random(m) < 0.5, -1, 1)
    axis = _rotate(-n1, theta)
    step = 0.5 * hm.pitch
    t = np.arange(step, gripper.max_width + 2 * step, step)
    probe = xy1[:, None, :] + t[None, :, None] * axis[:, None, :]
    inside = hm.sample(probe, 'label')[0] == index
    out = ~inside
    exit_at = np.argmax(out, axis=1)
    width = t[exit_at] - step
    last = xy1 + (t[np.maximum(exit_at - 1, 0)])[:, None] * axis
    n2 = hm.sample(last, 'normal')[0]
    # The pad's depth below the lower edge point, uniform from 0.2 r down to the floor:
    # the hold (jaw_hold) grows with depth, collisions below the object decide how deep
    # is possible.
    depth = rng.random(m)
    ok = (inside[:, 0] & out.any(axis=1) & (width <= gripper.max_width)
          & (width >= max(gripper.min_width, hm.pitch))
          & (np.einsum('ij,ij->i', axis, n2) > np.cos(half_angle)))
    keep = np.flatnonzero(ok)[:count]
    h1 = hm.sample(xy1[keep], 'occupied')[0]
    h2 = hm.sample(last[keep], 'occupied')[0]
    edge = np.minimum(h1, h2)
    # The lowest tip: FLOOR_CLEARANCE above the floor, less (down to 1 mm) where the
    # object is lower than twice that.
    low = gripper.finger_radius + np.clip(0.5 * np.maximum(h1, h2), 0.001,
                                          FLOOR_CLEARANCE)
    high = np.maximum(edge - 0.2 * gripper.finger_radius, low)
    z = high - depth[keep] * (high - low)
    xy = xy1[keep] + 0.5 * width[keep, None] * axis[keep]
    z = above_landing(hm, index, xy, axis[keep], z, gripper)
    return Candidates(np.column_stack([xy, z]), jaw_frames(axis[keep]), width[keep])


#: Gap between a raised grasp's finger tips and the highest column under the open
#: fingers, m (:func:`above_landing`).
LANDING_GAP = 0.001


def above_landing(hm: HeightMap, index: int, xy: NDArray, axis_xy: NDArray, z: NDArray,
                  gripper: ParallelJawGripper) -> NDArray[np.float64]:
    """(n,) pad-centre heights ``z`` raised where the open fingers would land.

    A vertical grasp whose open fingers reach a column higher than their tips before
    the grasp height stops there: the simulated gripper's guarded approach on contact,
    a collision on the real arm. Such a grasp is planned where the descent would
    stop: tips :data:`LANDING_GAP` above the highest column under either finger's
    footprint (full opening), if the pad centre stays below the object's highest
    observed point on the jaw line (else the grasp is left as it is, and lands).
    """
    g = gripper
    n = len(z)
    if n == 0:
        return z
    half = 0.5 * g.max_width
    a = np.linspace(half, half + g.finger_thickness, 3)
    u = np.linspace(-g.finger_radius, g.finger_radius, 5)
    perp = np.column_stack([-axis_xy[:, 1], axis_xy[:, 0]])
    side = np.concatenate([a, -a])
    probe = (xy[:, None, None, :] + side[None, :, None, None] * axis_xy[:, None, None]
             + u[None, None, :, None] * perp[:, None, None])
    flat, _ = hm.cells(probe)
    land = hm.blocking.reshape(-1)[flat].reshape(n, -1).max(axis=1)
    raised = land + LANDING_GAP + g.finger_radius
    _, surf, _, lab = line_profile(hm, np.column_stack([xy, z]), axis_xy, half)
    top = np.where((lab == index) & np.isfinite(surf), surf, -np.inf).max(axis=1)
    return np.where((raised > z) & (raised < top), raised, z)


@dataclass(frozen=True)
class Closing:
    """Where the closing fingers stop: contacts p1, p2 (n, 3) and outward normals n1,
    n2 (n, 3); the width (n,); the label each finger met (n,); ``landed`` (a finger
    starts on a column), ``empty`` (neither finger met anything)."""

    p1: NDArray
    n1: NDArray
    p2: NDArray
    n2: NDArray
    width: NDArray
    label1: NDArray
    label2: NDArray
    landed: NDArray
    empty: NDArray


def close_jaws(hm: HeightMap, centres: NDArray, axis_xy: NDArray,
               gripper: ParallelJawGripper) -> Closing:
    """Close both fingers along the horizontal jaw axes at the grasp heights.

    The pad is probed on a line of 5 points across the axis every cell along it; only
    the blocking height is gathered for all probes, labels and normals at the two
    contacts.
    """
    step = hm.pitch
    half = 0.5 * gripper.max_width
    s = np.arange(-half, half + 0.5 * step, step)
    u = np.linspace(-gripper.finger_radius, gripper.finger_radius, 5)
    perp = np.column_stack([-axis_xy[:, 1], axis_xy[:, 0]])
    probe = (centres[:, None, None, :2] + s[None, :, None, None] * axis_xy[:, None, None]
             + u[None, None, :, None] * perp[:, None, None])
    flat, _ = hm.cells(probe)
    tip = centres[:, 2] - gripper.finger_radius
    blocked = hm.blocking.reshape(-1)[flat] > tip[:, None, None]
    any_s = blocked.any(axis=2)
    k = len(s)
    k1 = np.argmax(any_s, axis=1)
    k2 = k - 1 - np.argmax(any_s[:, ::-1], axis=1)
    rows = np.arange(len(centres))
    c1 = flat[rows, k1, np.argmax(blocked[rows, k1], axis=1)]
    c2 = flat[rows, k2, np.argmax(blocked[rows, k2], axis=1)]
    s1, s2 = s[k1] - 0.5 * step, s[k2] + 0.5 * step
    axis3 = np.column_stack([axis_xy, np.zeros(len(axis_xy))])
    normals = hm.normal.reshape(-1, 2)
    labels = hm.label.reshape(-1)
    zero = np.zeros((len(centres), 1))
    return Closing(centres + s1[:, None] * axis3, np.hstack([normals[c1], zero]),
                   centres + s2[:, None] * axis3, np.hstack([normals[c2], zero]), s2 - s1,
                   labels[c1], labels[c2], any_s[:, 0] | any_s[:, -1], ~any_s.any(axis=1))


def _box_probes(centre: NDArray, halfs: NDArray, spacing: float) -> NDArray:
    """(k, 3) points on a box's deepest face (+z along the approach), grasp frame."""
    nx = max(2, int(np.ceil(2 * halfs[0] / spacing)) + 1)
    ny = max(2, int(np.ceil(2 * halfs[1] / spacing)) + 1)
    x, y = np.meshgrid(np.linspace(-halfs[0], halfs[0], nx),
                       np.linspace(-halfs[1], halfs[1], ny), indexing='ij')
    return np.column_stack([x.ravel() + centre[0], y.ravel() + centre[1],
                            np.full(x.size, centre[2] + halfs[2])])


def jaw_probes(gripper: ParallelJawGripper, spacing: float) -> NDArray[np.float64]:
    """(k, 3) probe points of both fingers (fully open) and the palm, grasp frame."""
    g = gripper
    fz = g.finger_radius - 0.5 * g.finger_length
    pz = g.finger_radius - g.finger_length - 0.5 * g.palm_size[2]
    fx = 0.5 * g.max_width + 0.5 * g.finger_thickness
    finger = 0.5 * np.array([g.finger_thickness, 2 * g.finger_radius, g.finger_length])
    palm = 0.5 * np.asarray(g.palm_size, dtype=np.float64)
    return np.vstack([_box_probes(np.array([-fx, 0.0, fz]), finger, spacing),
                      _box_probes(np.array([fx, 0.0, fz]), finger, spacing),
                      _box_probes(np.array([0.0, 0.0, pz]), palm, 3 * spacing)])


def cup_probes(gripper: SuctionGripper, spacing: float) -> tuple[NDArray, NDArray]:
    """Probe points (grasp frame) of the cup's lip region and of the tool shaft."""
    r = gripper.cup_radius
    cup = _box_probes(np.array([0.0, 0.0, -0.5 * gripper.cup_length]),
                      np.array([r, r, 0.5 * gripper.cup_length]), spacing)
    shaft_half = 0.5 * np.asarray(gripper.shaft_size, dtype=np.float64)
    shaft = _box_probes(np.array([0.0, 0.0, -gripper.cup_length - shaft_half[2]]),
                        shaft_half, 2 * spacing)
    return cup, shaft


def in_frames(frames: NDArray, points: NDArray) -> NDArray[np.float64]:
    """(n, k, 3) the points (k, 3) of a frame in each of the frames (n, 3, 3): the
    rotation only, one multiply-add per term (six times einsum's 'nij,kj->nki' here,
    without the threaded BLAS; see quadric_patches)."""
    out = np.empty((len(frames), len(points), 3))
    for i in range(3):
        np.multiply(frames[:, i, 0, None], points[:, 0], out=out[..., i])
        out[..., i] += frames[:, i, 1, None] * points[:, 1]
        out[..., i] += frames[:, i, 2, None] * points[:, 2]
    return out


def probes_hit(hm: HeightMap, positions: NDArray, frames: NDArray, probes: NDArray,
               skip_label: NDArray | None = None, prune: bool = True
               ) -> NDArray[np.bool_]:
    """(n,) bool: a column reaches above a probe point at the grasp pose or anywhere on
    the straight approach to it (along ``frames[:, :, 2]`` from above the highest
    column); columns labelled ``skip_label`` (n,) do not count (the object a suction
    cup touches).

    Straight down, the pose decides (a column above a box's lowest face blocks the box
    or its way). A tilted approach comes in sideways: the simulated cell's guarded move
    runs along the approach from above the bin (push_sim.grasp_run), and a cup tilted
    towards a wall meets the wall's top 40 to 90 mm before the grasp
    (docs/results/grasp_miss_diagnosis). The path is checked at steps of at most one
    cell of sideways travel, up to where every probe is above the highest column.
    ``prune`` (the default) skips the paths no column nearby can block (same answer).
    """
    world = positions[:, None, :] + in_frames(frames, probes)
    hit = _columns_hit(hm, world, skip_label).any(axis=1)
    approach = frames[:, :, 2]
    down = np.maximum(-approach[:, 2], 1e-6)
    low = world[..., 2].min(axis=1)
    rise = np.maximum(hm.highest + CLEARANCE - low, 0.0)
    travel = rise * np.hypot(approach[:, 0], approach[:, 1]) / down
    rows = np.flatnonzero(~hit & (travel > 0.5 * hm.pitch))
    if len(rows) == 0:
        return hit
    steps = int(min(np.ceil(travel[rows].max() / hm.pitch), MAX_PATH_STEPS))
    if not prune:
        return _path_hit(hm, world, approach, rise / down, steps, rows, skip_label, hit)
    # Only a column higher than the lowest probe within reach of the path can block it
    # (the highest column in a square about the grasp, one query per grasp): most
    # grasps in the bin's middle skip the path.
    reach = (np.abs(world[rows, :, :2] - positions[rows, None, :2]).max(axis=(1, 2))
             + travel[rows])
    near = hm.highest_within(int(np.ceil(reach.max() / hm.pitch)) + 1)
    flat, _ = hm.cells(positions[rows, :2])
    rows = rows[near.reshape(-1)[flat] > low[rows] + CLEARANCE]
    if len(rows) == 0:
        return hit
    return _path_hit(hm, world, approach, rise / down, steps, rows, skip_label, hit)


def _path_hit(hm, world, approach, length, steps, rows, skip_label, hit):
    """``hit`` with the approach paths (``length`` back along the approach, in
    ``steps``) of grasps ``rows`` checked (:func:`probes_hit`)."""
    back = length[rows, None] * (np.arange(1, steps + 1) / steps)
    path = (world[rows, None] - back[:, :, None, None] * approach[rows, None, None, :])
    skip = None if skip_label is None else np.repeat(skip_label[rows], steps)
    on_path = _columns_hit(hm, path.reshape(len(rows) * steps, -1, 3), skip)
    hit[rows] = on_path.reshape(len(rows), -1).any(axis=1)
    return hit


def _columns_hit(hm: HeightMap, world: NDArray, skip_label: NDArray | None
                 ) -> NDArray[np.bool_]:
    """(n, k) bool: the column under each point (n, k, 3) reaches above it."""
    flat, _ = hm.cells(world[..., :2])
    hit = hm.blocking.reshape(-1)[flat] > world[..., 2] + CLEARANCE
    if skip_label is not None:
        hit &= hm.label.reshape(-1)[flat] != skip_label[:, None]
    return hit


def on_floor(centres: NDArray, gripper: ParallelJawGripper) -> NDArray[np.float64]:
    """Grasp centres raised so that the finger tips are not below the floor (the guarded
    approach stops there)."""
    out = centres.copy()
    out[:, 2] = np.maximum(out[:, 2], gripper.finger_radius)
    return out


def side_height(hm: HeightMap, index: int, centres: NDArray, axis_xy: NDArray,
                gripper: ParallelJawGripper) -> NDArray[np.float64]:
    """(n,) height (m) of the object's side the pads press on: from the finger tip (or
    the floor) up to the object's highest observed point on the jaw line; 0 where the
    line meets none of its points."""
    s = np.arange(-0.5 * gripper.max_width, 0.5 * gripper.max_width + 0.5 * hm.pitch,
                  hm.pitch)
    xy = centres[:, None, :2] + s[None, :, None] * axis_xy[:, None, :]
    surface, label = hm.sample(xy, 'surface', 'label')
    top = np.where((label == index) & np.isfinite(surface), surface, -np.inf).max(axis=1)
    tip = np.maximum(centres[:, 2] - gripper.finger_radius, 0.0)
    return np.where(np.isfinite(top), np.maximum(top - tip, 0.0), 0.0)


def jaw_success(hm: HeightMap, index: int, centres: NDArray, axis_xy: NDArray,
                mu: NDArray, gripper: ParallelJawGripper, probes: NDArray
                ) -> tuple[NDArray, NDArray]:
    """(success, collision) of jaw grasps on object ``index``: the finger tips not
    below the floor, no finger lands, both contacts on one object, force closure;
    collision of fingers or palm.

    A tip below the floor fails: the fingers press on it, and unless the guarded
    approach stops first the floor's friction holds them open (the simulated cell's
    jaws close on nothing a third of the time when the executed tip ends 0 to 2 mm
    below the floor, almost never above it: docs/results/grasp_miss_diagnosis). Such
    centres are raised onto the floor (:func:`on_floor`) for the rest of the test.
    """
    floor_ok = centres[:, 2] >= gripper.finger_radius
    centres = on_floor(centres, gripper)
    c = close_jaws(hm, centres, axis_xy, gripper)
    torsion = gripper.torsional_friction * gripper.finger_radius
    ok = (floor_ok & ~c.landed & ~c.empty & (c.label1 == c.label2) & (c.label1 >= 0)
          & (c.width >= gripper.min_width)
          & force_closure_soft_pairs(c.p1, c.n1, c.p2, c.n2, mu, torsion))
    collide = c.landed | probes_hit(hm, centres, jaw_frames(axis_xy), probes)
    return ok & ~collide, collide


def jaw_quality(hm: HeightMap, index: int, grasps: Candidates, gripper, mu, uncertainty,
                samples: int, screen: int, refine: int, rng,
                hold: JawHoldModel | None = JAW_HOLD_MODEL,
                detail: dict | None = None, allowed: NDArray | None = None
                ) -> tuple[NDArray, NDArray]:
    """(quality (n,), collision-free (n,)) of jaw grasps: the robust quality (module
    docstring) through :func:`grasp_quality.jaw_hold.hold_probability` of ``hold``
    (None: the robust quality alone). Grasps are refined in the order of that
    probability at their screened quality.

    With ``hold``, a sample whose fingers or palm collide, or whose tips end below the
    floor, is a miss whatever the pads would hold: the quality is P = c hold(q / c),
    c the fraction of the grasp's samples free of both, q / c the robust quality among
    them (c = 1: the hold probability as fitted); screened grasps are ranked by it
    too. The hold model's odds grow only as q^0.58, so a grasp whose palm meets a bin
    wall in a third of the samples kept most of its quality, and missed so in the
    simulated cell (docs/results/grasp_miss_diagnosis).

    ``detail``, a dict, receives the hold model's inputs per grasp: ``robust`` (q, the
    fraction of samples that close in force closure free of collisions) and ``free``
    (c), as the refit of the hold model needs them (``scripts/fit_jaw_hold.py``).

    ``allowed`` (n,) bool: grasps the arm may execute (``push_core.reach``); the others
    are not collision-free and get no quality. Every grasp's samples are drawn either
    way, so the allowed grasps keep their draws.
    """
    n = len(grasps)
    probes = jaw_probes(gripper, 2 * hm.pitch)
    if n == 0:
        return np.zeros(0), np.zeros(0, dtype=bool)
    axis = grasps.frames[:, :2, 0]
    ok0, hit0 = jaw_success(hm, index, grasps.positions, axis, np.full(n, mu), gripper,
                            probes)
    if allowed is not None:
        hit0 = hit0 | ~np.asarray(allowed, dtype=bool)
    trans = np.hypot(uncertainty.grasp_translation, uncertainty.object_translation)
    yaw = np.hypot(uncertainty.grasp_rotation, uncertainty.object_rotation)
    scale = np.array([trans, trans, trans, yaw, uncertainty.friction_sd])

    # Per grasp, the samples tried and those blocked (a collision, or the tips below
    # the floor): the trial records them for the rank below.
    tried, blocked = np.zeros(n), np.zeros(n)

    def trial(z, rows):
        d = z * scale
        centres = grasps.positions[rows] + d[:, :3]
        ok, collide = jaw_success(hm, index, centres, _rotate(axis[rows], d[:, 3]),
                                  np.maximum(mu + d[:, 4], 0.0), gripper, probes)
        tried[:] += np.bincount(rows, minlength=n)
        blocked[:] += np.bincount(rows, collide | (centres[:, 2] < gripper.finger_radius),
                                  minlength=n)
        return ok
    if hold is None:
        q = race(trial, ~hit0, samples, screen, refine, rng, JAW_COLUMNS)
        _fill_detail(detail, q, tried, blocked)
        return q, ~hit0
    features = hold_features(hm, index, grasps.positions, axis, gripper)

    def rank(q):
        return free_scaled_probability(q, _free_fraction(tried, blocked), features, hold)
    q = race(trial, ~hit0, samples, screen, refine, rng, JAW_COLUMNS, rank)
    _fill_detail(detail, q, tried, blocked)
    return rank(q), ~hit0


def _free_fraction(tried: NDArray, blocked: NDArray) -> NDArray[np.float64]:
    """(n,) fraction of each grasp's tried samples free of collisions and the floor
    (1 where none was tried)."""
    return 1.0 - blocked / np.maximum(tried, 1.0)


def _fill_detail(detail: dict | None, q: NDArray, tried: NDArray, blocked: NDArray):
    if detail is not None:
        detail['robust'] = q.copy()
        detail['free'] = _free_fraction(tried, blocked)


def jaw_nominal_success(hm: HeightMap, index: int, grasps: Candidates,
                        gripper: ParallelJawGripper, mu: float) -> NDArray[np.bool_]:
    """(n,) bool: the unperturbed jaw grasps succeed (:func:`jaw_success`, friction
    ``mu``): what ranks grasps whose robust quality is 0."""
    if len(grasps) == 0:
        return np.zeros(0, dtype=bool)
    return jaw_success(hm, index, grasps.positions, grasps.frames[:, :2, 0],
                       np.full(len(grasps), mu), gripper, jaw_probes(gripper, 2 * hm.pitch))[0]


def suction_nominal_success(hm: HeightMap, index: int, grasps: Candidates, com: NDArray,
                            mass: float, gripper: SuctionGripper, mu: float
                            ) -> NDArray[np.bool_]:
    """(n,) bool: the unperturbed suction grasps seal, hold and do not collide
    (:func:`suction_success`)."""
    if len(grasps) == 0:
        return np.zeros(0, dtype=bool)
    return suction_success(hm, index, grasps.positions, grasps.frames, com, mass,
                           np.full(len(grasps), mu), gripper,
                           cup_probes(gripper, 2 * hm.pitch))[0]


def race(trial, free: NDArray, samples: int, screen: int, refine: int,
         rng: np.random.Generator, columns: int,
         rank: Callable[[NDArray], NDArray] | None = None) -> NDArray[np.float64]:
    """Screen all ``free`` grasps with ``screen`` samples, refine the best ``refine``
    (by ``rank`` (n,) -> (n,) of the screened success, default the success itself,
    ranks of 0 never) with all ``samples`` (their first samples are the screening
    ones).

    ``trial(z, rows)`` -> (m,) bool: success of grasps ``rows`` (m,) under the
    standard-normal rows ``z`` (m, columns). The table of every grasp is drawn whether
    or not it is free, so a grasp's samples depend only on its index and the seed.
    """
    n = len(free)
    table = rng.standard_normal((n, samples, columns))
    used = min(screen, samples)
    idx = np.flatnonzero(free)
    q = np.zeros(n)
    if len(idx) == 0:
        return q
    rows = np.repeat(idx, used)
    hits = trial(table[idx, :used].reshape(-1, columns), rows).reshape(-1, used)
    q[idx] = hits.mean(axis=1)
    order = q if rank is None else rank(q)
    top = idx[np.argsort(-order[idx], kind='stable')[:refine]]
    top = top[order[top] > 0.0]
    out = np.zeros(n)
    if len(top) == 0 or used == samples:
        out[top] = q[top]
        return out
    rows = np.repeat(top, samples - used)
    more = trial(table[top, used:].reshape(-1, columns), rows).reshape(-1, samples - used)
    out[top] = (used * q[top] + more.sum(axis=1)) / samples
    return out


def _disc(radius: float, rings: int = 2, per_ring: int = 8) -> NDArray[np.float64]:
    pts = [np.zeros((1, 2))]
    for k in range(1, rings + 1):
        a = np.linspace(0.0, 2 * np.pi, per_ring * k, endpoint=False)
        pts.append(radius * k / rings * np.column_stack([np.cos(a), np.sin(a)]))
    return np.vstack(pts)


def _clip_tilt(approach: NDArray, max_angle: float) -> NDArray:
    """Approaches rotated towards -z so that their tilt is at most ``max_angle``."""
    cos_t = np.clip(-approach[:, 2], -1.0, 1.0)
    over = cos_t < np.cos(max_angle)
    if not over.any():
        return approach
    side = approach[over, :2]
    side /= np.maximum(np.linalg.norm(side, axis=1, keepdims=True), 1e-12)
    out = approach.copy()
    out[over] = np.column_stack([side * np.sin(max_angle),
                                 np.full(over.sum(), -np.cos(max_angle))])
    return out


def cup_frames(approach: NDArray) -> NDArray[np.float64]:
    """(n, 3, 3) frames with z = approach and x horizontal."""
    z = approach / np.linalg.norm(approach, axis=1, keepdims=True)
    x = np.cross(np.array([0.0, 1.0, 0.0]), z)
    small = np.linalg.norm(x, axis=1) < 1e-6
    x[small] = np.cross(np.array([1.0, 0.0, 0.0]), z[small])
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    return np.stack([x, np.cross(z, x), z], axis=2)


def sample_suction_grasps(hm: HeightMap, index: int, gripper: SuctionGripper, count: int,
                          rng: np.random.Generator, oversample: int = 3) -> Candidates:
    """Up to ``count`` suction grasps on object ``index``'s observed cells whose cup
    disc lies on the object's points, approach along the patch normal (the plane fitted
    to the points under the cup, clipped into the tilt cone)."""
    flat = hm.label.reshape(-1) == index
    cells = np.flatnonzero(flat & hm.observed.reshape(-1))
    if len(cells) == 0:
        return _empty()
    m = count * oversample
    pick = cells[rng.integers(len(cells), size=m)]
    xy = hm.centres().reshape(-1, 2)[pick] + (rng.random((m, 2)) - 0.5) * hm.pitch
    disc = _disc(gripper.cup_radius)
    z, lab = hm.sample(xy[:, None, :] + disc, 'surface', 'label')
    design = np.column_stack([disc, np.ones(len(disc))])
    good = np.flatnonzero(np.all((lab == index) & np.isfinite(z), axis=1))[:count]
    # z = a x + b y + c (einsum: see quadric_patches)
    coef = np.einsum('mk,jk->mj', np.nan_to_num(z), np.linalg.pinv(design))
    normal = np.column_stack([-coef[:, 0], -coef[:, 1], np.ones(m)])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    approach = _clip_tilt(-normal[good], gripper.max_approach_angle)
    points = np.column_stack([xy[good], coef[good, 2]])
    return Candidates(points, cup_frames(approach), np.zeros(len(points)))


def project_rim(hm: HeightMap, contacts: NDArray, frames: NDArray, gripper: SuctionGripper
                ) -> tuple[NDArray, NDArray, NDArray]:
    """Rim points cast along the approach onto the observed surface.

    Returns (hits (n, 1 + RIM_POINTS, 3), labels, valid (n, 1 + RIM_POINTS)); point 0
    is the cup's centre (where the guarded approach meets the surface), the others the
    rim; a point over a cell without points is not valid (a hole or an edge).
    """
    a = np.linspace(0.0, 2 * np.pi, RIM_POINTS, endpoint=False)
    ring = gripper.cup_radius * np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)])
    ring = np.vstack([np.zeros((1, 3)), ring])
    start = contacts[:, None, :] + in_frames(frames, ring)
    d = frames[:, None, :, 2]
    dz = np.minimum(d[..., 2], -1e-6)
    t = np.zeros(start.shape[:2])
    for _ in range(3):
        z = hm.sample((start + t[..., None] * d)[..., :2], 'surface')[0]
        t = np.where(np.isfinite(z), (z - start[..., 2]) / dz, t)
    hits = start + t[..., None] * d
    z, lab = hm.sample(hits[..., :2], 'surface', 'label')
    return hits, lab, np.isfinite(z)


@functools.lru_cache(maxsize=1)
def _patch() -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
    """Sample offsets of the seal's surface patch on the unit disc (m, 2), the quadric
    design (m, 6) at them, its row outer products (m, 36), the mask of the samples
    inside the cup (m,) and the design's pseudo-inverse (6, m)."""
    disc = _disc(1.0, PATCH_RINGS, 8)
    u, v = disc[:, 0], disc[:, 1]
    design = np.column_stack([u * u, u * v, v * v, u, v, np.ones_like(u)])
    outer = (design[:, :, None] * design[:, None, :]).reshape(len(disc), 36)
    inner = np.linalg.norm(disc, axis=1) <= 1.0 / SEAL_SUPPORT + 1e-9
    return disc, design, outer, inner, np.linalg.pinv(design)


def quadric_patches(hm: HeightMap, index: int, contacts: NDArray, radius: float
                    ) -> tuple[NDArray, NDArray, NDArray]:
    """Quadrics fitted to object ``index``'s observed surface about each contact.

    The surface map is sampled on :data:`PATCH_RINGS` rings out to
    ``SEAL_SUPPORT * radius`` about each contact (49 points); the samples on the
    object's observed cells are fitted, least squares, with
    z - z_c = a u^2 + b uv + c v^2 + d u + e v + f, (u, v) = (x - x_c, y - y_c) / R and
    R the support radius. A smooth local surface averages the fused cells' noise and
    their 2 mm steps, where the cup's ring samples the true surface.

    Returns
    -------
    coef : (n, 6) float64
        a..f in metres (per unit of the normalised offsets).
    ok : (n,) bool
        At least :data:`PATCH_MIN_SAMPLES` samples on the object.
    roughness : (n,) float64
        rms deviation (m) of the samples inside the cup from the quadric (0 if none).
    """
    disc, design, outer, inner, pinv = _patch()
    z, lab = hm.sample(contacts[:, None, :2] + (SEAL_SUPPORT * radius) * disc,
                       'surface', 'label')
    on = (lab == index) & np.isfinite(z)
    dz = np.where(on, np.nan_to_num(z) - contacts[:, None, 2], 0.0)
    # einsum, not @: these small products are slower through the threaded BLAS on a
    # loaded 2-core machine than in numpy's own loops. Patches with every sample on the
    # object share one pseudo-inverse; the others are solved weighted.
    coef = np.einsum('nk,mk->nm', dz, pinv)
    part = np.flatnonzero(~on.all(axis=1))
    if len(part):
        w = on[part].astype(np.float64)
        ata = np.einsum('nk,km->nm', w, outer).reshape(-1, 6, 6) + 1e-9 * np.eye(6)
        atb = np.einsum('nk,km->nm', dz[part], design)
        coef[part] = np.linalg.solve(ata, atb[..., None])[..., 0]
    err = np.where(on, dz - np.einsum('nm,km->nk', coef, design), 0.0)[:, inner]
    count = on[:, inner].sum(axis=1)
    rough = np.sqrt((err ** 2).sum(axis=1) / np.maximum(count, 1))
    return coef, on.sum(axis=1) >= PATCH_MIN_SAMPLES, rough


def ring_on_quadric(coef: NDArray, contacts: NDArray, frames: NDArray, radius: float
                    ) -> NDArray[np.float64]:
    """(n, 1 + RIM_POINTS, 3) cup centre and rim cast along the approach onto the
    quadrics of :func:`quadric_patches` (what the simulated cup's rays meet)."""
    a = np.linspace(0.0, 2 * np.pi, RIM_POINTS, endpoint=False)
    ring = radius * np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)])
    ring = np.vstack([np.zeros((1, 3)), ring])
    start = in_frames(frames, ring)          # relative to the contact
    d = frames[:, None, :, 2]
    dz = np.minimum(d[..., 2], -1e-6)
    support = SEAL_SUPPORT * radius
    c = coef[:, None, :]
    t = np.zeros(start.shape[:2])
    for _ in range(3):
        p = start + t[..., None] * d
        u, v = p[..., 0] / support, p[..., 1] / support
        z = (c[..., 0] * u * u + c[..., 1] * u * v + c[..., 2] * v * v + c[..., 3] * u
             + c[..., 4] * v + c[..., 5])
        t = (z - start[..., 2]) / dz
    return contacts[:, None, :] + start + t[..., None] * d


def seal_tests(hm: HeightMap, index: int, contacts: NDArray, frames: NDArray,
               gripper: SuctionGripper, every_rim: bool = True) -> dict:
    """Each test of :func:`seal` separately: (n,) bool ``covered``, ``fitted``,
    ``smooth``, ``flat``, ``strain_ok`` and the (n,) float ``strain`` and ``flatness``
    (m) they judge; ``strain`` is the smaller of ``quadric_strain`` and ``rim_strain``
    (:func:`seal_strain_estimate`). Without ``every_rim`` the rim is cast only where it
    can decide the seal (the quadric's strain too high, every other test passed;
    ``rim_strain`` NaN elsewhere): the seal is the same, the suction quality's samples
    are 20 % faster."""
    coef, fitted, rough = quadric_patches(hm, index, contacts, gripper.cup_radius)
    pts = ring_on_quadric(coef, contacts, frames, gripper.cup_radius)
    centre, hits = pts[:, 0], pts[:, 1:]
    flat, _ = hm.cells(hits[..., :2])
    covered = np.all((hm.label.reshape(-1)[flat] == index)
                     & hm.observed.reshape(-1)[flat], axis=1)
    centred = hits - hits.mean(axis=1, keepdims=True)
    cov = np.einsum('nki,nkj->nij', centred, centred)
    _, vecs = np.linalg.eigh(cov)
    flatness = np.abs(np.einsum('nki,ni->nk', centred, vecs[:, :, 0])).max(axis=1)
    step = RIM_POINTS // gripper.num_perimeter
    approach = frames[:, :, 2]
    q_strain = seal_strain(centre, hits[:, ::step], approach, gripper)
    smooth, flat_ok = rough <= FLATNESS, flatness <= FLATNESS
    cast = np.arange(len(contacts)) if every_rim else np.flatnonzero(
        covered & fitted & smooth & flat_ok & (q_strain > gripper.max_strain))
    r_strain = np.full(len(contacts), np.nan)
    if len(cast):
        rim, _, _ = project_rim(hm, contacts[cast], frames[cast], gripper)
        r_strain[cast] = seal_strain(rim[:, 0], rim[:, 1::step], approach[cast], gripper)
    strain = seal_strain_estimate(q_strain, r_strain)
    return {'covered': covered, 'fitted': fitted, 'smooth': smooth,
            'flat': flat_ok, 'strain_ok': strain <= gripper.max_strain,
            'strain': strain, 'quadric_strain': q_strain, 'rim_strain': r_strain,
            'flatness': flatness}


def seal_strain_estimate(quadric_strain: ArrayLike, rim_strain: ArrayLike
                         ) -> NDArray[np.float64]:
    """(n,) spring strain of the cup's seal from two estimates: the smaller of the
    strain on the local quadric (:func:`ring_on_quadric`) and on the rim cast onto the
    cell surface (:func:`project_rim`); NaN of one gives the other.

    Both overestimate the strain the simulated cup's rays measure: strain is a largest
    relative spring deformation, so surface noise and the 2 mm steps only add to it,
    and the two estimates err apart (the quadric smooths over 1.5 cup radii, the rim
    reads single cells). Against the sim cup's rays on fit heaps 400..414 of seed 2026
    (scripts/seal_strain_check.py, 4,499 candidates, 1,886 seals) the quadric's median
    excess was 0.008; at the same limit the smaller of the two missed 253 seals
    instead of 357, with 47 false positives instead of 36.
    """
    q = np.asarray(quadric_strain, dtype=np.float64)
    r = np.asarray(rim_strain, dtype=np.float64)
    if q.shape != r.shape:
        raise ValueError(f'expected strains of one shape, got {q.shape} and {r.shape}')
    return np.fmin(q, r)


def seal(hm: HeightMap, index: int, contacts: NDArray, frames: NDArray,
         gripper: SuctionGripper) -> NDArray[np.bool_]:
    """(n,) bool: the simulated cup's seal test on the observed surface [Dex-Net 3.0
    Sec. IV-B; push_sim.suction_seal.seal_from_ring].

    The rim is cast along the approach onto the local quadric of
    :func:`quadric_patches`. Rim coverage: every rim point over the object's observed
    cells (no hole, edge or other object under the lip). On the quadric: the rim's
    largest deviation from its plane within :data:`FLATNESS`, the spring model's
    strain within ``max_strain``; the patch must be smooth (rms residual of its fit
    within :data:`FLATNESS`: a step is not). :func:`seal_tests` has each test.
    """
    t = seal_tests(hm, index, contacts, frames, gripper, every_rim=False)
    return t['covered'] & t['fitted'] & t['smooth'] & t['flat'] & t['strain_ok']


def _rotations(v: NDArray) -> NDArray:
    """(m, 3, 3) rotation matrices of rotation vectors (Rodrigues)."""
    angle = np.linalg.norm(v, axis=1)
    k = v / np.maximum(angle, 1e-12)[:, None]
    kx = np.zeros((len(v), 3, 3))
    kx[:, 0, 1], kx[:, 0, 2], kx[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    kx[:, 1, 0], kx[:, 2, 0], kx[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * kx + (1 - c) * np.einsum('nij,njk->nik', kx, kx)


def suction_success(hm, index, contacts, frames, com, mass, mu, gripper, probes,
                    collisions: bool = True) -> tuple[NDArray, NDArray | None]:
    """(success, collision) of suction grasps on object ``index``. Without
    ``collisions`` the collision is None and checked only for the grasps that seal and
    hold (the success is the same, the robust quality's samples are faster)."""
    cup, shaft = probes
    ok = seal(hm, index, contacts, frames, gripper)
    ok &= resists_gravity(contacts, frames, com, mass, mu, gripper)
    rows = np.arange(len(contacts)) if collisions else np.flatnonzero(ok)
    collide = np.zeros(len(contacts), dtype=bool)
    if len(rows):
        skip = np.full(len(rows), index)
        collide[rows] = (probes_hit(hm, contacts[rows], frames[rows], cup, skip)
                         | probes_hit(hm, contacts[rows], frames[rows], shaft))
    return ok & ~collide, collide if collisions else None


def suction_quality(hm: HeightMap, index: int, grasps: Candidates, com: NDArray,
                    mass: float, gripper, mu, uncertainty, samples, screen, refine, rng,
                    allowed: NDArray | None = None) -> tuple[NDArray, NDArray]:
    """(robust quality (n,), collision-free (n,)) of suction grasps; ``allowed`` as in
    :func:`jaw_quality`."""
    n = len(grasps)
    if n == 0:
        return np.zeros(0), np.zeros(0, dtype=bool)
    probes = cup_probes(gripper, 2 * hm.pitch)
    _, hit0 = suction_success(hm, index, grasps.positions, grasps.frames, com, mass,
                              np.full(n, mu), gripper, probes)
    if allowed is not None:
        hit0 = hit0 | ~np.asarray(allowed, dtype=bool)
    u = uncertainty
    trans = np.hypot(u.grasp_translation, u.object_translation)
    rot = np.hypot(u.grasp_rotation, u.object_rotation)
    scale = np.array([trans] * 3 + [rot] * 3 + [u.com_translation] * 3 + [u.friction_sd])

    def trial(z, rows):
        d = z * scale
        frames = np.einsum('nij,njk->nik', _rotations(d[:, 3:6]), grasps.frames[rows])
        return suction_success(hm, index, grasps.positions[rows] + d[:, :3], frames,
                               com + d[:, 6:9], mass, np.maximum(mu + d[:, 9], 0.0),
                               gripper, probes, collisions=False)[0]
    q = race(trial, ~hit0, samples, screen, refine, rng, CUP_COLUMNS)
    return q, ~hit0
