"""Parallel-jaw grasps: antipodal sampling, jaw closing, collisions, robust quality.

Dex-Net 2.0 style (Mahler et al., RSS 2017, Sec. III and V-A): sample contact pairs
whose connecting line lies inside both friction cones, then estimate the probability of
force closure under Gaussian perturbation of grasp pose, object pose and friction. The
grasp frame has x = jaw axis, z = approach (pointing from the gripper into the bin),
origin at the jaw centre. Top-down executability: the approach is the direction
perpendicular to the jaw axis closest to -z, and a grasp is sampled only when its angle
to -z (equal to the jaw axis tilt from horizontal) is at most ``max_approach_angle``.

Every step is vectorised over grasps x perturbation samples x pad rays; there is no
Python loop per grasp.
"""

from dataclasses import dataclass

from grasp_quality.collision import boxes_collide, Obstacles, world_boxes
from grasp_quality.force_closure import force_closure_soft_pairs
from grasp_quality.geometry import (any_perpendicular, Body, cast_rays, cross,
                                    frames_from_axis_approach, rotations_from_vectors,
                                    sample_surface)
from grasp_quality.grippers import Uncertainty
import numpy as np
from numpy.typing import NDArray
from push_core.gripper import ParallelJawGripper

_DOWN = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True)
class JawGrasps:
    """Parallel-jaw grasps on one object, bin frame.

    Attributes
    ----------
    centres : (n, 3) float64
        Jaw centres, metres.
    frames : (n, 3, 3) float64
        Columns x = jaw axis, y, z = approach.
    widths : (n,) float64
        Distance between the nominal contacts, metres.
    """

    centres: NDArray[np.float64]
    frames: NDArray[np.float64]
    widths: NDArray[np.float64]

    def __len__(self):
        return len(self.widths)


def sample_antipodal_grasps(body: Body, gripper: ParallelJawGripper, mu: float,
                            count: int, rng: np.random.Generator, oversample: int = 6
                            ) -> JawGrasps:
    """Sample up to ``count`` approximately antipodal, top-down executable grasps.

    Contact 1 is area-uniform on faces whose normal tilts at most
    ``max_approach_angle`` from horizontal; the jaw axis lies in the friction cone at
    contact 1 (Dex-Net 2.0 Sec. V-A; angle to the normal atan(mu) U^2, U uniform);
    contact 2 is where that line leaves the object. Kept when contact 2's cone also
    contains the line, the width is within the jaw limits and the axis tilt is within
    ``max_approach_angle``.

    Returns
    -------
    JawGrasps
        Possibly fewer than ``count`` (none when the object is too wide everywhere).
    """
    sin_tilt = np.sin(gripper.max_approach_angle)
    mask = np.abs(body.face_normals[:, 2]) <= sin_tilt
    c1, n1 = sample_surface(body, count * oversample, rng, mask)
    if len(c1) == 0:
        return _empty_grasps()
    half_angle = np.arctan(mu)
    # Dex-Net 2.0 draws the axis inside the friction cone; the angle is biased towards
    # the normal (theta = atan(mu) U^2) so that ~100 samples hold near-antipodal pairs,
    # whose robust quality is highest.
    theta = half_angle * np.square(rng.random(len(c1)))
    phi = rng.random(len(c1)) * 2.0 * np.pi
    t1 = any_perpendicular(n1)
    t2 = cross(n1, t1)
    axis = (np.cos(theta)[:, None] * -n1 + np.sin(theta)[:, None]
            * (np.cos(phi)[:, None] * t1 + np.sin(phi)[:, None] * t2))
    far = 2.0 * gripper.max_width + 1.0
    t, n2, hit = cast_rays(body, c1 + far * axis, -axis)
    c2 = c1 + (far - t)[:, None] * axis
    width = np.linalg.norm(c2 - c1, axis=1)
    ok = (hit & (width <= gripper.max_width) & (width >= max(gripper.min_width, 1e-4))
          & (np.abs(axis[:, 2]) <= sin_tilt)
          & (np.einsum('ij,ij->i', axis, np.nan_to_num(n2)) > np.cos(half_angle)))
    keep = np.flatnonzero(ok)[:count]
    axis = axis[keep]
    approach = _DOWN - (axis @ _DOWN)[:, None] * axis
    frames = frames_from_axis_approach(axis, approach)
    return JawGrasps(0.5 * (c1[keep] + c2[keep]), frames, width[keep])


def _empty_grasps() -> JawGrasps:
    return JawGrasps(np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros(0))


def pad_offsets(gripper: ParallelJawGripper) -> NDArray[np.float64]:
    """(k, 3) ray offsets on the finger pad disc in the grasp frame's y-z plane."""
    rim = gripper.num_pad_rays - 1
    angle = np.linspace(0.0, 2.0 * np.pi, rim, endpoint=False)
    ring = gripper.finger_radius * np.column_stack(
        [np.zeros(rim), np.cos(angle), np.sin(angle)])
    return np.vstack([np.zeros((1, 3)), ring])


def close_jaws(body: Body, centres: NDArray, frames: NDArray,
               gripper: ParallelJawGripper) -> tuple[NDArray, ...]:
    """Close both pads along the jaw axis from the full opening onto the body.

    Each pad is a disc of ``finger_radius`` sampled by ``num_pad_rays`` rays along the
    axis; it stops at the first surface point any ray meets (this sets the width; on
    convex bodies the axis's hit when it hits). The contact is where the axis meets the
    surface, or, if the axis misses, the centroid of the pad's contact patch. A pad
    ray that starts inside the body means a finger lands on the object (it is wider
    than the opening there): no grasp. Pads starting outside the convex hull cast only
    their axis (see :func:`_close_pad_fast`).

    Parameters
    ----------
    centres : (n, 3) float64; frames : (n, 3, 3) float64

    Returns
    -------
    p1, n1, p2, n2 : (n, 3) float64
        Contacts and outward normals (finger 1 moves along +x).
    width : (n,) float64
    ok : (n,) bool
    """
    offsets = np.matmul(pad_offsets(gripper), np.transpose(frames, (0, 2, 1)))
    axis = frames[:, :, 0]
    half = 0.5 * gripper.max_width
    # Both fingers in one pass: rows [0, n) close along +axis, rows [n, 2n) along -axis.
    n = len(centres)
    signed = np.concatenate([axis, -axis])
    start = np.concatenate([centres, centres])[:, None, :] - half * signed[:, None, :] \
        + np.concatenate([offsets, offsets])
    point, normal, travel, good = _close_pad_fast(body, start, signed, 1.0, gripper)
    p1, n1, ta, ok1 = point[:n], normal[:n], travel[:n], good[:n]
    p2, n2, tb, ok2 = point[n:], normal[n:], travel[n:], good[n:]
    width = gripper.max_width - ta - tb
    ok = ok1 & ok2 & (width >= gripper.min_width)
    return p1, n1, p2, n2, width, ok


def _close_pad(body, start, axis, sign, gripper):
    """One pad closing along ``sign * axis``: contact, normal, travel, ok (all rays)."""
    n, k = start.shape[:2]
    dirs = np.broadcast_to(sign * axis[:, None, :], start.shape)
    t, normals, hit = cast_rays(body, start.reshape(-1, 3), dirs.reshape(-1, 3))
    t, normals, hit = t.reshape(n, k), normals.reshape(n, k, 3), hit.reshape(n, k)
    tt = np.where(hit, t, np.inf)
    t_star = tt.min(axis=1)
    ok = hit.any(axis=1) & ~np.any(hit & (t < 0.0), axis=1)
    # Line-of-action contact as in Dex-Net 2.0: where the jaw axis (the pad's centre
    # ray) meets the surface. When the axis misses but the pad overlaps the object (an
    # edge), the soft pad's patch -- rays within pad_compliance of the first touch --
    # gives the contact (centroid) and normal (mean).
    patch = tt <= (t_star + gripper.pad_compliance)[:, None]
    weight = patch / np.maximum(patch.sum(axis=1, keepdims=True), 1)
    hits = start + (sign * np.where(hit, t, 0.0))[..., None] * axis[:, None, :]
    point = np.einsum('nk,nki->ni', weight, hits)
    normal = np.einsum('nk,nki->ni', weight, np.nan_to_num(normals))
    centre_hit = hit[:, 0]
    point[centre_hit] = hits[centre_hit, 0]
    normal[centre_hit] = normals[centre_hit, 0]
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
    return point, normal, np.where(ok, t_star, 0.0), ok


def _close_pad_fast(body, start, axis, sign, gripper):
    """:func:`_close_pad` casting only the axis where it can.

    A pad start outside the convex hull is outside the body, so for pads whose starts
    are all outside the hull only the axis is cast, and the pad rays only where the
    axis misses (the travel, i.e. the width, is then the axis's). For convex bodies a
    start inside the hull is inside the body: no grasp; for non-convex bodies such
    pads get the full cast. Exact for both.
    """
    n, k = start.shape[:2]
    planes = body.planes
    in_hull = np.all(start.reshape(-1, 3) @ planes[:, :3].T < planes[:, 3], axis=1)
    in_hull = in_hull.reshape(n, k).any(axis=1)
    t, normal, hit = cast_rays(body, start[:, 0], sign * axis)
    point = start[:, 0] + (sign * np.where(hit, t, 0.0))[:, None] * axis
    ok = hit & ~in_hull
    travel = np.where(ok, t, 0.0)
    redo = ~in_hull & ~hit if body.convex else in_hull | ~hit
    if redo.any():
        p, nm, tr, good = _close_pad(body, start[redo], axis[redo], sign, gripper)
        point[redo], normal[redo], travel[redo], ok[redo] = p, nm, tr, good
    return point, normal, travel, ok


def gripper_boxes(gripper: ParallelJawGripper, widths: NDArray
                  ) -> tuple[NDArray, NDArray]:
    """Finger and palm boxes in the grasp frame at the pre-grasp opening.

    The fingers descend fully open (``max_width``), the opening :func:`close_jaws`
    closes from, so collision and closing share one model of the approach.

    Returns
    -------
    offsets : (n, 3, 3) float64
        Centres of [finger -x, finger +x, palm].
    halfs : (3, 3) float64
    """
    g = gripper
    opening = np.full(len(widths), g.max_width)
    fz = g.finger_radius - 0.5 * g.finger_length
    pz = g.finger_radius - g.finger_length - 0.5 * g.palm_size[2]
    fx = 0.5 * opening + 0.5 * g.finger_thickness
    offsets = np.zeros((len(widths), 3, 3))
    offsets[:, 0] = np.column_stack([-fx, np.zeros_like(fx), np.full_like(fx, fz)])
    offsets[:, 1] = np.column_stack([fx, np.zeros_like(fx), np.full_like(fx, fz)])
    offsets[:, 2, 2] = pz
    halfs = 0.5 * np.array([[g.finger_thickness, 2 * g.finger_radius, g.finger_length],
                            [g.finger_thickness, 2 * g.finger_radius, g.finger_length],
                            list(g.palm_size)])
    return offsets, halfs


def jaw_collisions(grasps: JawGrasps, gripper: ParallelJawGripper, obstacles: Obstacles,
                   exact: bool = True) -> NDArray[np.bool_]:
    """(n,) bool: fingers or palm of the nominal grasp hit an object, wall or floor."""
    if len(grasps) == 0:
        return np.zeros(0, dtype=bool)
    offsets, halfs = gripper_boxes(gripper, grasps.widths)
    boxes = world_boxes(grasps.centres, grasps.frames, offsets, halfs)
    hit = boxes_collide(*boxes, obstacles.all_bodies() + obstacles.walls,
                        obstacles.points, floor=True, exact=exact)
    return hit.reshape(len(grasps), -1).any(axis=1)


def robust_jaw_quality(body: Body, grasps: JawGrasps, gripper: ParallelJawGripper,
                       mu: float, uncertainty: Uncertainty, num_samples: int,
                       rng: np.random.Generator, obstacles: Obstacles | None = None,
                       active: NDArray | None = None, used: int | None = None,
                       noise: NDArray | None = None, start: int = 0
                       ) -> NDArray[np.float64]:
    """Probability of a collision-free force-closure grasp under perturbation.

    Per sample: the gripper pose is perturbed (grasp noise), the object pose is
    perturbed about its centre of mass (object noise, applied to the grasp as the
    inverse relative motion), friction ~ N(mu, sd) clipped at 0 [Dex-Net 2.0 Sec. III];
    the jaws close on the body and the soft-finger force-closure test decides.
    With ``obstacles``, the sample also fails when the perturbed gripper hits another
    object or unsegmented points (relative pose, the scene's pose error is shared) or a
    wall (grasp noise only; the bin is calibrated). The floor is not tested under
    perturbation: descending grasps are guarded moves that stop on contact.

    ``active`` (n,) bool evaluates only those grasps (the others get 0) and
    ``start``, ``used`` only each grasp's samples start <= j < used (the mean is over
    those), while the noise of all
    ``n * num_samples`` samples is always drawn: a grasp's samples depend only on its
    index and the generator's state, so a screening pass with few samples and a refining
    pass with all of them (same seed) see the same perturbations. ``noise``, a
    (n * num_samples, 13) standard-normal table, replaces the draw (only the rows used
    are read and scaled, see :func:`pose_noise_from_normals`).

    Returns
    -------
    (n,) float64 in [0, 1]
    """
    n, s = len(grasps), num_samples
    if n == 0:
        return np.zeros(0)
    if noise is None:
        noise = standard_normals(rng, n * s, POSE_NOISE_COLUMNS)
    keep = sample_mask(n, s, active, used, start)
    centres = np.repeat(grasps.centres, s, axis=0)[keep]
    frames = np.repeat(grasps.frames, s, axis=0)[keep]
    g_trans, g_rot, obj_rot, obj_t, mus = pose_noise_from_normals(noise[keep], uncertainty)
    g_rot, obj_rot = rotations_from_vectors(g_rot), rotations_from_vectors(obj_rot)
    mus = np.maximum(mu + mus, 0.0)
    g_centres = centres + g_trans
    g_frames = g_rot @ frames
    com = body.center_of_mass
    rel_centres = np.matmul((g_centres - com - obj_t)[:, None, :], obj_rot)[:, 0] + com
    rel_frames = np.transpose(obj_rot, (0, 2, 1)) @ g_frames
    p1, n1, p2, n2, _, ok = close_jaws(body, rel_centres, rel_frames, gripper)
    torsion = gripper.torsional_friction * gripper.finger_radius
    success = ok & force_closure_soft_pairs(p1, n1, p2, n2, mus, torsion)
    if obstacles is not None:
        success &= ~_perturbed_collisions(gripper, rel_centres, rel_frames, g_centres,
                                          g_frames, obstacles, success)
    out = np.zeros(n * s)
    out[keep] = success
    return out.reshape(n, s)[:, start:used or s].mean(axis=1)


def sample_mask(n: int, s: int, active: NDArray | None, used: int | None,
                start: int = 0) -> NDArray[np.bool_]:
    """(n * s,) bool: samples start <= j < used of active grasps (grasp-major rows)."""
    act = np.ones(n, bool) if active is None else np.asarray(active, dtype=bool)
    j = np.arange(n * s) % s
    return np.repeat(act, s) & (j < (used or s)) & (j >= start)


#: Columns of the standard-normal table behind one pose-noise sample.
POSE_NOISE_COLUMNS = 13


def pose_noise_from_normals(z: NDArray, u: Uncertainty) -> tuple[NDArray, ...]:
    """Scale a (count, 13) standard-normal table into the noise of
    :func:`robust_jaw_quality`: grasp translation (count, 3), grasp rotation vector
    (count, 3), object rotation vector (count, 3), object translation (count, 3),
    friction offset (count,). Rotations stay axis-angle vectors so callers convert only
    the samples they use."""
    return (z[:, 0:3] * u.grasp_translation, z[:, 3:6] * u.grasp_rotation,
            z[:, 6:9] * u.object_rotation, z[:, 9:12] * u.object_translation,
            z[:, 12] * u.friction_sd)


def standard_normals(rng: np.random.Generator, count: int, columns: int
                     ) -> NDArray[np.float64]:
    """(count, columns) standard normals; one float32 draw is several times faster than
    float64 draws, and float32 resolution is far below every standard deviation used."""
    return rng.standard_normal((count, columns), dtype=np.float32).astype(np.float64)


def _perturbed_collisions(gripper, rel_centres, rel_frames, g_centres, g_frames,
                          obstacles, todo):
    hit = np.zeros(len(rel_centres), dtype=bool)
    idx = np.flatnonzero(todo)
    if len(idx) == 0:
        return hit
    offsets, halfs = gripper_boxes(gripper, np.zeros(len(idx)))
    parts = len(halfs)
    rel = world_boxes(rel_centres[idx], rel_frames[idx], offsets, halfs)
    res = boxes_collide(*rel, obstacles.all_bodies(), obstacles.points)
    wall = world_boxes(g_centres[idx], g_frames[idx], offsets, halfs)
    res |= boxes_collide(*wall, obstacles.walls)
    hit[idx] = res.reshape(-1, parts).any(axis=1)
    return hit
