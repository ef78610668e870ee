"""The bin world: a pybullet DIRECT client with the project's own bin and a table.

The pybullet world frame *is* the bin frame of docs/CONVENTIONS.md: origin at the
centre of the bin floor (inner surface), z up, x along the bin length. The bin is
built from five boxes with the cell's inner dimensions, so its inner floor is exactly
z = 0 (pybullet_data's traybox has slanted walls and a collision floor 1 cm above its
visual floor, a poor match for the real bin).
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.constants import DEFAULT_BIN_SIZE
from push_core.validation import check_bin_size
import pybullet

GRAVITY = 9.81


@dataclass(frozen=True)
class BinParams:
    """Bin geometry and the per-heap friction range.

    Attributes
    ----------
    size : tuple of 3 float
        Inner length (x), width (y), wall height (z), metres.
    wall_thickness : float
        Wall and floor thickness, metres.
    friction_range : tuple of 2 float
        Lateral friction coefficient sampled uniformly per heap (objects and bin).
    time_step : float
        Physics step, seconds.
    solver_iterations : int
        pybullet constraint solver iterations.
    """

    size: tuple = DEFAULT_BIN_SIZE
    wall_thickness: float = 0.01
    friction_range: tuple = (0.4, 0.8)
    time_step: float = 1.0 / 240.0
    solver_iterations: int = 50


def connect() -> int:
    """Open a headless pybullet client and return its id."""
    return pybullet.connect(pybullet.DIRECT)


def reset_world(client: int, params: BinParams) -> None:
    """Clear the client and set gravity, time step and solver settings."""
    pybullet.resetSimulation(physicsClientId=client)
    pybullet.setGravity(0.0, 0.0, -GRAVITY, physicsClientId=client)
    pybullet.setPhysicsEngineParameter(
        fixedTimeStep=params.time_step, numSolverIterations=params.solver_iterations,
        deterministicOverlappingPairs=1, physicsClientId=client)


def bin_boxes(size: ArrayLike, wall: float) -> list[tuple[NDArray, NDArray]]:
    """Half extents and centres (bin frame) of the floor and four walls.

    Returns
    -------
    list of ((3,) half extents, (3,) centre), metres
        Floor first, then walls at -x, +x, -y, +y. Inner faces at x = +-L/2,
        y = +-W/2, floor top at z = 0.
    """
    length, width, height = check_bin_size(size)
    t = float(wall)
    if t <= 0:
        raise ValueError(f'expected wall thickness > 0, got {wall!r}')
    outer_l, outer_w = length + 2 * t, width + 2 * t
    boxes = [(np.array([outer_l / 2, outer_w / 2, t / 2]), np.array([0.0, 0.0, -t / 2]))]
    for sign in (-1.0, 1.0):
        boxes.append((np.array([t / 2, outer_w / 2, height / 2]),
                      np.array([sign * (length / 2 + t / 2), 0.0, height / 2])))
    for sign in (-1.0, 1.0):
        boxes.append((np.array([length / 2, t / 2, height / 2]),
                      np.array([0.0, sign * (width / 2 + t / 2), height / 2])))
    return boxes


def create_bin(client: int, params: BinParams, friction: float) -> int:
    """Add the static bin (one multi-shape body) and the table under it.

    Returns
    -------
    int
        The bin's pybullet body id.
    """
    boxes = bin_boxes(params.size, params.wall_thickness)
    col = pybullet.createCollisionShapeArray(
        [pybullet.GEOM_BOX] * len(boxes), halfExtents=[b[0].tolist() for b in boxes],
        collisionFramePositions=[b[1].tolist() for b in boxes], physicsClientId=client)
    vis = pybullet.createVisualShapeArray(
        [pybullet.GEOM_BOX] * len(boxes), halfExtents=[b[0].tolist() for b in boxes],
        visualFramePositions=[b[1].tolist() for b in boxes],
        rgbaColors=[[0.55, 0.6, 0.65, 1.0]] * len(boxes), physicsClientId=client)
    body = pybullet.createMultiBody(0.0, col, vis, physicsClientId=client)
    pybullet.changeDynamics(body, -1, lateralFriction=friction, physicsClientId=client)
    table_half = [1.0, 1.0, 0.01]
    table_z = -params.wall_thickness - table_half[2]
    tcol = pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=table_half,
                                         physicsClientId=client)
    tvis = pybullet.createVisualShape(pybullet.GEOM_BOX, halfExtents=table_half,
                                      rgbaColor=[0.8, 0.75, 0.65, 1.0], physicsClientId=client)
    pybullet.createMultiBody(0.0, tcol, tvis, basePosition=[0.0, 0.0, table_z],
                             physicsClientId=client)
    return body


def sample_friction(rng: np.random.Generator, params: BinParams) -> float:
    """Draw the heap's lateral friction coefficient from ``params.friction_range``."""
    lo, hi = params.friction_range
    if not 0.0 <= lo <= hi:
        raise ValueError(f'expected 0 <= friction_range[0] <= friction_range[1], got {lo}, {hi}')
    return float(rng.uniform(lo, hi))
