"""Poses and rigid transforms, one convention for the whole workspace (no rclpy).

- A *pose* is a 7-vector ``[x, y, z, qx, qy, qz, qw]`` (ROS and pybullet quaternion
  order): the pose of frame b in frame a.
- A *transform* ``a_T_b`` is the (4, 4) homogeneous matrix of that pose: it maps points
  of frame b into frame a, ``p_a = a_T_b @ [p_b, 1]``. :func:`matrix_from_pose` turns
  the pose into it, :func:`transform_points` applies it.

The public parameter ``sensor_to_bin`` is such a pose: the sensor frame in the bin
frame, so ``matrix_from_pose(sensor_to_bin)`` is ``bin_T_sensor``; ``base_to_bin`` is
the bin frame in the robot base frame, ``base_T_bin`` (docs/CONVENTIONS.md).
"""

import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.validation import check_vector
from scipy.spatial.transform import Rotation


def check_pose(pose: ArrayLike, name: str = 'pose') -> NDArray[np.float64]:
    """Return ``pose`` as a new (7,) float64 array with a unit quaternion.

    Parameters
    ----------
    pose : (7,) float
        Translation in metres, quaternion (x, y, z, w) of any non-zero norm.
    name : str
        Used in the error message.

    Raises
    ------
    ValueError
        If the shape is not (7,), a value is not finite or the quaternion is zero.
    """
    arr = np.array(pose, dtype=np.float64)  # a copy: the caller's array is never touched
    if arr.shape != (7,):
        raise ValueError(f'expected {name} of shape (7,) [x, y, z, qx, qy, qz, qw], '
                         f'got shape {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'expected finite {name}, got {arr.tolist()}')
    norm = np.linalg.norm(arr[3:])
    if norm < 1e-9:
        raise ValueError(f'expected a non-zero quaternion in {name}, got {arr[3:].tolist()}')
    if abs(norm - 1.0) > 1e-12:
        arr[3:] /= norm
    return arr


def check_point(point: ArrayLike, name: str = 'point') -> NDArray[np.float64]:
    """Return ``point`` as a new finite (3,) float64 array (``check_vector`` of size 3).

    Raises
    ------
    ValueError
        If the shape is not (3,) or a value is not finite.
    """
    return check_vector(point, 3, name)


def check_transform(a_T_b: ArrayLike, name: str = 'transform') -> NDArray[np.float64]:
    """Return a finite (4, 4) rigid transform (rotation orthonormal to 1e-6, det +1).

    Raises
    ------
    ValueError
        Wrong shape, non-finite entries, a rotation that is not proper and orthonormal,
        or a last row other than [0, 0, 0, 1].
    """
    arr = np.array(a_T_b, dtype=np.float64)
    if arr.shape != (4, 4) or not np.all(np.isfinite(arr)):
        raise ValueError(f'expected a finite (4, 4) {name}, got shape {arr.shape}')
    rot = arr[:3, :3]
    if (not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6)
            or np.linalg.det(rot) < 0.0 or not np.allclose(arr[3], [0, 0, 0, 1])):
        raise ValueError(f'expected a rigid transform as {name}, got {arr.tolist()}')
    return arr


def matrix_from_quaternion(q: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrix (3, 3) float64 of a quaternion ``(qx, qy, qz, qw)`` (normalised).

    Raises
    ------
    ValueError
        If the shape is not (4,) or the quaternion is zero or not finite.
    """
    arr = np.asarray(q, dtype=np.float64)
    if arr.shape != (4,):
        raise ValueError(f'expected quaternion of shape (4,), got shape {arr.shape}')
    if not np.all(np.isfinite(arr)) or np.linalg.norm(arr) < 1e-9:
        raise ValueError(f'expected a finite non-zero quaternion, got {arr.tolist()}')
    return Rotation.from_quat(arr).as_matrix()


def matrix_from_pose(pose: ArrayLike) -> NDArray[np.float64]:
    """Return ``a_T_b`` (4, 4) of the pose of frame b in frame a (a 7-vector)."""
    arr = check_pose(pose)
    mat = np.eye(4)
    mat[:3, :3] = Rotation.from_quat(arr[3:]).as_matrix()
    mat[:3, 3] = arr[:3]
    return mat


def pose_from_matrix(a_T_b: ArrayLike) -> NDArray[np.float64]:
    """Return the 7-vector pose of a (4, 4) homogeneous matrix."""
    arr = np.asarray(a_T_b, dtype=np.float64)
    if arr.shape != (4, 4):
        raise ValueError(f'expected a (4, 4) matrix, got shape {arr.shape}')
    quat = Rotation.from_matrix(arr[:3, :3]).as_quat()
    return np.concatenate([arr[:3, 3], quat])


def invert_transform(a_T_b: ArrayLike) -> NDArray[np.float64]:
    """Return ``b_T_a``, the inverse of the rigid transform ``a_T_b`` (4, 4)."""
    arr = np.asarray(a_T_b, dtype=np.float64)
    if arr.shape != (4, 4):
        raise ValueError(f'expected a (4, 4) matrix, got shape {arr.shape}')
    inv = np.eye(4)
    inv[:3, :3] = arr[:3, :3].T
    inv[:3, 3] = -arr[:3, :3].T @ arr[:3, 3]
    return inv


def transform_points(a_T_b: ArrayLike, points_b: ArrayLike) -> NDArray:
    """Map points of frame b into frame a: ``p_a = R p_b + t``.

    Parameters
    ----------
    a_T_b : (4, 4) float
        Rigid transform (see :func:`matrix_from_pose`).
    points_b : (..., 3) float, metres, frame b
        float32 stays float32 (clouds: sub-micrometre error at sensor ranges, half the
        memory traffic); anything else becomes float64.

    Returns
    -------
    points_a : (..., 3), same shape; float32 for float32 input, else float64
    """
    mat = np.asarray(a_T_b, dtype=np.float64)
    if mat.shape != (4, 4):
        raise ValueError(f'expected a_T_b of shape (4, 4), got shape {mat.shape}')
    pts = np.asarray(points_b)
    if pts.ndim < 1 or pts.shape[-1] != 3:
        raise ValueError(f'expected (..., 3) points, got shape {pts.shape}')
    if pts.dtype != np.float32:
        pts = pts.astype(np.float64, copy=False)
        return pts @ mat[:3, :3].T + mat[:3, 3]
    rot = mat[:3, :3].astype(np.float32)
    t = mat[:3, 3].astype(np.float32)
    out = np.empty_like(pts)
    # Column arithmetic rather than a BLAS matmul for large float32 clouds: as fast on
    # one core, and immune to BLAS threads fighting OpenMP threads (e.g. Open3D's).
    for k in range(3):  # three output coordinates, not a loop over points
        col = out[..., k]
        np.multiply(pts[..., 0], rot[k, 0], out=col)
        col += pts[..., 1] * rot[k, 1]
        col += pts[..., 2] * rot[k, 2]
        col += t[k]
    return out
