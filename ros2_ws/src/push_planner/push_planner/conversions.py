"""Message <-> core conversions; the only core-facing module importing message types.

SegmentedScene / ObjectCluster (push_interfaces) <-> Scene / SceneObject and the
shared :class:`push_core.scene_check.SceneData`, PushPlan -> PushAction, the planned
push as a MarkerArray arrow for RViz, and a :class:`push_core.health.HealthReport` as
a ``diagnostic_msgs/DiagnosticArray``.
"""

from typing import Optional

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Point32, Polygon
import numpy as np
from push_core.scene_check import ObjectData, SceneData
from push_interfaces.msg import ObjectCluster, PushAction, SegmentedScene
# Shared entry points of the perception package (docs/CONVENTIONS.md).
from push_perception.conversions import cloud_msg_from_points, points_from_cloud_msg
from push_planner.candidates import PushPlan
from push_planner.scene import BinGeometry, Scene, SceneObject
from push_ros.conversions import stamp_ns_from_msg
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray


def check_frame(frame_id: str, bin_frame: str) -> None:
    """Raise ValueError unless ``frame_id`` is ``bin_frame`` ('' is taken as the bin frame)."""
    if frame_id not in ('', bin_frame):
        raise ValueError(f"expected scene in frame '{bin_frame}', got frame '{frame_id}' "
                         '(the planner does not transform scenes)')


def object_from_cluster_msg(cluster: ObjectCluster, with_points: bool = False) -> SceneObject:
    """A SceneObject from an ObjectCluster (bin frame).

    Parameters
    ----------
    cluster : push_interfaces.msg.ObjectCluster
    with_points : bool
        Also decode ``cluster.points`` (slower; the policies need only footprints).

    Raises
    ------
    ValueError
        From SceneObject: NaN centroid, degenerate footprint, negative height.
    """
    footprint = np.array([[p.x, p.y] for p in cluster.footprint.points], dtype=np.float64)
    footprint = footprint.reshape(-1, 2)
    points = None
    if with_points and cluster.points.width * cluster.points.height > 0:
        points = points_from_cloud_msg(cluster.points)
    centroid = [cluster.centroid.x, cluster.centroid.y, cluster.centroid.z]
    return SceneObject(id=cluster.id, centroid=centroid, footprint=footprint,
                       height=float(cluster.height), points=points)


def scene_from_msg(msg: SegmentedScene, bin_geometry: BinGeometry, bin_frame: str = 'bin',
                   with_points: bool = False) -> Scene:
    """A validated Scene from a SegmentedScene.

    Raises
    ------
    ValueError
        Frame other than ``bin_frame``, no objects, or any invalid object (the
        message names it).
    """
    check_frame(msg.header.frame_id, bin_frame)
    objects = tuple(object_from_cluster_msg(c, with_points) for c in msg.objects)
    return Scene(objects, bin_geometry, frame_id=bin_frame)


def scene_data_from_msg(msg: SegmentedScene) -> SceneData:
    """The scene as arrays for :func:`push_core.scene_check.check_scene` (points are
    counted from each cluster cloud's width x height, not decoded)."""
    objects = tuple(
        ObjectData(id=int(c.id), centroid=np.array([c.centroid.x, c.centroid.y,
                                                    c.centroid.z], dtype=np.float64),
                   footprint=np.array([[p.x, p.y] for p in c.footprint.points],
                                      dtype=np.float64).reshape(-1, 2),
                   height=float(c.height),
                   num_points=int(c.points.width) * int(c.points.height))
        for c in msg.objects)
    return SceneData(objects, msg.header.frame_id, stamp_ns_from_msg(msg.header.stamp))


def cluster_msg_from_object(obj: SceneObject, frame_id: str = 'bin') -> ObjectCluster:
    """An ObjectCluster of a SceneObject (points cloud left empty unless the object has them)."""
    msg = ObjectCluster()
    msg.id = int(obj.id)
    msg.centroid = Point(x=float(obj.centroid[0]), y=float(obj.centroid[1]),
                         z=float(obj.centroid[2]))
    msg.footprint = Polygon(points=[Point32(x=float(x), y=float(y), z=0.0)
                                    for x, y in obj.footprint])
    msg.height = float(obj.height)
    if obj.points is not None:
        msg.points = cloud_msg_from_points(obj.points, frame_id)
        msg.num_points = len(obj.points)
    return msg


def scene_msg_from_scene(scene: Scene, frame_id: Optional[str] = None,
                         stamp: Optional[Time] = None) -> SegmentedScene:
    """A SegmentedScene of a Scene (for clients, tests and benchmarks)."""
    header = Header(frame_id=scene.frame_id if frame_id is None else frame_id,
                    stamp=Time() if stamp is None else stamp)
    return SegmentedScene(header=header, objects=[cluster_msg_from_object(o, header.frame_id)
                                                  for o in scene.objects])


def push_msg_from_plan(plan: PushPlan, frame_id: str, stamp: Optional[Time] = None
                       ) -> PushAction:
    """PushAction of a PushPlan: start, end (same z), target id, policy and score."""
    return PushAction(
        header=Header(frame_id=frame_id, stamp=Time() if stamp is None else stamp),
        start=Point(x=float(plan.start[0]), y=float(plan.start[1]), z=float(plan.start[2])),
        end=Point(x=float(plan.end[0]), y=float(plan.end[1]), z=float(plan.end[2])),
        object_id=int(plan.object_id), policy=plan.policy, score=float(plan.score))


def marker_array_from_push(push: Optional[PushAction], frame_id: str,
                           stamp: Optional[Time] = None) -> MarkerArray:
    """Clear the planner's markers and draw ``push`` as an arrow (start -> end).

    ``push=None`` only clears (a failed plan leaves no stale arrow in RViz).
    """
    header = Header(frame_id=frame_id, stamp=Time() if stamp is None else stamp)
    markers = [Marker(header=header, ns='planned_push', action=Marker.DELETEALL)]
    if push is not None:
        arrow = Marker(header=header, ns='planned_push', id=0, type=Marker.ARROW,
                       action=Marker.ADD, points=[push.start, push.end])
        arrow.pose.orientation.w = 1.0
        arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.008, 0.016, 0.02  # shaft, head
        arrow.color = ColorRGBA(r=1.0, g=0.4, b=0.0, a=1.0)
        markers.append(arrow)
    return MarkerArray(markers=markers)
