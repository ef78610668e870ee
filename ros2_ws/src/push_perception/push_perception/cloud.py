"""Raw PointCloud2 content <-> numpy, without rclpy or message types.

A cloud is described by the attributes of ``sensor_msgs/msg/PointCloud2``:
``fields`` (objects with ``name``, ``offset``, ``datatype``, ``count``), ``data``
(bytes-like), ``width``, ``height``, ``point_step``, ``row_step`` and
``is_bigendian``. Any object with these attributes is accepted (the rclpy message,
a rosbags message, or :class:`RawCloud`), so this module never imports a message
type.

Parsing is vectorised: the bytes are viewed as an ``(height, width)`` structured
array whose strides are ``(row_step, point_step)``, so padding inside a point,
padding at the end of a row, extra fields (normals, rgb, confidence as in the
PhoXi driver's combined cloud) and either byte order cost nothing.

Only float32 x, y, z are accepted (the project's contract, see
docs/CONVENTIONS.md); float64 or integer coordinates raise ``ValueError``: a
publisher sending them violates the contract and a silent conversion would hide it.
"""

from dataclasses import dataclass
import struct
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

# sensor_msgs/msg/PointField datatype constants.
INT8 = 1
UINT8 = 2
INT16 = 3
UINT16 = 4
INT32 = 5
UINT32 = 6
FLOAT32 = 7
FLOAT64 = 8
#: Most point fields a cloud may carry (a PhoXi cloud has a handful; each is parsed in
#: Python, so a garbage count of a million would block the callback for seconds).
MAX_FIELDS = 64

DATATYPE_NAMES = {
    INT8: 'INT8', UINT8: 'UINT8', INT16: 'INT16', UINT16: 'UINT16',
    INT32: 'INT32', UINT32: 'UINT32', FLOAT32: 'FLOAT32', FLOAT64: 'FLOAT64',
}
DATATYPE_SIZES = {
    INT8: 1, UINT8: 1, INT16: 2, UINT16: 2, INT32: 4, UINT32: 4, FLOAT32: 4, FLOAT64: 8,
}


@dataclass(frozen=True)
class Field:
    """One PointField: what :func:`pack_xyz` returns and what parsing accepts."""

    name: str
    offset: int
    datatype: int
    count: int = 1


@dataclass(frozen=True)
class RawCloud:
    """The content of a PointCloud2 without header, as plain Python values."""

    fields: Sequence[Field]
    data: bytes
    width: int
    height: int
    point_step: int
    row_step: int
    is_bigendian: bool = False
    is_dense: bool = False


@dataclass(frozen=True)
class CloudHeader:
    """The ``std_msgs/Header`` of a PointCloud2 as plain values."""

    sec: int
    nanosec: int
    frame_id: str


class _CdrReader:
    """Sequential reads from a CDR (XCDR1) buffer, aligned as the encoding requires."""

    def __init__(self, buf: memoryview) -> None:
        if len(buf) < 4 or buf[0] != 0 or buf[1] not in (0, 1):
            raise ValueError(f'expected a CDR_BE or CDR_LE encapsulation header, got '
                             f'{bytes(buf[:4])!r}')
        self.buf, self.pos = buf, 4  # alignment counts from after the 4-byte header
        self.order = '<' if buf[1] == 1 else '>'

    def take(self, fmt: str) -> Any:
        size = struct.calcsize(fmt)
        self.pos += -(self.pos - 4) % size
        if self.pos + size > len(self.buf):
            raise ValueError(f'expected more data in the CDR buffer, got {len(self.buf)} '
                             'bytes (truncated)')
        value, = struct.unpack_from(self.order + fmt, self.buf, self.pos)
        self.pos += size
        return value

    def take_bytes(self) -> memoryview:
        n = self.take('I')
        if self.pos + n > len(self.buf):
            raise ValueError(f'expected a sequence of {n} bytes in the CDR buffer, got '
                             f'{len(self.buf) - self.pos} (truncated)')
        self.pos += n
        return self.buf[self.pos - n:self.pos]

    def take_string(self) -> str:
        return bytes(self.take_bytes()).rstrip(b'\0').decode('utf-8')


def raw_cloud_from_cdr(buffer: Any) -> tuple[RawCloud, CloudHeader]:
    """A serialized ``sensor_msgs/msg/PointCloud2`` (CDR, as DDS carries it), parsed.

    What a raw subscription (``create_subscription(..., raw=True)``) delivers;
    ``data`` stays a zero-copy view into ``buffer``, so a 25 MB frame costs no
    deserialization copy (rclpy's copies it twice).

    Parameters
    ----------
    buffer : bytes-like
        The serialized message with its 4-byte encapsulation header.

    Returns
    -------
    cloud : RawCloud
        ``data`` is a memoryview of ``buffer``; fields as :class:`Field`.
    header : CloudHeader

    Raises
    ------
    ValueError
        Unknown encapsulation, or a buffer shorter than its content says.
    """
    r = _CdrReader(memoryview(buffer).cast('B'))
    header = CloudHeader(r.take('i'), r.take('I'), r.take_string())
    height, width = r.take('I'), r.take('I')
    n_fields = r.take('I')
    if n_fields > MAX_FIELDS:   # each is read in Python: a garbage count costs seconds
        raise ValueError(f'expected at most {MAX_FIELDS} point fields, got {n_fields}')
    fields = tuple(Field(r.take_string(), r.take('I'), r.take('B'), r.take('I'))
                   for _ in range(n_fields))
    is_bigendian = bool(r.take('B'))
    point_step, row_step = r.take('I'), r.take('I')
    data = r.take_bytes()
    is_dense = bool(r.take('B'))
    return RawCloud(fields=fields, data=data, width=width, height=height,
                    point_step=point_step, row_step=row_step, is_bigendian=is_bigendian,
                    is_dense=is_dense), header


def _check_layout(cloud: Any) -> tuple[int, int, int, int]:
    """Validate width/height/point_step/row_step/data length; return them as ints."""
    width, height = int(cloud.width), int(cloud.height)
    point_step, row_step = int(cloud.point_step), int(cloud.row_step)
    if width < 0 or height < 0:
        raise ValueError(f'expected width, height >= 0, got {width} x {height}')
    if width * height == 0:
        return width, height, point_step, row_step
    if point_step <= 0:
        raise ValueError(f'expected point_step > 0, got {point_step}')
    if row_step < width * point_step:
        raise ValueError(
            f'expected row_step >= width * point_step = {width * point_step}, got {row_step}')
    n_bytes = len(cloud.data)
    if n_bytes != row_step * height:
        raise ValueError(
            f'expected len(data) == row_step * height = {row_step * height} bytes, '
            f'got {n_bytes} (truncated or padded data)')
    return width, height, point_step, row_step


def _xyz_offsets(fields: Sequence[Any], point_step: int) -> list[int]:
    """Offsets of float32 x, y, z, each named once, their bytes apart; ValueError naming
    what is wrong otherwise."""
    if len(fields) > MAX_FIELDS:
        raise ValueError(f'expected at most {MAX_FIELDS} point fields, got {len(fields)}')
    names = [str(f.name) for f in fields]
    repeated = sorted({n for n in ('x', 'y', 'z') if names.count(n) > 1})
    if repeated:
        raise ValueError(f'expected each of x, y, z once, got {repeated} more than once')
    by_name = {str(f.name): f for f in fields}
    missing = [n for n in ('x', 'y', 'z') if n not in by_name]
    if missing:
        raise ValueError(
            f'expected fields x, y, z, got {sorted(by_name)} (missing {missing})')
    offsets = []
    for name in ('x', 'y', 'z'):
        f = by_name[name]
        datatype, offset, count = int(f.datatype), int(f.offset), int(f.count)
        if datatype != FLOAT32:
            kind = DATATYPE_NAMES.get(datatype, f'unknown datatype {datatype}')
            raise ValueError(
                f'expected FLOAT32 (datatype 7) for field {name!r}, got {kind}; '
                'the cloud contract is float32 x, y, z in metres')
        if count not in (0, 1):
            raise ValueError(f'expected count 1 for field {name!r}, got {count}')
        if offset < 0 or offset + 4 > point_step:
            raise ValueError(
                f'expected field {name!r} (offset {offset}, 4 bytes) inside point_step '
                f'{point_step}, got a point_step too small for it')
        offsets.append(offset)
    ordered = sorted(offsets)
    if any(b - a < 4 for a, b in zip(ordered, ordered[1:])):
        raise ValueError(f'expected x, y, z in separate 4-byte ranges, got offsets '
                         f'{offsets}')
    return offsets


def xyz_from_cloud(cloud: Any, organised: bool | None = None) -> NDArray[np.float32]:
    """Parse x, y, z of a PointCloud2-like object.

    Parameters
    ----------
    cloud : object
        Anything with the PointCloud2 attributes listed in the module docstring.
    organised : bool or None
        True: return ``(height, width, 3)``; False: ``(height * width, 3)``;
        None: organised when ``height > 1``.

    Returns
    -------
    xyz : (height, width, 3) or (n, 3) float32, metres, the cloud's frame
        Invalid points are kept (NaN or zeros); see :func:`valid_mask`.

    Raises
    ------
    ValueError
        Missing x/y/z, non-float32 x/y/z, a point_step too small for the fields,
        a row_step smaller than ``width * point_step``, or ``len(data)`` different
        from ``row_step * height``.
    """
    width, height, point_step, row_step = _check_layout(cloud)
    if organised is None:
        organised = height > 1
    if width * height == 0:  # an empty cloud is empty, whatever its fields
        shape = (height, width, 3) if organised else (0, 3)
        return np.zeros(shape, dtype=np.float32)
    xyz = np.empty((height, width, 3), dtype=np.float32)
    for k, column in enumerate(_column_views(cloud, width, height, point_step, row_step)):
        xyz[..., k] = column  # three fields, not a loop over points
    return xyz if organised else xyz.reshape(-1, 3)


def xyz_columns(cloud: Any) -> tuple[NDArray, NDArray, NDArray]:
    """Zero-copy views of the x, y and z fields, each ``(height, width)``.

    The views are strided into ``cloud.data`` (read-only, the cloud's byte order),
    so a consumer that needs only some of the points reads only those. Checks and
    errors are those of :func:`xyz_from_cloud`.

    Returns
    -------
    x, y, z : (height, width) float32 views
    """
    width, height, point_step, row_step = _check_layout(cloud)
    if width * height == 0:
        empty = np.zeros((height, width), dtype=np.float32)
        return empty, empty, empty
    return _column_views(cloud, width, height, point_step, row_step)


def _column_views(cloud: Any, width: int, height: int, point_step: int,
                  row_step: int) -> tuple[NDArray, NDArray, NDArray]:
    offsets = _xyz_offsets(cloud.fields, point_step)
    order = '>' if bool(cloud.is_bigendian) else '<'
    dtype = np.dtype({'names': ['x', 'y', 'z'], 'formats': [order + 'f4'] * 3,
                      'offsets': offsets, 'itemsize': point_step})
    buf = np.frombuffer(memoryview(cloud.data).cast('B'), dtype=np.uint8)
    grid = np.ndarray(shape=(height, width), dtype=dtype, buffer=buf,
                      strides=(row_step, point_step))
    return grid['x'], grid['y'], grid['z']


def valid_mask(xyz: ArrayLike) -> NDArray[np.bool_]:
    """Mask of valid points: all coordinates finite and not exactly (0, 0, 0).

    Parameters
    ----------
    xyz : (..., 3) float

    Returns
    -------
    mask : (...) bool
    """
    xyz = np.asarray(xyz)
    if xyz.ndim < 1 or xyz.shape[-1] != 3:
        raise ValueError(f'expected (..., 3) points, got shape {xyz.shape}')
    x, y, z = xyz[..., 0], xyz[..., 1], xyz[..., 2]
    # NaN and inf propagate through the sum (inf - inf is NaN); per-column
    # operations are ~5x faster than reductions along the short last axis.
    finite = np.isfinite(x + y + z)
    return finite & ((x != 0) | (y != 0) | (z != 0))


def valid_points(xyz: ArrayLike) -> NDArray:
    """The valid points of an organised or unorganised cloud as ``(n, 3)``."""
    xyz = np.asarray(xyz)
    flat = xyz.reshape(-1, 3) if xyz.ndim >= 1 and xyz.shape[-1] == 3 else xyz
    return flat[valid_mask(flat)]


def pack_xyz(points: ArrayLike, organised_shape: tuple[int, int] | None = None,
             is_bigendian: bool = False) -> RawCloud:
    """Pack points as float32 x, y, z (point_step 12, no padding).

    Parameters
    ----------
    points : (n, 3) or (h, w, 3) float, metres
    organised_shape : (height, width) or None
        Shape for an organised cloud; None gives ``height = 1`` unless ``points``
        is already ``(h, w, 3)``.
    is_bigendian : bool

    Returns
    -------
    RawCloud
        ``fields`` x, y, z at offsets 0, 4, 8; ``data`` bytes.
    """
    pts = np.asarray(points)
    if pts.dtype != np.float32:  # float32 -> float64 -> float32 would change nothing
        pts = pts.astype(np.float64)
    if pts.ndim == 3 and pts.shape[-1] == 3 and organised_shape is None:
        organised_shape = pts.shape[:2]
    if pts.ndim not in (2, 3) or pts.shape[-1] != 3:
        raise ValueError(f'expected (n, 3) or (h, w, 3) points, got shape {pts.shape}')
    flat = pts.reshape(-1, 3)
    if organised_shape is None:
        height, width = 1, flat.shape[0]
    else:
        height, width = (int(v) for v in organised_shape)
        if height * width != flat.shape[0]:
            raise ValueError(
                f'expected height * width == {flat.shape[0]} points, '
                f'got organised_shape {organised_shape}')
    dtype = np.dtype(('>' if is_bigendian else '<') + 'f4')
    data = flat.astype(dtype).tobytes()
    fields = (Field('x', 0, FLOAT32), Field('y', 4, FLOAT32), Field('z', 8, FLOAT32))
    return RawCloud(fields=fields, data=data, width=width, height=height, point_step=12,
                    row_step=12 * width, is_bigendian=is_bigendian,
                    is_dense=bool(valid_mask(flat).all()))


_DATATYPE_OF_DTYPE = {
    np.dtype(np.int8): INT8, np.dtype(np.uint8): UINT8, np.dtype(np.int16): INT16,
    np.dtype(np.uint16): UINT16, np.dtype(np.int32): INT32, np.dtype(np.uint32): UINT32,
    np.dtype(np.float32): FLOAT32, np.dtype(np.float64): FLOAT64,
}


def pack_fields(columns: dict[str, ArrayLike], offsets: dict[str, int] | None = None,
                point_step: int | None = None, row_step: int | None = None,
                is_bigendian: bool = False) -> RawCloud:
    """Pack named per-point columns into a PointCloud2 layout (any fields, padding).

    Parameters
    ----------
    columns : dict of name -> (h, w) or (n,) array
        All of one shape; each column's dtype (int8 ... float64) sets its
        PointField datatype. Insertion order is the field order.
    offsets : dict of name -> int or None
        Byte offset of each field; None packs them back to back.
    point_step : int or None
        Bytes per point (>= the end of the last field); None = packed size.
    row_step : int or None
        Bytes per row (>= width * point_step); None = width * point_step.
    is_bigendian : bool

    Returns
    -------
    RawCloud
    """
    arrays = {k: np.asarray(v) for k, v in columns.items()}
    shapes = {a.shape for a in arrays.values()}
    if len(shapes) != 1 or len(next(iter(shapes))) not in (1, 2):
        raise ValueError(f'expected columns of one (n,) or (h, w) shape, got {shapes}')
    shape = next(iter(shapes))
    height, width = (1, shape[0]) if len(shape) == 1 else shape
    order = '>' if is_bigendian else '<'
    names = list(arrays)
    formats = [arrays[k].dtype.newbyteorder(order) for k in names]
    if offsets is None:
        offs = np.concatenate([[0], np.cumsum([f.itemsize for f in formats])[:-1]])
        offsets = dict(zip(names, (int(o) for o in offs)))
    end = max(offsets[k] + f.itemsize for k, f in zip(names, formats))
    point_step = end if point_step is None else int(point_step)
    row_step = width * point_step if row_step is None else int(row_step)
    if point_step < end or row_step < width * point_step:
        raise ValueError(f'expected point_step >= {end} and row_step >= width * point_step, '
                         f'got {point_step} and {row_step}')
    dtype = np.dtype({'names': names, 'formats': formats,
                      'offsets': [offsets[k] for k in names], 'itemsize': point_step})
    grid = np.zeros((height, width), dtype=dtype)
    for k in names:  # per field, not per point
        grid[k] = arrays[k].reshape(height, width)
    rows = np.zeros((height, row_step), dtype=np.uint8)
    rows[:, :width * point_step] = grid.view(np.uint8).reshape(height, width * point_step)
    native = {k: arrays[k].dtype.newbyteorder('=') for k in names}
    unknown = [k for k in names if native[k] not in _DATATYPE_OF_DTYPE]
    if unknown:
        raise ValueError(f'expected int8..float64 columns, got {unknown} of '
                         f'{[str(native[k]) for k in unknown]}')
    fields = tuple(Field(k, offsets[k], _DATATYPE_OF_DTYPE[native[k]]) for k in names)
    return RawCloud(fields=fields, data=rows.tobytes(), width=width, height=height,
                    point_step=point_step, row_step=row_step, is_bigendian=is_bigendian)
