"""Per-grasp diagnostics of the points model: what the observed points say at a grasp.

The robust quality of :mod:`grasp_quality.observed` is one number; to see which of the
physical conditions it models (or misses) separates executed successes from failures,
:func:`jaw_features` and :func:`suction_features` report the model's internal
quantities at the nominal grasp (no perturbation). ``push_experiment.grasp_calibration``
logs them per executed grasp (``f_*`` columns) so that each feature's AUC can be read on
the fit split.

Every feature is an (n,) float array over the grasps; NaN where it is undefined.
"""

from grasp_quality.heightmap import HeightMap
from grasp_quality.jaw_hold import line_profile, run_extent
from grasp_quality.observed import Candidates, close_jaws, project_rim, RIM_POINTS
from grasp_quality.suction import seal_strain
import numpy as np
from numpy.typing import NDArray
from push_core.gripper import ParallelJawGripper, SuctionGripper
from scipy import ndimage

#: Gravity, m/s^2.
GRAVITY = 9.81
#: The keys of :func:`jaw_features`, in its order.
JAW_FEATURES = ('tip_height', 'contact_wall', 'profile_tilt', 'com_dz', 'closing_width',
                'seen_width_tip', 'seen_width_centre', 'seen_ratio', 'normal_angle',
                'local_top', 'depth_below_top', 'height_fraction', 'edge_fraction',
                'edge_slope', 'unseen_fraction', 'torque_arm', 'gravity_torque')


def _profile_tilt(surf, seen, tip, pitch, start, step) -> NDArray[np.float64]:
    """(n,) angle (rad) of the observed profile from the vertical where it first
    reaches the finger tip, walking inward from ``start`` (n,) by ``step`` (+-1); 0 where
    the outermost observed point is already above the tip (a silhouette wall)."""
    n, k = surf.shape
    idx = start[:, None] + step * np.arange(k)[None, :]
    valid = (idx >= 0) & (idx < k)
    idx = np.clip(idx, 0, k - 1)
    rows = np.arange(n)[:, None]
    h = np.where(seen[rows, idx] & valid, surf[rows, idx], -np.inf)
    above = h >= tip[:, None]
    j = np.argmax(above, axis=1)
    r = np.arange(n)
    prev = np.where(j > 0, h[r, np.maximum(j - 1, 0)], -np.inf)
    rise = h[r, j] - np.where(np.isfinite(prev), prev, h[r, j])
    angle = np.arctan2(pitch, np.maximum(rise, 1e-9))
    return np.where(above.any(axis=1) & (j > 0), angle, 0.0)


def jaw_features(hm: HeightMap, index: int, grasps: Candidates, gripper: ParallelJawGripper,
                 mass: float, com: NDArray) -> dict[str, NDArray[np.float64]]:
    """Diagnostics of jaw grasps on object ``index`` (see the module docstring).

    Returns
    -------
    dict of (n,) float64
        ``tip_height`` (m, the finger tip above the floor), ``contact_wall`` (m, the
        lower contact column's height above the tip: how much of the pad meets the
        silhouette wall), ``profile_tilt`` (rad, the steeper of the two contacts'
        :func:`_profile_tilt`), ``com_dz`` (m, pad centre above the centre of mass),
        ``closing_width`` (m, where the fingers stop on occupied columns),
        ``seen_width_tip`` / ``seen_width_centre`` (m, extent along the jaw line of
        the object's observed points above the finger tip / the pad centre: the
        points under the fingers at the grasp height), ``seen_ratio`` (seen width at the
        tip over closing width), ``normal_angle`` (rad, the larger angle between a
        contact's edge normal and the closing axis), ``local_top`` (m, highest observed
        point on the jaw line), ``depth_below_top`` (m, local top minus the pad
        centre), ``height_fraction`` (pad centre over local top), ``edge_fraction``
        (the lower of the two outermost observed heights over the local top: 1 for a
        box's vertical sides, small for a rounded top), ``edge_slope`` (the steeper
        mean slope of the observed profile over the 4 mm inside each end),
        ``unseen_fraction`` (the object's cells between the contacts without points:
        shadows the fingers close on), ``torque_arm`` (m, horizontal distance of the
        centre of mass from the jaw axis), ``gravity_torque`` (N m, mass g arm).
    """
    n = len(grasps)
    if n == 0:
        return {k: np.zeros(0) for k in JAW_FEATURES}
    centres = grasps.positions
    axis = grasps.frames[:, :2, 0]
    c = close_jaws(hm, centres, axis, gripper)
    axis3 = np.column_stack([axis, np.zeros(n)])
    cos1 = np.einsum('ij,ij->i', -c.n1, axis3)
    cos2 = np.einsum('ij,ij->i', c.n2, axis3)
    angle = np.arccos(np.clip(np.minimum(cos1, cos2), -1.0, 1.0))
    s, surf, occ, lab = line_profile(hm, centres, axis, 0.5 * gripper.max_width)
    mine = lab == index
    seen = mine & np.isfinite(surf)
    z = centres[:, 2]
    tip = z - gripper.finger_radius
    h = np.where(seen, surf, -np.inf)
    w_tip = run_extent(h >= tip[:, None], hm.pitch)
    w_mid = run_extent(h >= z[:, None], hm.pitch)
    top = np.where(seen.any(axis=1), h.max(axis=1), np.nan)
    k = surf.shape[1]
    first = np.argmax(seen, axis=1)
    last = k - 1 - np.argmax(seen[:, ::-1], axis=1)
    rows = np.arange(n)
    e1, e2 = surf[rows, first], surf[rows, last]
    inner = max(1, int(round(0.004 / hm.pitch)))
    i1 = np.minimum(first + inner, k - 1)
    i2 = np.maximum(last - inner, 0)
    h1 = np.where(seen[rows, i1], surf[rows, i1], top)
    h2 = np.where(seen[rows, i2], surf[rows, i2], top)
    slope = np.maximum(h1 - e1, h2 - e2) / (inner * hm.pitch)
    s1 = np.einsum('ij,ij->i', (c.p1 - centres)[:, :2], axis)
    s2 = np.einsum('ij,ij->i', (c.p2 - centres)[:, :2], axis)
    inside = (s[None, :] >= s1[:, None]) & (s[None, :] <= s2[:, None])
    unseen = (inside & mine & ~np.isfinite(surf)).sum(axis=1) / np.maximum(
        (inside & mine).sum(axis=1), 1)
    d = com[None, :2] - centres[:, :2]
    arm = np.abs(d[:, 0] * axis[:, 1] - d[:, 1] * axis[:, 0])
    occ_flat = hm.occupied.reshape(-1)
    h_c1 = occ_flat[hm.cells(c.p1[:, :2] + 0.5 * hm.pitch * axis)[0]]
    h_c2 = occ_flat[hm.cells(c.p2[:, :2] - 0.5 * hm.pitch * axis)[0]]
    wall = np.minimum(h_c1, h_c2) - tip
    tilt = np.maximum(_profile_tilt(surf, seen, tip, hm.pitch, first, 1),
                      _profile_tilt(surf, seen, tip, hm.pitch, last, -1))
    return {'tip_height': tip, 'contact_wall': wall, 'profile_tilt': tilt,
            'com_dz': z - com[2],
            'closing_width': c.width, 'seen_width_tip': w_tip, 'seen_width_centre': w_mid,
            'seen_ratio': w_tip / np.maximum(c.width, 1e-9), 'normal_angle': angle,
            'local_top': top, 'depth_below_top': top - z,
            'height_fraction': z / np.maximum(top, 1e-9),
            'edge_fraction': np.minimum(e1, e2) / np.maximum(top, 1e-9),
            'edge_slope': slope, 'unseen_fraction': unseen, 'torque_arm': arm,
            'gravity_torque': mass * GRAVITY * arm}


def quadric_ring_flatness(points: NDArray, contacts: NDArray, frames: NDArray,
                          radius: float, support: float, min_points: int = 12
                          ) -> tuple[NDArray, NDArray]:
    """Flatness of the cup's ring on a quadric fitted to the raw observed points.

    Per grasp the points within ``support`` (horizontal, m) of the contact are fitted
    with z = a x^2 + b xy + c y^2 + d x + e y + f (least squares); the ring of
    :data:`~grasp_quality.observed.RIM_POINTS` points of ``radius`` about the contact in
    the cup's plane is dropped onto it, and the largest deviation of those points from
    their own least-squares plane is returned (what the simulated cup tests on the
    true surface, ``push_sim.suction_seal.seal_from_ring``), with the rms residual of
    the fit. NaN where fewer than ``min_points`` points lie in the support.

    Returns
    -------
    flatness, roughness : (n,) float64, m
    """
    from scipy.spatial import cKDTree
    n = len(contacts)
    flat, rough = np.full(n, np.nan), np.full(n, np.nan)
    if n == 0 or len(points) < min_points:
        return flat, rough
    tree = cKDTree(points[:, :2])
    a = np.linspace(0.0, 2 * np.pi, RIM_POINTS, endpoint=False)
    for i, near in enumerate(tree.query_ball_point(contacts[:, :2], support)):
        if len(near) < min_points:
            continue
        p = points[near] - contacts[i]
        x, y = p[:, 0], p[:, 1]
        design = np.column_stack([x * x, x * y, y * y, x, y, np.ones_like(x)])
        coef, *_ = np.linalg.lstsq(design, p[:, 2], rcond=None)
        rough[i] = float(np.sqrt(np.mean((design @ coef - p[:, 2]) ** 2)))
        ring = radius * (np.outer(np.cos(a), frames[i][:, 0]) + np.outer(np.sin(a),
                                                                         frames[i][:, 1]))
        rx, ry = ring[:, 0], ring[:, 1]
        rz = np.column_stack([rx * rx, rx * ry, ry * ry, rx, ry, np.ones_like(rx)]) @ coef
        q = np.column_stack([rx, ry, rz])
        q -= q.mean(axis=0)
        _, _, vt = np.linalg.svd(q)
        flat[i] = float(np.abs(q @ vt[2]).max())
    return flat, rough


def suction_features(hm: HeightMap, index: int, points: NDArray, grasps: Candidates,
                     gripper: SuctionGripper, mass: float, com: NDArray
                     ) -> dict[str, NDArray[np.float64]]:
    """Diagnostics of suction grasps on object ``index`` whose observed points are
    ``points`` (k, 3).

    Returns
    -------
    dict of (n,) float64
        ``rim_strain`` (the spring model's strain on the projected rim, what
        :func:`~grasp_quality.observed.seal` tests), ``rim_residual`` (m, the 16 rim
        points' largest deviation from their plane on the cell-mean surface, also
        tested there),
        ``rim_coverage`` (fraction of rim points on the object's observed cells),
        ``quadric_flatness`` / ``roughness`` (m, :func:`quadric_ring_flatness` with a
        1.5 cup-radius support), ``tilt`` (rad, approach from -z), ``edge_distance``
        (m, contact to the nearest cell that is not the object's observed surface,
        minus the cup radius), ``com_arm`` (m, horizontal distance of the centre of mass
        from the contact), ``gravity_torque`` (N m) and ``torque_ratio`` (over the
        cup's bending limit pi r kappa), ``mass`` (kg).
    """
    n = len(grasps)
    names = ('rim_strain', 'rim_residual', 'rim_coverage', 'quadric_flatness', 'roughness', 'tilt',
             'edge_distance', 'com_arm', 'gravity_torque', 'torque_ratio', 'mass')
    if n == 0:
        return {k: np.zeros(0) for k in names}
    hits, lab, valid = project_rim(hm, grasps.positions, grasps.frames, gripper)
    ring = hits[:, 1:]
    covered = (valid & (lab == index))[:, 1:].mean(axis=1)
    step = RIM_POINTS // gripper.num_perimeter
    strain = seal_strain(hits[:, 0], hits[:, 1::step], grasps.frames[:, :, 2], gripper)
    centred = ring - ring.mean(axis=1, keepdims=True)
    _, vecs = np.linalg.eigh(np.einsum('nki,nkj->nij', centred, centred))
    residual = np.abs(np.einsum('nki,ni->nk', centred, vecs[:, :, 0])).max(axis=1)
    flat, rough = quadric_ring_flatness(points, grasps.positions, grasps.frames,
                                        gripper.cup_radius, 1.5 * gripper.cup_radius)
    good = (hm.label == index) & hm.observed
    dist = ndimage.distance_transform_edt(good) * hm.pitch
    edge = dist.reshape(-1)[hm.cells(grasps.positions[:, :2])[0]] - gripper.cup_radius
    tilt = np.arccos(np.clip(-grasps.frames[:, 2, 2], -1.0, 1.0))
    arm = np.linalg.norm(com[None, :2] - grasps.positions[:, :2], axis=1)
    torque = mass * GRAVITY * arm
    return {'rim_strain': strain, 'rim_residual': residual, 'rim_coverage': covered,
            'quadric_flatness': flat, 'roughness': rough, 'tilt': tilt,
            'edge_distance': edge, 'com_arm': arm, 'gravity_torque': torque,
            'torque_ratio': torque / (np.pi * gripper.cup_radius * gripper.elastic_limit),
            'mass': np.full(n, float(mass))}
