"""A grasp request, validated before anything moves: the simulated and the real arm alike.

:func:`check_grasp` is what ``push_sim.grasp_execution.execute_grasp`` and
``yumi_motion.grasp_motion.plan_grasp`` call first.
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.gripper import ParallelJawGripper
from scipy.spatial.transform import Rotation

GRASP_KINDS = ('parallel_jaw', 'suction')


@dataclass(frozen=True)
class GraspRequest:
    """A validated grasp (see :func:`check_grasp`): bin frame, rotation columns x = jaw
    axis, z = approach."""

    kind: str
    position: NDArray[np.float64]
    rotation: NDArray[np.float64]
    width: float
    object_id: int | None


def check_grasp(kind: str, position: ArrayLike, orientation: ArrayLike, width: float,
                object_id: int, object_ids, jaw: ParallelJawGripper) -> GraspRequest:
    """Validate a grasp before anything moves.

    Parameters
    ----------
    kind : str
        'parallel_jaw' or 'suction'.
    position : (3,) float
        Jaw centre or suction contact, bin frame, metres.
    orientation : (4,) quaternion x, y, z, w or (3, 3) rotation
        Columns x = jaw axis, z = approach.
    width : float
        Jaw opening at the contacts, metres (ignored for suction).
    object_id : int or None
        The heap's id of the object to pick; None: whatever object the gripper
        closes or seals on (a grasp planned on an observed cloud, whose cluster ids
        are not the simulator's).
    object_ids : collection of int
        Ids of the objects in the heap.

    Raises
    ------
    ValueError
        Naming the problem: unknown kind, non-finite pose, a zero quaternion or
        non-orthonormal rotation, a width outside 0..max_width, an object not in the heap.
    """
    if kind not in GRASP_KINDS:
        raise ValueError(f'expected grasp kind in {GRASP_KINDS}, got {kind!r}')
    pos = np.asarray(position, dtype=np.float64)
    if pos.shape != (3,) or not np.all(np.isfinite(pos)):
        raise ValueError(f'expected a finite (3,) grasp position, got {np.round(pos, 4)}')
    rot = _rotation(orientation)
    if kind == 'parallel_jaw':
        w = float(width)
        if not (np.isfinite(w) and 0.0 <= w <= jaw.max_width):
            raise ValueError(f'expected a jaw width in [0, {jaw.max_width}] m, got {width}')
    else:
        w = 0.0
    if object_id is None:
        return GraspRequest(kind, pos, rot, w, None)
    if isinstance(object_id, bool) or int(object_id) != object_id:
        raise ValueError(f'expected an integer object id, got {object_id!r}')
    if int(object_id) not in set(int(i) for i in object_ids):
        raise ValueError(f'expected an object id of the heap {sorted(object_ids)}, '
                         f'got {object_id}')
    return GraspRequest(kind, pos, rot, w, int(object_id))


def _rotation(orientation: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(orientation, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise ValueError('expected a finite grasp orientation, got NaN/inf')
    if arr.shape == (4,):
        norm = float(np.linalg.norm(arr))
        if norm < 1e-6:
            raise ValueError('expected a unit quaternion (x, y, z, w), got a zero one')
        return Rotation.from_quat(arr / norm).as_matrix()
    if arr.shape == (3, 3):
        if not (np.allclose(arr.T @ arr, np.eye(3), atol=1e-4) and np.linalg.det(arr) > 0):
            raise ValueError('expected a rotation matrix (orthonormal, det 1), got '
                             f'{np.round(arr, 4).tolist()}')
        return arr.copy()
    raise ValueError(f'expected a (4,) quaternion or (3, 3) rotation, got shape {arr.shape}')
