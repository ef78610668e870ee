"""Suction grasps: sampling, the Dex-Net 3.0 seal and wrench resistance, robust quality.

Mahler et al., Dex-Net 3.0 (ICRA 2018). A grasp is a contact point and an approach
(the cup axis, pointing into the object; contact frame z). Sec. IV-B, seal: the cup is
a quasi-static spring system: ``num_perimeter`` perimeter vertices on a ring of radius
r, joined by perimeter springs (neighbours), flexion springs (second neighbours) and
cone springs (to the apex at height h on the axis). The ring is projected onto the
surface along the approach; the grasp seals iff every projection meets the object (no
hole) and no spring's length changes by more than ``max_strain`` (about 10 %).
Sec. IV-C, wrench resistance: the contact wrench (f, tau) in the contact frame must
satisfy, with normal force f_N = f_z + V (V the vacuum force),
``f_N >= 0``, ``sqrt(3)|f_x|, sqrt(3)|f_y| <= mu f_N`` (friction),
``sqrt(3)|tau_z| <= r gamma f_N`` (torsional friction) and
``sqrt(2)|tau_x|, sqrt(2)|tau_y| <= pi r kappa`` (elastic limits), and balance the
object's gravity wrench about its centre of mass; with one contact that wrench is
unique, so the test is closed-form (the sqrt(3), sqrt(2) factors of the linearised
limit surface follow the paper as recalled, not re-checked against its text; V, gamma
and kappa are this package's values, see grippers.py). Sec. IV-D: robust quality is
the mean of seal and wrench resistance over perturbed contact, approach, object pose,
centre of mass and friction. Everything is vectorised over grasps x samples.
"""

from dataclasses import dataclass
import functools

from grasp_quality.collision import boxes_collide, Obstacles, world_boxes
from grasp_quality.geometry import (any_perpendicular, Body, cast_rays, cross,
                                    rotations_from_vectors, sample_surface)
from grasp_quality.grippers import Uncertainty
from grasp_quality.parallel_jaw import (POSE_NOISE_COLUMNS, pose_noise_from_normals,
                                        sample_mask, standard_normals)
import numpy as np
from numpy.typing import NDArray
from push_core.gripper import SuctionGripper

GRAVITY = 9.81
_START = 0.03  # rays start this far behind the contact along -approach, metres


@dataclass(frozen=True)
class SuctionGrasps:
    """Suction grasps on one object, bin frame.

    Attributes
    ----------
    points : (n, 3) float64
        Contact points, metres.
    frames : (n, 3, 3) float64
        Columns x, y, z = approach (into the object).
    """

    points: NDArray[np.float64]
    frames: NDArray[np.float64]

    def __len__(self):
        return len(self.points)


def _frames_from_approach(approach: NDArray) -> NDArray:
    z = approach / np.linalg.norm(approach, axis=1, keepdims=True)
    x = any_perpendicular(z)
    return np.stack([x, cross(z, x), z], axis=2)


def sample_suction_grasps(body: Body, gripper: SuctionGripper, count: int,
                          rng: np.random.Generator) -> SuctionGrasps:
    """Surface points reachable from above, approach along the inward normal.

    Meshes: area-uniform on faces whose outward normal is within
    ``max_approach_angle`` of +z. Observed clusters: cloud points whose estimated
    normal is (the camera sees them, so they face up).
    """
    cos_max = np.cos(gripper.max_approach_angle)
    if body.surface is None:
        mask = body.face_normals[:, 2] >= cos_max
        points, normals = sample_surface(body, count, rng, mask)
    else:
        good = np.flatnonzero(body.surface.normals[:, 2] >= cos_max)
        if len(good) == 0:
            return SuctionGrasps(np.zeros((0, 3)), np.zeros((0, 3, 3)))
        pick = rng.choice(good, size=count, replace=len(good) < count)
        points, normals = body.surface.points[pick], body.surface.normals[pick]
    if len(points) == 0:
        return SuctionGrasps(np.zeros((0, 3)), np.zeros((0, 3, 3)))
    return SuctionGrasps(points, _frames_from_approach(-normals))


def _cast(body: Body, origins, directions):
    if body.surface is not None:
        return body.surface.cast(origins, directions)
    return cast_rays(body, origins, directions)


def project_cup(body: Body, points: NDArray, frames: NDArray, gripper: SuctionGripper
                ) -> tuple[NDArray, NDArray, NDArray]:
    """Project the cup centre and perimeter onto the surface along the approach.

    Returns
    -------
    centre : (n, 3) float64
        Contact point on the surface.
    ring : (n, p, 3) float64
        Projected perimeter vertices.
    ok : (n,) bool
        Every ray met the object (no hole) and none started inside it.
    """
    n, p = len(points), gripper.num_perimeter
    angle = np.linspace(0.0, 2.0 * np.pi, p, endpoint=False)
    local = gripper.cup_radius * np.column_stack([np.cos(angle), np.sin(angle), np.zeros(p)])
    offsets = np.vstack([np.zeros((1, 3)), local])
    approach = frames[:, :, 2]
    starts = (points[:, None, :] - _START * approach[:, None, :]
              + np.matmul(offsets, np.transpose(frames, (0, 2, 1))))
    dirs = np.broadcast_to(approach[:, None, :], starts.shape)
    t, _, hit = _cast(body, starts.reshape(-1, 3), dirs.reshape(-1, 3))
    t, hit = t.reshape(n, p + 1), hit.reshape(n, p + 1)
    ok = np.all(hit & (t >= 0.0), axis=1)
    hits = starts + np.where(hit, t, 0.0)[..., None] * dirs
    return hits[:, 0], hits[:, 1:], ok


def seal_strain(centre: NDArray, ring: NDArray, approach: NDArray,
                gripper: SuctionGripper) -> NDArray[np.float64]:
    """Largest relative spring deformation of each projected cup [Dex-Net 3.0 Sec. IV-B].

    Parameters
    ----------
    centre : (n, 3); ring : (n, p, 3); approach : (n, 3) float64

    Returns
    -------
    (n,) float64
        max over perimeter, flexion and cone springs of |l - l0| / l0.
    """
    r, h, p = gripper.cup_radius, gripper.cone_height, gripper.num_perimeter
    apex = centre - h * approach
    perimeter = np.linalg.norm(ring - np.roll(ring, -1, axis=1), axis=2)
    flexion = np.linalg.norm(ring - np.roll(ring, -2, axis=1), axis=2)
    cone = np.linalg.norm(ring - apex[:, None, :], axis=2)
    rest = (2.0 * r * np.sin(np.pi / p), 2.0 * r * np.sin(2.0 * np.pi / p), np.hypot(r, h))
    lengths = (perimeter, flexion, cone)
    strains = [np.abs(length - l0) / l0 for length, l0 in zip(lengths, rest)]
    return np.max(np.concatenate(strains, axis=1), axis=1)


def resists_gravity(contacts: NDArray, frames: NDArray, com: NDArray, mass: float,
                    mu: NDArray, gripper: SuctionGripper,
                    gravity_dir: NDArray | None = None) -> NDArray[np.bool_]:
    """Dex-Net 3.0 Sec. IV-C wrench resistance of the gravity wrench, vectorised.

    Parameters
    ----------
    contacts : (n, 3) float64, metres
    frames : (n, 3, 3) float64
        Contact frames (z = approach).
    com : (n, 3) or (3,) float64, metres
    mass : float, kg
    mu : (n,) or scalar float64
    gravity_dir : (n, 3) or (3,) float64 or None
        Unit direction of gravity in the same frame (default -z).

    Returns
    -------
    (n,) bool
    """
    g = np.array([0.0, 0.0, -1.0]) if gravity_dir is None else gravity_dir
    weight = mass * GRAVITY * np.broadcast_to(g, contacts.shape)
    moment = cross(com - contacts, weight)
    # The contact must supply the opposite of the gravity wrench, in the contact frame.
    f = -np.matmul(weight[:, None, :], frames)[:, 0]
    tau = -np.matmul(moment[:, None, :], frames)[:, 0]
    r = gripper.cup_radius
    f_n = f[:, 2] + gripper.vacuum_force
    s3, s2 = np.sqrt(3.0), np.sqrt(2.0)
    bend = np.pi * r * gripper.elastic_limit
    return ((f_n >= 0.0)
            & (s3 * np.abs(f[:, 0]) <= mu * f_n) & (s3 * np.abs(f[:, 1]) <= mu * f_n)
            & (s3 * np.abs(tau[:, 2]) <= r * gripper.torsional_friction * f_n)
            & (s2 * np.abs(tau[:, 0]) <= bend) & (s2 * np.abs(tau[:, 1]) <= bend))


def suction_success(body: Body, points: NDArray, frames: NDArray, com: NDArray,
                    mu: NDArray, gripper: SuctionGripper,
                    gravity_dir: NDArray | None = None) -> NDArray[np.bool_]:
    """Seal and wrench resistance of grasps aimed at ``points`` along ``frames``' z."""
    centre, ring, ok = project_cup(body, points, frames, gripper)
    sealed = ok & (seal_strain(centre, ring, frames[:, :, 2], gripper)
                   <= gripper.max_strain)
    return sealed & resists_gravity(centre, frames, com, body.mass, mu, gripper,
                                    gravity_dir)


@functools.lru_cache(maxsize=8)
def cup_boxes(gripper: SuctionGripper) -> tuple[NDArray, NDArray]:
    """(2, 3) centres and half extents of [cup, shaft] in the contact frame."""
    lc = gripper.cup_length
    offsets = np.array([[0.0, 0.0, -0.5 * lc - 1e-3],
                        [0.0, 0.0, -lc - 0.5 * gripper.shaft_size[2]]])
    halfs = 0.5 * np.array([[2 * gripper.cup_radius, 2 * gripper.cup_radius, lc],
                            list(gripper.shaft_size)])
    return offsets, halfs


def suction_collisions(centres: NDArray, frames: NDArray, gripper: SuctionGripper,
                       obstacles: Obstacles, walls: bool = True, floor: bool = True,
                       exact: bool = False) -> NDArray[np.bool_]:
    """(n,) bool: cup or shaft hit another object/points/wall/floor, or the shaft the
    object itself."""
    if len(centres) == 0:
        return np.zeros(0, dtype=bool)
    offsets, halfs = cup_boxes(gripper)
    boxes = world_boxes(centres, frames, offsets, halfs)
    hit = boxes_collide(*boxes, obstacles.others + (obstacles.walls if walls else []),
                        obstacles.points, floor=floor, exact=exact)
    if obstacles.itself is not None:
        shaft = world_boxes(centres, frames, offsets[1:], halfs[1:])
        hit = hit.reshape(-1, 2)
        hit[:, 1] |= boxes_collide(*shaft, [obstacles.itself], exact=exact)
    return hit.reshape(len(centres), -1).any(axis=1)


def robust_suction_quality(body: Body, grasps: SuctionGrasps, gripper: SuctionGripper,
                           mu: float, uncertainty: Uncertainty, num_samples: int,
                           rng: np.random.Generator, obstacles: Obstacles | None = None,
                           active: NDArray | None = None, used: int | None = None,
                           noise: NDArray | None = None, start: int = 0
                           ) -> NDArray[np.float64]:
    """Mean of seal and wrench resistance under perturbation [Dex-Net 3.0 Sec. IV-D].

    The contact target and approach get grasp noise; the object pose (about its centre
    of mass) gets object noise, applied to the grasp and to gravity as the inverse
    relative motion; the centre of mass gets ``com_translation`` noise; friction ~
    N(mu, sd) clipped at 0. The cup is re-projected onto the surface for every sample.
    With ``obstacles`` a sample also fails when the cup or shaft hits something, as
    for the jaws (see :func:`grasp_quality.parallel_jaw.robust_jaw_quality`), and
    ``active``, ``start``, ``used`` and ``noise`` have the same meaning (``noise`` with 16
    columns, see :func:`suction_noise_from_normals`).

    Returns
    -------
    (n,) float64 in [0, 1]
    """
    n, s = len(grasps), num_samples
    if n == 0:
        return np.zeros(0)
    if noise is None:
        noise = standard_normals(rng, n * s, SUCTION_NOISE_COLUMNS)
    keep = sample_mask(n, s, active, used, start)
    (g_trans, g_rot, obj_rot, obj_t, mus), com_noise = suction_noise_from_normals(
        noise[keep], uncertainty)
    g_points = np.repeat(grasps.points, s, axis=0)[keep] + g_trans
    g_frames = rotations_from_vectors(g_rot) @ np.repeat(grasps.frames, s, axis=0)[keep]
    obj_rot = rotations_from_vectors(obj_rot)
    com = body.center_of_mass
    rel_points = np.matmul((g_points - com - obj_t)[:, None, :], obj_rot)[:, 0] + com
    rel_frames = np.transpose(obj_rot, (0, 2, 1)) @ g_frames
    gravity = -obj_rot[:, 2, :]  # R^T (0, 0, -1): minus the third row
    coms = com + com_noise
    mus = np.maximum(mu + mus, 0.0)
    success = suction_success(body, rel_points, rel_frames, coms, mus, gripper, gravity)
    if obstacles is not None:
        idx = np.flatnonzero(success)
        hit = suction_collisions(rel_points[idx], rel_frames[idx], gripper, obstacles,
                                 walls=False, floor=False)
        hit |= suction_collisions(g_points[idx], g_frames[idx], gripper,
                                  Obstacles([], None, obstacles.walls), floor=False)
        success[idx[hit]] = False
    out = np.zeros(n * s)
    out[keep] = success
    return out.reshape(n, s)[:, start:used or s].mean(axis=1)


#: Columns of the standard-normal table behind one suction-noise sample.
SUCTION_NOISE_COLUMNS = POSE_NOISE_COLUMNS + 3


def suction_noise_from_normals(z: NDArray, u: Uncertainty) -> tuple:
    """Pose noise of the first 13 columns (see
    :func:`grasp_quality.parallel_jaw.pose_noise_from_normals`) and (count, 3)
    centre-of-mass offsets from the last 3."""
    return (pose_noise_from_normals(z[:, :POSE_NOISE_COLUMNS], u),
            z[:, POSE_NOISE_COLUMNS:] * u.com_translation)
