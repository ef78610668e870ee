"""The simulated cell behind driver_node ``mode:=sim`` (no rclpy).

:class:`SimExecutor` owns a :class:`~push_sim.sim_cell.SimCell` and does what
the node's callbacks need, under one lock: load a heap by seed or from a HeapState
file, render a frame (or give the last one again while the heap has not moved, so a
client re-capturing a lost best-effort cloud gets the same numbers), execute a push or
a grasp (a picked object is placed at the place point, outside the bin: it leaves the
world and is listed in :attr:`SimExecutor.placed`, the output area), report the heap.
"""

from dataclasses import dataclass
import json
import pathlib
import threading
from typing import Callable, Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.frames import matrix_from_pose, transform_points
from push_sim.grasp_execution import execute_grasp, GraspExecParams, GraspOutcome
from push_sim.heap import HeapState
from push_sim.sim_cell import PushResult, SimCell, SimConfig


@dataclass(frozen=True)
class SimFrame:
    """One render and the ground truth of the same instant.

    Attributes
    ----------
    points : (h, w, 3) float32
        Sensor frame, metres, NaN for no return.
    ids : (h, w) int
        Object id per pixel (-1 none).
    rgb : (h, w, 3) uint8
    truth : list of GroundTruthObject
    visible : dict
        Object id -> (k, 3) float64 visible surface points, bin frame.
    """

    points: NDArray[np.float32]
    ids: NDArray
    rgb: NDArray[np.uint8]
    truth: list
    visible: dict


class SimExecutor:
    """Heap loading, rendering and pushing on one simulated cell (thread-safe)."""

    def __init__(self, config: SimConfig):
        self.cell = SimCell(config)
        self.lock = threading.Lock()
        self._last_frame: Optional[SimFrame] = None
        #: (object id, place point (3,) bin frame) of every object placed since the last
        #: heap load, in order; they rest in ``cell.output``. Not in the heap, the truth
        #: or the camera.
        self.placed: list[tuple[int, tuple]] = []

    @property
    def has_heap(self) -> bool:
        return self.cell.has_heap

    @property
    def camera(self):
        return self.cell.config.camera

    def load_heap(self, seed: int, n_objects: int) -> tuple[str, str]:
        """Drop and settle heap ``seed``; returns (message, heap state JSON).

        Raises
        ------
        ValueError
            On a bad seed or object count.
        """
        with self.lock:
            self._last_frame = None
            state = self.cell.load_heap(seed, n_objects)
            self.placed = []
        return f'heap seed {seed}: {len(state.objects)} objects settled', state.to_json()

    def load_heap_file(self, path: str) -> tuple[str, str]:
        """Rebuild the heap saved in ``path``; returns (message, heap state JSON).

        ``path`` holds a :class:`~push_sim.heap.HeapState` JSON, or a document
        with it under ``'state'`` (as ``scripts/demo_heaps/heap_*.json``). The objects are
        placed exactly at the saved poses (no settling: the file is a settled heap).

        Raises
        ------
        ValueError
            On a missing or unreadable file, or a state that does not fit this bin.
        """
        state = read_heap_file(path)
        with self.lock:
            self._last_frame = None
            self.cell.restore(state)
            self.placed = []
            text = self.cell.state().to_json()
        return f'heap file {path}: {len(state.objects)} objects', text

    def state_json(self) -> str:
        with self.lock:
            return self.cell.state().to_json()

    def frame(self, reuse: bool = False) -> Optional[SimFrame]:
        """A new render, or with ``reuse`` the last one since the heap last changed.

        None when no heap is loaded.
        """
        with self.lock:
            if not self.cell.has_heap:
                return None
            if reuse and self._last_frame is not None:
                return self._last_frame
            points, ids = self.cell.render()
            truth = self.cell.ground_truth()
            bin_T_sensor = matrix_from_pose(self.camera.sensor_to_bin)
            visible = {o.id: transform_points(bin_T_sensor,
                                              points[ids == o.id].astype(np.float64))
                       for o in truth}
            self._last_frame = SimFrame(points, ids, self.cell.last_rgb, truth, visible)
            return self._last_frame

    def execute_push(self, start: ArrayLike, end: ArrayLike,
                     feedback: Optional[Callable] = None,
                     should_cancel: Optional[Callable[[], bool]] = None) -> PushResult:
        """Execute one push (bin frame); see :meth:`SimCell.execute_push`."""
        with self.lock:
            self._last_frame = None
            return self.cell.execute_push(start, end, feedback=feedback,
                                          should_cancel=should_cancel)

    def plan_grasp(self, kind: str, position: ArrayLike, orientation: ArrayLike,
                   width: float, place_pose: Optional[ArrayLike] = None):
        """The grasp's plan on the YuMi model from home (:meth:`SimCell.plan_grasp`), as
        the real driver plans it; raises GraspRefused (a ValueError) when no arm
        reaches it. Nothing moves."""
        with self.lock:
            return self.cell.plan_grasp(kind, position, orientation, width, place_pose)

    def execute_grasp(self, kind: str, position: ArrayLike, orientation: ArrayLike,
                      width: float, params: Optional[GraspExecParams] = None,
                      feedback: Optional[Callable] = None,
                      should_cancel: Optional[Callable[[], bool]] = None,
                      place: Optional[ArrayLike] = None) -> GraspOutcome:
        """Execute one grasp (bin frame) on whatever object the gripper meets; with
        ``place`` (bin frame) a picked object is carried there and released into the
        output area (:attr:`placed`); one that falls off on the way fails the grasp.

        The grasp's object id is not used: grasps planned on an observed cloud carry
        segmentation cluster ids, not the simulator's. The heap counts as changed after
        every grasp (the next frame is a new render). See
        :func:`~push_sim.grasp_execution.execute_grasp`.

        Raises
        ------
        ValueError
            A bad grasp or no heap loaded; nothing moved.
        """
        with self.lock:
            self._last_frame = None
            outcome = execute_grasp(self.cell, kind, position, orientation, width, None,
                                    params=params, feedback=feedback,
                                    should_cancel=should_cancel, place=place)
            if outcome.placed_at is not None:
                self.placed.append((outcome.object_id, outcome.placed_at))
            return outcome

    def close(self) -> None:
        self.cell.close()


def read_heap_file(path: str) -> HeapState:
    """The HeapState in ``path`` (bare, or under a ``'state'`` key).

    Raises
    ------
    ValueError
        Naming the file and what is wrong with it.
    """
    try:
        data = json.loads(pathlib.Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f'expected a readable heap JSON file, got {path!r}: {exc}') from None
    if isinstance(data, dict) and isinstance(data.get('state'), dict):
        data = data['state']
    try:
        return HeapState.from_dict(data)
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f'expected a HeapState in {path!r}, got {type(exc).__name__}: '
                         f'{exc}') from None
