"""Message <-> numpy conversions; the only module of the package importing message types.

Shared entry points (docs/CONVENTIONS.md): :func:`points_from_cloud_msg` and
:func:`cloud_msg_from_points`; other packages import them.
"""

import os
from typing import Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Point32, Polygon
import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_interfaces.msg import ObjectCluster, SegmentedScene
from push_perception import cloud
from push_perception.objects import SegmentedObject
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray


#: Whether :func:`_point32s` may fill the generated class's slots directly: the
#: rosidl-generated layout, and fields not checked (ROS_PYTHON_CHECK_FIELDS unset).
_FAST_POINT32 = (list(getattr(Point32, '__slots__', ())) == ['_x', '_y', '_z', '_check_fields']
                 and os.environ.get('ROS_PYTHON_CHECK_FIELDS', '') != '1')


def _point32s(xy: list) -> list:
    """Point32(x, y, 0) per (x, y) pair of Python floats (footprint vertices).

    Without field checks the generated constructor only assigns the slots, but its
    keyword handling and property setters cost about 0.45 us a point (600 vertices
    a frame at 10 objects: a quarter of the message stage); filling the slots of a
    bare instance gives the same message (equal, same serialisation) at a fifth.
    """
    if not _FAST_POINT32:
        return [Point32(x=x, y=y, z=0.0) for x, y in xy]
    new = Point32.__new__
    out = []
    for x, y in xy:  # footprint vertices (about 100 an object), not cloud points
        p = new(Point32)
        p._x, p._y, p._z, p._check_fields = x, y, 0.0, False
        out.append(p)
    return out


def points_from_cloud_msg(msg: PointCloud2) -> NDArray[np.float64]:
    """Valid points of a PointCloud2 as an unorganised array.

    Parameters
    ----------
    msg : sensor_msgs.msg.PointCloud2
        float32 x, y, z (any padding, byte order, extra fields).

    Returns
    -------
    points : (n, 3) float64, metres, the message's frame
        NaN and (0, 0, 0) points dropped.

    Raises
    ------
    ValueError
        As :func:`push_perception.cloud.xyz_from_cloud` (missing or non-float32
        x/y/z, bad point_step/row_step, data length mismatch).
    """
    xyz = cloud.xyz_from_cloud(msg, organised=False)
    return cloud.valid_points(xyz).astype(np.float64)


def cloud_msg_from_points(points: ArrayLike, frame_id: str,
                          stamp: Time | None = None) -> PointCloud2:
    """An unorganised float32 x, y, z PointCloud2.

    Parameters
    ----------
    points : (n, 3) float, metres
    frame_id : str
    stamp : builtin_interfaces.msg.Time or None
        None gives a zero stamp.

    Returns
    -------
    sensor_msgs.msg.PointCloud2
        ``height`` 1, ``point_step`` 12, little-endian, ``is_dense`` true when
        no point is NaN or (0, 0, 0).
    """
    pts = np.asarray(points)
    if pts.dtype != np.float32:  # float32 is packed as it is (what the objects hold)
        pts = pts.astype(np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f'expected (n, 3) points, got shape {pts.shape}')
    raw = cloud.pack_xyz(pts)
    return cloud_msg_from_raw(raw, frame_id, stamp)


def cloud_msg_from_raw(raw: cloud.RawCloud, frame_id: str,
                       stamp: Time | None = None) -> PointCloud2:
    """A PointCloud2 from a :class:`push_perception.cloud.RawCloud`."""
    msg = PointCloud2()
    msg.header = Header(frame_id=frame_id, stamp=stamp if stamp is not None else Time())
    msg.height, msg.width = raw.height, raw.width
    msg.fields = [PointField(name=f.name, offset=f.offset, datatype=f.datatype,
                             count=f.count) for f in raw.fields]
    msg.is_bigendian = raw.is_bigendian
    msg.point_step, msg.row_step = raw.point_step, raw.row_step
    msg.data = raw.data
    msg.is_dense = raw.is_dense
    return msg


def cluster_msg_from_object(obj: SegmentedObject, frame_id: str,
                            stamp: Time | None = None) -> ObjectCluster:
    """An ObjectCluster from a :class:`push_perception.objects.SegmentedObject`."""
    msg = ObjectCluster()
    msg.id = int(obj.id)
    msg.centroid = Point(x=float(obj.centroid[0]), y=float(obj.centroid[1]),
                         z=float(obj.centroid[2]))
    msg.footprint = Polygon(points=_point32s(np.asarray(obj.footprint, float).tolist()))
    msg.height = float(obj.height)
    msg.num_points = int(obj.points.shape[0])
    msg.points = cloud_msg_from_points(obj.points, frame_id, stamp)
    return msg


def scene_msg_from_objects(objects: Sequence[SegmentedObject], frame_id: str,
                           stamp: Time | None = None) -> SegmentedScene:
    """A SegmentedScene in ``frame_id`` stamped with ``stamp`` (the cloud's)."""
    scene = SegmentedScene()
    scene.header = Header(frame_id=frame_id, stamp=stamp if stamp is not None else Time())
    scene.objects = [cluster_msg_from_object(o, frame_id, stamp) for o in objects]
    return scene


def _color(i: int, alpha: float = 1.0) -> ColorRGBA:
    """A distinct colour per object id (golden-ratio hue walk)."""
    h = (i * 0.618033988749895) % 1.0
    r, g, b = (np.clip(np.abs(((h * 6 + k) % 6) - 3) - 1, 0, 1) for k in (0, 4, 2))
    return ColorRGBA(r=float(r), g=float(g), b=float(b), a=alpha)


def marker_array_from_objects(objects: Sequence[SegmentedObject], frame_id: str,
                              stamp: Time | None = None) -> MarkerArray:
    """RViz markers: a DELETEALL, then per object a centroid sphere and its footprint.

    The footprint is drawn as a line strip at the floor and one at the object's
    height; the object's points are in the SegmentedScene itself (no per-point
    markers, which would cost a Python object per point).
    """
    stamp = stamp if stamp is not None else Time()
    header = Header(frame_id=frame_id, stamp=stamp)
    markers = [Marker(header=header, action=Marker.DELETEALL)]
    for obj in objects:
        colour = _color(obj.id)
        centroid = Marker(header=header, ns='centroids', id=int(obj.id),
                          type=Marker.SPHERE, action=Marker.ADD, color=colour)
        centroid.pose.position = Point(x=float(obj.centroid[0]), y=float(obj.centroid[1]),
                                       z=float(obj.centroid[2]))
        centroid.pose.orientation.w = 1.0
        centroid.scale.x = centroid.scale.y = centroid.scale.z = 0.01
        markers.append(centroid)
        ring = list(obj.footprint) + list(obj.footprint[:1])
        for ns, z in (('footprints', 0.0), ('tops', float(obj.height))):
            strip = Marker(header=header, ns=ns, id=int(obj.id), type=Marker.LINE_STRIP,
                           action=Marker.ADD, color=colour)
            strip.pose.orientation.w = 1.0
            strip.scale.x = 0.002
            strip.points = [Point(x=float(x), y=float(y), z=z) for x, y in ring]
            markers.append(strip)
    return MarkerArray(markers=markers)
