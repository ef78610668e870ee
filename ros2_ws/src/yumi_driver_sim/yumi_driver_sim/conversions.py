"""Message <-> numpy conversions of the driver node (the only module importing messages)."""

from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Point32, Polygon
import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_interfaces.msg import ObjectCluster, SegmentedScene
from sensor_msgs.msg import Image, PointCloud2, PointField
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from yumi_driver_sim.trajectory import ControllerTrajectory

_XYZ_FIELDS = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
               for i, n in enumerate('xyz')]


def cloud_msg_from_organised(points: ArrayLike, frame_id: str,
                             stamp: Time | None = None) -> PointCloud2:
    """An organised PointCloud2 like the PhoXi driver's: float32 x, y, z, is_dense false.

    Parameters
    ----------
    points : (h, w, 3) float, metres, sensor frame; NaN for invalid pixels
    """
    pts = np.asarray(points, dtype=np.float32)
    if pts.ndim != 3 or pts.shape[2] != 3:
        raise ValueError(f'expected (h, w, 3) points, got shape {pts.shape}')
    h, w = pts.shape[:2]
    msg = PointCloud2(header=Header(frame_id=frame_id, stamp=stamp or Time()),
                      height=h, width=w, fields=list(_XYZ_FIELDS), is_bigendian=False,
                      point_step=12, row_step=12 * w, is_dense=False)
    msg.data = np.ascontiguousarray(pts, dtype='<f4').tobytes()
    return msg


def image_msg_from_rgb(rgb: ArrayLike, frame_id: str, stamp: Time | None = None) -> Image:
    """sensor_msgs/Image rgb8 of an (h, w, 3) uint8 array."""
    arr = np.ascontiguousarray(rgb, dtype=np.uint8)
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise ValueError(f'expected (h, w, 3) rgb, got shape {arr.shape}')
    msg = Image(header=Header(frame_id=frame_id, stamp=stamp or Time()), height=arr.shape[0],
                width=arr.shape[1], encoding='rgb8', is_bigendian=0, step=3 * arr.shape[1])
    msg.data = arr.tobytes()
    return msg


def organised_from_cloud_msg(msg: PointCloud2) -> NDArray[np.float32]:
    """Inverse of :func:`cloud_msg_from_organised` for packed float32 x, y, z clouds."""
    if msg.point_step != 12 or [f.name for f in msg.fields][:3] != ['x', 'y', 'z']:
        raise ValueError(f'expected packed float32 x, y, z (point_step 12), got point_step '
                         f'{msg.point_step} and fields {[f.name for f in msg.fields]}')
    arr = np.frombuffer(bytes(msg.data), dtype='<f4')
    if arr.size != msg.height * msg.width * 3:
        raise ValueError(f'expected {msg.height * msg.width * 3} floats, got {arr.size}')
    return arr.reshape(msg.height, msg.width, 3)


def push_from_msg(push) -> tuple[str, NDArray[np.float64], NDArray[np.float64]]:
    """(frame_id, start (3,), end (3,)) of a push_interfaces/PushAction."""
    start = np.array([push.start.x, push.start.y, push.start.z], dtype=np.float64)
    end = np.array([push.end.x, push.end.y, push.end.z], dtype=np.float64)
    return push.header.frame_id, start, end


def grasp_from_msg(grasp) -> tuple[str, NDArray[np.float64], NDArray[np.float64], float]:
    """(kind, position (3,), quaternion (4,) x, y, z, w, width) of a push_interfaces/Grasp.

    The pose is the bin frame (``grasp_quality`` answers in the scene's frame, the bin):
    position = jaw centre or suction contact, orientation columns x = jaw axis,
    z = approach. Nothing is validated here (the executors do).
    """
    p, q = grasp.pose.position, grasp.pose.orientation
    return (str(grasp.kind), np.array([p.x, p.y, p.z], dtype=np.float64),
            np.array([q.x, q.y, q.z, q.w], dtype=np.float64), float(grasp.width))


def point_msg(xyz: ArrayLike) -> Point:
    """geometry_msgs/Point of a (3,) array."""
    x, y, z = (float(v) for v in np.asarray(xyz, dtype=np.float64).reshape(3))
    return Point(x=x, y=y, z=z)


def _xyz_cloud(points: ArrayLike, frame_id: str, stamp) -> PointCloud2:
    pts = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    msg = PointCloud2(header=Header(frame_id=frame_id, stamp=stamp or Time()), height=1,
                      width=len(pts), fields=list(_XYZ_FIELDS), point_step=12,
                      row_step=12 * len(pts), is_dense=bool(np.all(np.isfinite(pts))))
    msg.data = np.ascontiguousarray(pts, dtype='<f4').tobytes()
    return msg


def scene_msg_from_ground_truth(objects, visible: dict, frame_id: str,
                                stamp: Time | None = None) -> SegmentedScene:
    """SegmentedScene of the simulator's ground truth (bin frame).

    Parameters
    ----------
    objects : list of push_sim.heap.GroundTruthObject
    visible : dict
        Object id -> (k, 3) visible surface points (bin frame) of the latest render;
        the centroid is their mean (as perception computes it), or the centre of mass
        of an object that is not visible.
    """
    msg = SegmentedScene(header=Header(frame_id=frame_id, stamp=stamp or Time()))
    for obj in objects:
        pts = np.asarray(visible.get(obj.id, np.zeros((0, 3))), dtype=np.float64)
        centroid = pts.mean(axis=0) if len(pts) else obj.com
        msg.objects.append(ObjectCluster(
            id=int(obj.id), centroid=point_msg(centroid),
            footprint=Polygon(points=[Point32(x=float(x), y=float(y), z=0.0)
                                      for x, y in obj.footprint]),
            height=float(obj.height), num_points=int(len(pts)),
            points=_xyz_cloud(pts, frame_id, stamp)))
    return msg


def time_msg(seconds: float) -> Time:
    """builtin_interfaces/Time of seconds since the epoch (ROS time)."""
    ns = int(round(seconds * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def seconds_from_stamp(stamp: Time) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def duration_msg(seconds: float) -> Duration:
    """builtin_interfaces/Duration of a non-negative time."""
    ns = int(round(seconds * 1e9))
    return Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def trajectory_msg_from_controller(traj: ControllerTrajectory, stamp: Time | None = None,
                                   frame_id: str = '') -> JointTrajectory:
    """JointTrajectory naming every controller joint, in the controller's order.

    ``stamp`` is when the trajectory starts (JTC starts a zero stamp on receipt).
    """
    msg = JointTrajectory(header=Header(frame_id=frame_id, stamp=stamp or Time()),
                          joint_names=list(traj.joint_names))
    for q, t in zip(traj.positions, traj.times):
        msg.points.append(JointTrajectoryPoint(positions=[float(v) for v in q],
                                               time_from_start=duration_msg(t)))
    return msg


def positions_from_trajectory_msg(msg: JointTrajectory) -> tuple[list, NDArray, NDArray]:
    """(joint names, (n, m) positions, (n,) seconds from start) of a trajectory message."""
    q = np.array([list(p.positions) for p in msg.points], dtype=np.float64).reshape(
        len(msg.points), len(msg.joint_names))
    t = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec
                  for p in msg.points], dtype=np.float64)
    return list(msg.joint_names), q, t
