"""Object models: pybullet_data random_urdfs 000-799 and generated shapes.

Every object is a list of convex parts (trimesh meshes in the object frame, whose
origin is the centre of mass). Each part is written to a cache directory as an OBJ
and referenced as both visual and collision geometry of a one-link URDF, so the
physics, the rendered depth and the ground-truth mesh are the same shape. Meshes of
random_urdfs objects are replaced by their convex hull (the convex-hull collision of
the issue) and scaled so the largest extent is the sampled size.

Objects 800-999 of random_urdfs are reserved for external evaluation: the project
never loads them, and :func:`check_random_urdf_index` raises for them.
"""

from dataclasses import asdict, dataclass, field
import functools
import hashlib
import json
import os

import numpy as np
from numpy.typing import NDArray
import pybullet_data
import trimesh

RANDOM_URDF_MAX_INDEX = 799          # 800..999 are never used by the project
SIZE_LIMITS = (0.01, 0.18)           # largest object extent, metres
GENERATED_KINDS = ('box', 'cylinder', 'bottle', 'plate', 'blob')
KINDS = ('urdf',) + GENERATED_KINDS


@dataclass(frozen=True)
class ObjectParams:
    """How heap objects are drawn.

    Attributes
    ----------
    size_range : tuple of 2 float
        Largest extent drawn uniformly in this range, metres, within 0.01..0.18.
    kind_weights : dict
        Relative frequency of each kind ('urdf' and the generated kinds).
    urdf_range : tuple of 2 int
        Inclusive range of random_urdfs indices drawn from; must lie in 0..799.
    density : float
        kg/m^3 of every object.
    mass_range : tuple of 2 float
        Masses are clipped to this range, kg.
    """

    size_range: tuple = (0.04, 0.12)
    kind_weights: dict = field(default_factory=lambda: {
        'urdf': 0.5, 'box': 0.1, 'cylinder': 0.1, 'bottle': 0.1, 'plate': 0.1, 'blob': 0.1})
    urdf_range: tuple = (0, RANDOM_URDF_MAX_INDEX)
    density: float = 400.0
    mass_range: tuple = (0.01, 0.5)


@dataclass(frozen=True)
class ObjectSpec:
    """Everything needed to rebuild one object's geometry exactly.

    Attributes
    ----------
    kind : str
        One of :data:`KINDS`.
    size : float
        Largest extent, metres.
    index : int
        random_urdfs index for kind 'urdf', -1 otherwise.
    dims : tuple of float
        Shape parameters of generated kinds (see :func:`generated_parts`), metres.
    shape_seed : int
        Seed of a blob's random points.
    """

    kind: str
    size: float
    index: int = -1
    dims: tuple = ()
    shape_seed: int = 0

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        out = asdict(self)
        out['dims'] = list(self.dims)
        return out

    @classmethod
    def from_dict(cls, data: dict) -> 'ObjectSpec':
        """Inverse of :meth:`to_dict`; validated with :func:`check_spec`."""
        return check_spec(cls(kind=str(data['kind']), size=float(data['size']),
                              index=int(data['index']),
                              dims=tuple(float(d) for d in data['dims']),
                              shape_seed=int(data['shape_seed'])))


def check_random_urdf_index(index: int) -> int:
    """Return ``index`` if it is a random_urdfs object the project may use (0..799).

    Raises
    ------
    ValueError
        For 800..999 (reserved for external evaluation) and anything out of range.
    """
    if isinstance(index, bool) or int(index) != index:
        raise ValueError(f'expected an integer random_urdfs index, got {index!r}')
    index = int(index)
    if not 0 <= index <= RANDOM_URDF_MAX_INDEX:
        raise ValueError(f'expected a random_urdfs index in 0..{RANDOM_URDF_MAX_INDEX} '
                         f'(800..999 are reserved for external evaluation), got {index}')
    return index


def check_spec(spec: ObjectSpec) -> ObjectSpec:
    """Validate an :class:`ObjectSpec` and return it.

    Raises
    ------
    ValueError
        On an unknown kind, a size outside 0.01..0.18 m or a forbidden index.
    """
    if spec.kind not in KINDS:
        raise ValueError(f'expected object kind in {KINDS}, got {spec.kind!r}')
    if not SIZE_LIMITS[0] <= spec.size <= SIZE_LIMITS[1]:
        raise ValueError(f'expected object size in {SIZE_LIMITS} m, got {spec.size!r}')
    if spec.kind == 'urdf':
        check_random_urdf_index(spec.index)
    return spec


def random_urdf_obj_path(index: int) -> str:
    """Path of random_urdfs/NNN/NNN.obj in pybullet_data (0..799 only)."""
    index = check_random_urdf_index(index)
    return os.path.join(pybullet_data.getDataPath(), 'random_urdfs', f'{index:03d}',
                        f'{index:03d}.obj')


def random_spec(rng: np.random.Generator, params: ObjectParams) -> ObjectSpec:
    """Draw one object's kind, size and shape parameters."""
    lo, hi = params.size_range
    if not SIZE_LIMITS[0] <= lo <= hi <= SIZE_LIMITS[1]:
        raise ValueError(f'expected size_range within {SIZE_LIMITS} m, got {params.size_range}')
    first, last = params.urdf_range
    check_random_urdf_index(first)
    check_random_urdf_index(last)
    kinds = sorted(params.kind_weights)
    weights = np.array([params.kind_weights[k] for k in kinds], dtype=np.float64)
    if any(k not in KINDS for k in kinds) or np.any(weights < 0) or weights.sum() <= 0:
        raise ValueError(f'expected non-negative kind_weights over {KINDS}, '
                         f'got {params.kind_weights}')
    kind = kinds[int(rng.choice(len(kinds), p=weights / weights.sum()))]
    size = float(rng.uniform(lo, hi))
    if kind == 'urdf':
        return ObjectSpec('urdf', size, index=int(rng.integers(first, last + 1)))
    if kind == 'box':
        dims = (size, size * rng.uniform(0.4, 1.0), size * rng.uniform(0.3, 0.8))
    elif kind == 'cylinder':
        dims = (size * rng.uniform(0.15, 0.4), size)            # radius, length
    elif kind == 'bottle':
        dims = (size * rng.uniform(0.15, 0.25), size)           # body radius, total length
    elif kind == 'plate':
        dims = (size, size * rng.uniform(0.5, 1.0), rng.uniform(0.004, 0.01))
    else:
        dims = (size, size * rng.uniform(0.5, 1.0), size * rng.uniform(0.4, 0.9))
    return ObjectSpec(kind, size, dims=tuple(float(d) for d in dims),
                      shape_seed=int(rng.integers(0, 2**31 - 1)))


def generated_parts(spec: ObjectSpec) -> list[trimesh.Trimesh]:
    """Convex parts of a generated shape, before centring (object frame, metres)."""
    d = spec.dims
    if spec.kind in ('box', 'plate'):
        return [trimesh.creation.box(extents=d)]
    if spec.kind == 'cylinder':
        return [trimesh.creation.cylinder(radius=d[0], height=d[1], sections=24)]
    if spec.kind == 'bottle':
        radius, length = d
        body_h, neck_h = 0.72 * length, 0.28 * length
        body = trimesh.creation.cylinder(radius=radius, height=body_h, sections=24)
        neck = trimesh.creation.cylinder(radius=0.4 * radius, height=neck_h, sections=16)
        neck.apply_translation([0.0, 0.0, body_h / 2 + neck_h / 2])
        return [body, neck]
    if spec.kind == 'blob':
        rng = np.random.default_rng(spec.shape_seed)
        dirs = rng.normal(size=(24, 3))
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        pts = dirs * (np.array(d) / 2) * rng.uniform(0.7, 1.0, size=(24, 1))
        return [trimesh.convex.convex_hull(pts)]
    raise ValueError(f'expected a generated kind in {GENERATED_KINDS}, got {spec.kind!r}')


def object_parts(spec: ObjectSpec) -> list[trimesh.Trimesh]:
    """Convex parts of the object, centred on its centre of mass and scaled to ``size``.

    Returns
    -------
    list of trimesh.Trimesh
        Parts in the object frame (origin = centre of mass), metres; fresh copies
        the caller may transform.
    """
    return [part.copy() for part in _cached_parts(check_spec(spec))]


@functools.lru_cache(maxsize=2048)
def _cached_parts(spec: ObjectSpec) -> tuple:
    """:func:`object_parts` without copies (specs are frozen, so results are reusable)."""
    if spec.kind == 'urdf':
        raw = trimesh.load(random_urdf_obj_path(spec.index), force='mesh')
        vertices = np.asarray(raw.vertices, dtype=np.float64)
        finite = int(np.isfinite(vertices).all(axis=1).sum())
        if finite < 4 or finite < len(vertices):
            # random_urdfs/168 ships every vertex as nan: a heap that draws it cannot be
            # built (a study discards the attempt, a clutter round records the error).
            raise ValueError(f'random_urdfs/{spec.index:03d}: its mesh loads with {finite} '
                             f'finite vertices of {len(vertices)}; the object cannot be '
                             f'built')
        parts = [raw.convex_hull]
    else:
        parts = generated_parts(spec)
    whole = trimesh.util.concatenate(parts)
    scale = spec.size / float(np.max(whole.extents))
    centre = whole.center_mass if whole.is_volume else whole.centroid
    out = []
    for part in parts:
        part = part.copy()
        part.apply_translation(-centre)
        part.apply_scale(scale)
        out.append(part)
    return tuple(out)


def object_mesh(spec: ObjectSpec) -> trimesh.Trimesh:
    """The whole object as one mesh (object frame, metres)."""
    return trimesh.util.concatenate(object_parts(spec))


def mass_properties(spec: ObjectSpec, params: ObjectParams) -> tuple[float, NDArray]:
    """Mass (kg) and (3, 3) inertia tensor about the centre of mass (kg m^2)."""
    mesh = object_mesh(spec)
    volume = float(sum(p.volume for p in object_parts(spec)))
    mass = float(np.clip(params.density * volume, *params.mass_range))
    inertia = np.asarray(mesh.moment_inertia, dtype=np.float64) * (mass / max(mesh.mass, 1e-12))
    inertia = np.diag(np.maximum(np.diag(inertia), 1e-8))
    return mass, inertia


def spec_key(spec: ObjectSpec, params: ObjectParams) -> str:
    """Stable short hash naming the cached files of an object."""
    text = json.dumps([spec.to_dict(), params.density, list(params.mass_range)],
                      sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def _write_atomic(path: str, text: str) -> None:
    tmp = f'{path}.{os.getpid()}.tmp'
    with open(tmp, 'w') as f:
        f.write(text)
    os.replace(tmp, path)


def write_object_urdf(spec: ObjectSpec, params: ObjectParams, cache_dir: str) -> str:
    """Write the object's part OBJs and URDF into ``cache_dir``; return the URDF path.

    Existing files with the same key are reused (they are a pure function of the spec).
    """
    os.makedirs(cache_dir, exist_ok=True)
    key = spec_key(spec, params)
    rgba = [0.3 + 0.6 * int(key[i:i + 2], 16) / 255 for i in (0, 2, 4)] + [1.0]
    urdf = os.path.join(cache_dir, f'obj_{key}.urdf')
    if os.path.exists(urdf):
        return urdf
    mass, inertia = mass_properties(spec, params)
    geoms = []
    for i, part in enumerate(object_parts(spec)):
        name = f'obj_{key}_{i}.obj'
        _write_atomic(os.path.join(cache_dir, name),
                      trimesh.exchange.obj.export_obj(part, include_normals=False))
        geom = f'<origin xyz="0 0 0"/><geometry><mesh filename="{name}"/></geometry>'
        geoms.append(f'<visual>{geom}<material name="m"><color rgba="'
                     f'{" ".join(f"{c:.3f}" for c in rgba)}"/></material></visual>'
                     f'<collision>{geom}</collision>')
    ixx, iyy, izz = np.diag(inertia)
    text = (f'<?xml version="1.0"?><robot name="obj_{key}"><link name="base">'
            f'<inertial><origin xyz="0 0 0"/><mass value="{mass:.6g}"/>'
            f'<inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" '
            f'izz="{izz:.6g}"/></inertial>{"".join(geoms)}</link></robot>')
    _write_atomic(urdf, text)
    return urdf
