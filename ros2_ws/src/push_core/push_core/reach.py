"""Where the driver lets a grasp's approach run: one rule for grasp quality and the arm.

The real driver (``yumi_motion.grasp_motion.grasp_points``) moves the fingertip to a
pre-grasp point on the approach line, ``approach_height`` above the bin floor, then
along the line to the grasp; the grasp point and the pre-grasp point must lie over the
workspace's footprint (the bin interior less the tool's half width). A cup tilted
towards a wall near it has its pre-grasp point beyond the wall: the driver refuses it
(nearly every refusal of 200 random cups planned at 20 deg,
docs/results/tilt_cone/reach.json). Grasp quality's observed model gives such grasps no
quality (:func:`within_reach`), so the cycle does not pick a grasp the driver refuses by
this rule (the IK's own refusals, rare, remain).

The fingertip is the IK's tool point: a suction grasp's contact; a jaw grasp's centre
moved half a finger length along the approach, never below ``min_push_height`` (there
the approach stops short, as the simulated gripper's guarded approach stops on the
floor). Defaults are the driver's (``yumi_driver_sim/config/cell.yaml``,
``yumi_motion.cell_layout.CellLayout``, which takes them from here).
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: The driver's workspace (bin frame, m): the bin interior (0.40 x 0.30) less the
#: tool's half width (1 cm), up to 0.25 m.
WORKSPACE_MIN = (-0.19, -0.14, 0.0)
WORKSPACE_MAX = (0.19, 0.14, 0.25)
#: Height above the bin floor of the approach and retract points, m.
APPROACH_HEIGHT = 0.15
#: Lowest fingertip height above the bin floor, m.
MIN_PUSH_HEIGHT = 0.005
#: The pre-grasp point is at least this far above the fingertip at the grasp, m.
MIN_APPROACH_RISE = 0.02


@dataclass(frozen=True)
class GraspReach:
    """The driver's limits on a grasp's fingertip points (bin frame, m)."""

    workspace_min: tuple = WORKSPACE_MIN
    workspace_max: tuple = WORKSPACE_MAX
    approach_height: float = APPROACH_HEIGHT
    min_push_height: float = MIN_PUSH_HEIGHT


def check_box(lo: ArrayLike, hi: ArrayLike, lo_name: str, hi_name: str) -> tuple:
    """(lo, hi) as tuples of floats: 3 finite floats each, lo < hi on every axis (a NaN
    compares false both ways: refused); else ValueError naming both."""
    lo_a, hi_a = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    if lo_a.shape != (3,) or hi_a.shape != (3,) or not (
            np.all(np.isfinite(lo_a)) and np.all(np.isfinite(hi_a)) and np.all(lo_a < hi_a)):
        raise ValueError(f'expected {lo_name} < {hi_name} (3 finite floats each), got {lo} '
                         f'and {hi}')
    return tuple(lo_a.tolist()), tuple(hi_a.tolist())


def check_reach(reach: GraspReach) -> GraspReach:
    """``reach`` with tuples of floats, or ValueError naming the bad field."""
    lo, hi = check_box(reach.workspace_min, reach.workspace_max, 'workspace_min',
                       'workspace_max')
    if not 0.0 <= reach.min_push_height < reach.approach_height:
        raise ValueError(f'expected 0 <= min_push_height < approach_height, got '
                         f'{reach.min_push_height} and {reach.approach_height}')
    return GraspReach(lo, hi, float(reach.approach_height), float(reach.min_push_height))


def fingertips(kind: str, positions: ArrayLike, approaches: ArrayLike,
               finger_length: float, min_push_height: float = MIN_PUSH_HEIGHT
               ) -> NDArray[np.float64]:
    """(n, 3) fingertip (tool point) at grasps ``positions`` (n, 3) approached along
    ``approaches`` (n, 3, unit, pointing down)."""
    pos = np.atleast_2d(np.asarray(positions, dtype=np.float64))
    app = np.atleast_2d(np.asarray(approaches, dtype=np.float64))
    tcp = pos + (0.5 * finger_length if kind == 'parallel_jaw' else 0.0) * app
    low = tcp[:, 2] < min_push_height
    if low.any():
        tcp[low] -= app[low] * ((min_push_height - tcp[low, 2]) / -app[low, 2])[:, None]
    return tcp


def pre_grasp_points(tcp: ArrayLike, approaches: ArrayLike,
                     approach_height: float = APPROACH_HEIGHT) -> NDArray[np.float64]:
    """(n, 3) pre-grasp points: back along each approach from the fingertip ``tcp``
    (n, 3) to ``approach_height``, or :data:`MIN_APPROACH_RISE` above the fingertip if
    that is higher."""
    tcp = np.atleast_2d(np.asarray(tcp, dtype=np.float64))
    app = np.atleast_2d(np.asarray(approaches, dtype=np.float64))
    height = np.maximum(approach_height, tcp[:, 2] + MIN_APPROACH_RISE)
    return tcp - app * ((height - tcp[:, 2]) / -app[:, 2])[:, None]


def within_reach(kind: str, positions: ArrayLike, frames: ArrayLike, finger_length: float,
                 reach: GraspReach = GraspReach()) -> NDArray[np.bool_]:
    """(n,) bool: the grasp point not below ``min_push_height``, the fingertip at the
    grasp and at the pre-grasp point over the workspace's footprint, the fingertip not
    above the workspace (grasps ``positions`` (n, 3), frames (n, 3, 3) with z the
    approach): what ``yumi_motion.grasp_motion.grasp_points`` refuses otherwise."""
    positions = np.atleast_2d(np.asarray(positions, dtype=np.float64))
    frames = np.asarray(frames, dtype=np.float64).reshape(-1, 3, 3)
    approach = frames[:, :, 2] / np.linalg.norm(frames[:, :, 2], axis=1, keepdims=True)
    tcp = fingertips(kind, positions, approach, finger_length, reach.min_push_height)
    pre = pre_grasp_points(tcp, approach, reach.approach_height)
    lo, hi = np.asarray(reach.workspace_min), np.asarray(reach.workspace_max)
    ok = (positions[:, 2] >= reach.min_push_height) & (tcp[:, 2] <= hi[2])
    for point in (tcp, pre):
        ok &= np.all((point[:, :2] >= lo[:2]) & (point[:, :2] <= hi[:2]), axis=1)
    return ok
