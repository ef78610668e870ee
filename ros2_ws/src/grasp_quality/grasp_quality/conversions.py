"""Message <-> core conversions; the only module of the package importing message types.

SegmentedScene / ObjectCluster (push_interfaces) -> the shared
:class:`push_core.scene_check.SceneData` and ObservedObject, QualityResult -> Grasp
messages and the EvaluateGrasps response, a :class:`push_core.health.HealthReport`
-> ``diagnostic_msgs/DiagnosticArray``. Cluster points are decoded with the
perception package's shared entry point ``push_perception.conversions.
points_from_cloud_msg`` (docs/CONVENTIONS.md), which drops NaN and (0, 0, 0) points.
"""

from geometry_msgs.msg import Point, Point32, Polygon, Pose, Quaternion
from grasp_quality.evaluate import GraspResult, QualityResult
from grasp_quality.scene import ObservedObject
import numpy as np
from numpy.typing import NDArray
from push_core.scene_check import ObjectData, SceneData
from push_interfaces.msg import Grasp, ObjectCluster, SegmentedScene
from push_interfaces.srv import EvaluateGrasps
from push_perception.conversions import cloud_msg_from_points, points_from_cloud_msg
from push_ros.conversions import stamp_ns_from_msg
from std_msgs.msg import Header


def check_frame(frame_id: str, bin_frame: str) -> None:
    """Raise ValueError unless ``frame_id`` is ``bin_frame`` ('' is taken as the bin frame)."""
    if frame_id not in ('', bin_frame):
        raise ValueError(f"expected scene in frame '{bin_frame}', got frame '{frame_id}' "
                         '(grasp_quality does not transform scenes)')


def check_cluster_frames(msg: SegmentedScene) -> None:
    """Raise ValueError unless every cluster cloud is in the scene's frame ('' taken as
    it): the points are used as they are, never transformed."""
    scene = msg.header.frame_id
    for cluster in msg.objects:
        frame = cluster.points.header.frame_id
        if frame not in ('', scene):
            raise ValueError(f"expected object {cluster.id} points in the scene's frame "
                             f"'{scene}', got frame '{frame}' (grasp_quality does not "
                             'transform clouds)')


def object_data_from_cluster_msg(cluster: ObjectCluster, with_points: bool = True
                                 ) -> ObjectData:
    """The cluster as arrays for :func:`push_core.scene_check.check_scene`.

    With ``with_points`` the cloud is decoded (valid points: NaN and (0, 0, 0) dropped,
    as docs/CONVENTIONS.md says); ``num_points`` is the cloud's width x height.
    """
    points = points_from_cloud_msg(cluster.points) if with_points else None
    return ObjectData(
        id=int(cluster.id),
        centroid=np.array([cluster.centroid.x, cluster.centroid.y, cluster.centroid.z],
                          dtype=np.float64),
        footprint=np.array([[p.x, p.y] for p in cluster.footprint.points],
                           dtype=np.float64).reshape(-1, 2),
        height=float(cluster.height),
        num_points=int(cluster.points.width) * int(cluster.points.height), points=points)


def scene_data_from_msg(msg: SegmentedScene, with_points: bool = True) -> SceneData:
    """The SegmentedScene as :class:`SceneData` (clouds decoded with ``with_points``)."""
    return SceneData(tuple(object_data_from_cluster_msg(c, with_points) for c in msg.objects),
                     msg.header.frame_id, stamp_ns_from_msg(msg.header.stamp))


def observed_object_from_data(obj: ObjectData) -> ObservedObject:
    """An ObservedObject of a validated cluster (footprint and height as sent; a height
    of 0 means the highest point)."""
    return ObservedObject(obj.points, int(obj.id), footprint=obj.footprint,
                          height=obj.height if obj.height > 0.0 else None)


def observed_object_from_cluster_msg(cluster: ObjectCluster) -> ObservedObject:
    """An ObservedObject (bin frame) from an ObjectCluster (not validated: see
    :func:`push_core.scene_check.check_scene`)."""
    return observed_object_from_data(object_data_from_cluster_msg(cluster))


def observed_objects_from_scene_msg(msg: SegmentedScene, bin_frame: str = 'bin'
                                    ) -> list[ObservedObject]:
    """All clusters of a SegmentedScene (``bin_frame`` checked, objects not validated)."""
    check_frame(msg.header.frame_id, bin_frame)
    return [observed_object_from_cluster_msg(c) for c in msg.objects]


def quaternion_from_matrix(rotation: NDArray) -> Quaternion:
    """Unit quaternion (x, y, z, w) of a (3, 3) rotation (Shepperd's method)."""
    m = np.asarray(rotation, dtype=np.float64)
    trace = np.trace(m)
    if trace > 0.0:
        s = 2.0 * np.sqrt(1.0 + trace)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s,
             0.25 * s]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0, 0.0, 0.0, (m[k, j] - m[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
    q = np.asarray(q) / np.linalg.norm(q)
    return Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def grasp_msg_from_result(grasp: GraspResult) -> Grasp:
    """Grasp message: pose = jaw centre or suction contact, orientation columns
    x = jaw axis, z = approach (bin frame)."""
    x, y, z = (float(v) for v in grasp.position)
    return Grasp(kind=grasp.kind, pose=Pose(position=Point(x=x, y=y, z=z),
                                            orientation=quaternion_from_matrix(grasp.rotation)),
                 width=float(grasp.width), quality=float(grasp.quality),
                 object_id=int(grasp.object_id))


def response_from_result(result: QualityResult, message: str) -> EvaluateGrasps.Response:
    """A successful EvaluateGrasps response; ``best_grasps`` best first."""
    return EvaluateGrasps.Response(
        success=True, message=message, parallel_jaw_quality=float(result.q_jaw),
        suction_quality=float(result.q_suction), overall_quality=float(result.q_overall),
        best_grasps=[grasp_msg_from_result(g) for g in result.best_grasps])


def cluster_msg_from_observed(obj: ObservedObject, frame_id: str = 'bin') -> ObjectCluster:
    """ObjectCluster of an observed object, filled in as the segmentation node does:
    centroid = mean of the points, footprint = given (or hull of the points' xy),
    height = given (or highest point)."""
    points = np.asarray(obj.points, dtype=np.float64)
    if obj.footprint is not None:
        ring = np.asarray(obj.footprint, dtype=np.float64)
    else:
        from scipy.spatial import ConvexHull
        ring = points[ConvexHull(points[:, :2]).vertices, :2]
    height = float(points[:, 2].max()) if obj.height is None else float(obj.height)
    x, y, z = (float(v) for v in points.mean(axis=0))
    return ObjectCluster(
        id=int(obj.object_id), centroid=Point(x=x, y=y, z=z),
        footprint=Polygon(points=[Point32(x=float(a), y=float(b), z=0.0) for a, b in ring]),
        height=height, num_points=len(points),
        points=cloud_msg_from_points(points, frame_id))


def scene_msg_from_observed(objects: list, frame_id: str = 'bin') -> SegmentedScene:
    """SegmentedScene of observed objects (zero stamp)."""
    return SegmentedScene(header=Header(frame_id=frame_id),
                          objects=[cluster_msg_from_observed(o, frame_id) for o in objects])
