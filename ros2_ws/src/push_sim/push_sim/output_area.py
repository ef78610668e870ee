"""The output area: a low tray beside the bin where placed objects come to rest.

::

    area = OutputArea(place, BinParams(), friction)   # its own pybullet world
    area.contains(pose)                               # inside the tray's interior?
    area.objects()                                    # {object id: pose}, bin frame

A grasp executed with a place point (driver_node's ``place_pose``) carries the held
object here and releases it (:mod:`push_sim.grasp_place`). The tray lives in a pybullet
world of its own, with the bin's walls and the table (static, so the carry can hit
them) but not the heap: objects in the output area can never touch, push or reorder
the bin's objects, and the bin's world is stepped exactly as when a picked object is
simply taken out of it (the same calls in the same order, so the same bits). The bin
camera sees it (:meth:`~push_sim.sim_cell.SimCell.render` merges this world's view
with the bin's, nearest surface first): at the default place pose the tray is inside
the simulated camera's view (its interior spans 0.18 to 0.33 m beyond the bin centre
along -y, the view reaches 0.28 m at the floor), as a real PhoXi above the bin would
see an output bin there. The segmentation's bin crop keeps it out of the scene
(``test_output_area.py`` segments a frame of a placed object and finds nothing).

The tray's near wall stands ``gap`` outside the bin's outer wall on the side the place
point is beyond (the side it is farthest beyond), its long side along that wall, centred
on the place point along the wall; the place point must lie over its interior.
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_sim import bin_world
from push_sim.bin_world import BinParams
import pybullet


@dataclass(frozen=True)
class OutputAreaParams:
    """Geometry of the output tray, metres.

    Attributes
    ----------
    size : tuple of 3 float
        Inner length along the bin wall it stands by, inner depth away from it, wall
        height.
    wall_thickness : float
    gap : float
        Between the bin's outer wall and the tray's.
    """

    size: tuple = (0.30, 0.15, 0.06)
    wall_thickness: float = 0.01
    gap: float = 0.01

    def __post_init__(self):
        values = [*self.size, self.wall_thickness, self.gap]
        if len(self.size) != 3 or not all(np.isfinite(v) and v > 0 for v in values):
            raise ValueError(f'expected an output tray size of 3 positive numbers and a '
                             f'positive wall and gap, got {self}')


def tray_box(place: ArrayLike, bin_params: BinParams,
             params: OutputAreaParams) -> tuple[NDArray, NDArray]:
    """(centre (2,), inner half extents (2,)) of the tray's interior, bin frame.

    Raises
    ------
    ValueError
        If ``place`` is not beyond a bin wall by the tray's near wall, or the place
        point does not lie over the tray's interior.
    """
    place = np.asarray(place, dtype=np.float64)
    half_bin = 0.5 * np.asarray(bin_params.size[:2], dtype=np.float64)
    beyond = np.abs(place[:2]) - half_bin
    axis = int(np.argmax(beyond))              # 0: beyond an x wall, 1: a y wall
    sign = 1.0 if place[axis] >= 0 else -1.0
    near = half_bin[axis] + bin_params.wall_thickness + params.gap + params.wall_thickness
    centre, half = place[:2].copy(), np.zeros(2)
    centre[axis] = sign * (near + 0.5 * params.size[1])
    half[axis], half[1 - axis] = 0.5 * params.size[1], 0.5 * params.size[0]
    if np.any(np.abs(place[:2] - centre) > half):
        raise ValueError(f'expected a place point over the output tray, got '
                         f'{np.round(place, 4).tolist()}: the tray stands '
                         f'{near:.3f}..{near + params.size[1]:.3f} m from the bin centre '
                         f"along {'xy'[axis]} (bin frame)")
    return centre, half


class OutputArea:
    """The output tray beside the bin, in a pybullet world of its own (see the module
    docstring).

    Parameters
    ----------
    place : (3,) float
        The place point (bin frame) the tray is built under.
    bin_params : BinParams
        The cell's bin: the same walls, table and physics settings.
    friction : float
        Lateral friction of the tray (the heap's).
    params : OutputAreaParams, optional
    """

    def __init__(self, place: ArrayLike, bin_params: BinParams, friction: float,
                 params: OutputAreaParams | None = None):
        self.params = params or OutputAreaParams()
        self.place = tuple(float(v) for v in np.asarray(place, dtype=np.float64))
        self.centre, self.half = tray_box(self.place, bin_params, self.params)
        self.bin_params = bin_params
        self.client = bin_world.connect()
        bin_world.reset_world(self.client, bin_params)
        bin_world.create_bin(self.client, bin_params, friction)
        self.tray = self._create_tray(friction)
        #: Object id -> pybullet body (in :attr:`client`) of the objects in the tray.
        self.bodies: dict[int, int] = {}

    def _create_tray(self, friction: float) -> int:
        t = self.params.wall_thickness
        size = (2.0 * self.half[0], 2.0 * self.half[1], self.params.size[2])
        boxes = bin_world.bin_boxes(size, t)
        offset = np.array([self.centre[0], self.centre[1], 0.0])
        half = [b[0].tolist() for b in boxes]
        centres = [(b[1] + offset).tolist() for b in boxes]
        col = pybullet.createCollisionShapeArray(
            [pybullet.GEOM_BOX] * len(boxes), halfExtents=half,
            collisionFramePositions=centres, physicsClientId=self.client)
        vis = pybullet.createVisualShapeArray(
            [pybullet.GEOM_BOX] * len(boxes), halfExtents=half, visualFramePositions=centres,
            rgbaColors=[[0.3, 0.45, 0.7, 1.0]] * len(boxes), physicsClientId=self.client)
        body = pybullet.createMultiBody(0.0, col, vis, physicsClientId=self.client)
        pybullet.changeDynamics(body, -1, lateralFriction=friction,
                                physicsClientId=self.client)
        return body

    def contains(self, pose: ArrayLike) -> bool:
        """Whether a centre of mass lies inside the tray's interior (as ``heap.in_bin``)."""
        p = np.asarray(pose, dtype=np.float64)[:3]
        return bool(np.all(np.abs(p[:2] - self.centre) <= self.half + 0.005)
                    and -0.005 <= p[2])

    def objects(self) -> dict:
        """Object id -> (7,) pose (bin frame) of every object resting in the tray."""
        out = {}
        for obj_id, body in sorted(self.bodies.items()):
            pos, quat = pybullet.getBasePositionAndOrientation(body,
                                                               physicsClientId=self.client)
            out[obj_id] = np.array(list(pos) + list(quat))
        return out

    def close(self) -> None:
        if pybullet.isConnected(self.client):
            pybullet.disconnect(self.client)


__all__ = ['OutputArea', 'OutputAreaParams', 'tray_box']
