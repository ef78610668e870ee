"""The simulated suction cup's seal and its load limit, in the spirit of Dex-Net 3.0.

Mahler et al., Dex-Net 3.0 (ICRA 2018), Sec. IV-B and IV-C, the model that
``grasp_quality.suction`` evaluates on meshes; here it is applied to what the cup meets
in pybullet. The constants (cup radius, spring model's ``max_strain``, vacuum force V,
torsional friction gamma, elastic limit kappa) are those of
``grasp_quality.grippers.SuctionGripper``, so the simulated outcome and the predicted
quality use one cup.

Seal (:func:`seal_from_ring`): the cup perimeter is ray-cast along the approach onto
the world, and the cup seals iff every ray lands on the target object (no hole, no
edge, no other object under the lip), the lip touches the surface (the nearest ring
point within ``lip_gap`` of the lip plane), the ring is flat (its largest deviation
from its least-squares plane within ``flatness``) and the Dex-Net spring model of the
ring (perimeter, flexion and cone springs of ``num_perimeter`` vertices) deforms by
at most ``max_strain``.

Load (:func:`wrench_within_limits`): the wrench the cup applies to the object, in the
contact frame, must satisfy Dex-Net 3.0's linearised limit surface, with the normal
force f_N = f_z + V (the same inequalities as
``grasp_quality.suction.resists_gravity``, which tests only the gravity wrench; here
the wrench is whatever the simulated constraint carries: gravity, inertia and
contacts with the rest of the heap).
"""

from dataclasses import dataclass

from grasp_quality.suction import seal_strain
import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.gripper import SuctionGripper


@dataclass(frozen=True)
class SealParams:
    """Tolerances of the simulated seal test (the rest comes from SuctionGripper).

    Attributes
    ----------
    ring_points : int
        Rays on the cup perimeter; a multiple of ``SuctionGripper.num_perimeter`` (every
        k-th ray is a vertex of the spring model, the others catch holes and edges
        between vertices) [ours: 16].
    flatness : float
        Largest deviation of a ring point from the ring's least-squares plane, m [ours:
        1 mm, about the 10 % strain of the 10.6 mm cone spring of the 15 mm cup].
    lip_gap : float
        The nearest ring point must lie within this of the lip plane (the cup touches
        the surface rather than stopping on something else), m [ours: 2 mm].
    ray_back, ray_reach : float
        Rays start ``ray_back`` behind the lip and end ``ray_reach`` beyond it, m.
    """

    ring_points: int = 16
    flatness: float = 0.001
    lip_gap: float = 0.002
    ray_back: float = 0.01
    ray_reach: float = 0.02

    def __post_init__(self):
        if int(self.ring_points) < 3:
            raise ValueError(f'expected ring_points >= 3, got {self.ring_points}')
        for name in ('flatness', 'lip_gap', 'ray_back', 'ray_reach'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f'expected {name} > 0, got {value}')


@dataclass(frozen=True)
class SealResult:
    """Outcome of :func:`seal_from_ring`; ``reason`` is '' when sealed."""

    sealed: bool
    reason: str
    strain: float = float('nan')
    flatness: float = float('nan')


def ring_rays(centre: ArrayLike, rotation: ArrayLike, gripper: SuctionGripper,
              params: SealParams) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Ray starts and ends of the cup centre and perimeter, world frame.

    Parameters
    ----------
    centre : (3,) float64
        Lip centre, metres.
    rotation : (3, 3) float64
        Cup frame, column z = approach (into the object).

    Returns
    -------
    starts, ends : (1 + ring_points, 3) float64
        Row 0 is the cup axis, rows 1.. the perimeter counter-clockwise about z.
    """
    c = np.asarray(centre, dtype=np.float64)
    rot = np.asarray(rotation, dtype=np.float64)
    k = int(params.ring_points)
    angle = np.linspace(0.0, 2.0 * np.pi, k, endpoint=False)
    local = np.vstack([np.zeros((1, 3)), gripper.cup_radius * np.column_stack(
        [np.cos(angle), np.sin(angle), np.zeros(k)])])
    lip = c + local @ rot.T
    approach = rot[:, 2]
    return lip - params.ray_back * approach, lip + params.ray_reach * approach


def seal_from_ring(hits: ArrayLike, hit_ok: ArrayLike, rotation: ArrayLike,
                   gripper: SuctionGripper, params: SealParams) -> SealResult:
    """Decide the seal from the ray hits of :func:`ring_rays`.

    Parameters
    ----------
    hits : (1 + ring_points, 3) float64
        Where each ray met the surface, world frame.
    hit_ok : (1 + ring_points,) bool
        The ray met the target object (False: nothing, or another body).
    rotation : (3, 3) float64
        Cup frame, column z = approach.

    Returns
    -------
    SealResult
    """
    pts = np.asarray(hits, dtype=np.float64)
    ok = np.asarray(hit_ok, dtype=bool)
    rot = np.asarray(rotation, dtype=np.float64)
    approach = rot[:, 2]
    if not ok.all():
        missing = int((~ok[1:]).sum())
        return SealResult(False, f'{missing} of {len(ok) - 1} perimeter rays miss the '
                          'object (hole, edge or another object under the lip)')
    ring = pts[1:]
    mean = ring.mean(axis=0)
    _, _, vt = np.linalg.svd(ring - mean)
    flat = float(np.max(np.abs((ring - mean) @ vt[2])))
    step = max(1, len(ring) // gripper.num_perimeter)
    vertices = ring[::step][:gripper.num_perimeter]
    if len(vertices) == gripper.num_perimeter:
        strain = float(seal_strain(pts[:1], vertices[None], approach[None], gripper)[0])
    else:
        strain = float('inf')
    if flat > params.flatness:
        return SealResult(False, f'cup ring not flat: {flat * 1000:.2f} mm from its plane '
                          f'(limit {params.flatness * 1000:.2f} mm)', strain, flat)
    if strain > gripper.max_strain:
        return SealResult(False, f'cup springs strained {strain:.3f} (limit '
                          f'{gripper.max_strain:.3f})', strain, flat)
    return SealResult(True, '', strain, flat)


def lip_distance(hits: ArrayLike, lip_centre: ArrayLike, rotation: ArrayLike) -> float:
    """Smallest distance along the approach from the lip plane to a perimeter hit, m.

    Negative when a ring point lies behind the lip (the lip is pressed in)."""
    pts = np.asarray(hits, dtype=np.float64)[1:]
    approach = np.asarray(rotation, dtype=np.float64)[:, 2]
    return float(np.min((pts - np.asarray(lip_centre, dtype=np.float64)) @ approach))


def wrench_within_limits(force: ArrayLike, torque: ArrayLike, gripper: SuctionGripper,
                         mu: float) -> bool:
    """Whether the cup can apply ``force`` and ``torque`` (contact frame) to the object.

    Dex-Net 3.0 Sec. IV-C as in ``grasp_quality.suction.resists_gravity``: with
    f_N = f_z + V, ``f_N >= 0``, ``sqrt(3)|f_x|, sqrt(3)|f_y| <= mu f_N``,
    ``sqrt(3)|tau_z| <= r gamma f_N`` and ``sqrt(2)|tau_x|, sqrt(2)|tau_y| <= pi r kappa``.

    Parameters
    ----------
    force, torque : (3,) float64
        Applied by the cup to the object, N and N m about the contact point, contact
        frame (z = approach, into the object: pulling the object is f_z < 0).
    mu : float
        Friction coefficient of the lip.
    """
    f = np.asarray(force, dtype=np.float64)
    tau = np.asarray(torque, dtype=np.float64)
    r = gripper.cup_radius
    f_n = f[2] + gripper.vacuum_force
    s3, s2 = np.sqrt(3.0), np.sqrt(2.0)
    bend = np.pi * r * gripper.elastic_limit
    return bool(f_n >= 0.0 and s3 * abs(f[0]) <= mu * f_n and s3 * abs(f[1]) <= mu * f_n
                and s3 * abs(tau[2]) <= r * gripper.torsional_friction * f_n
                and s2 * abs(tau[0]) <= bend and s2 * abs(tau[1]) <= bend)
