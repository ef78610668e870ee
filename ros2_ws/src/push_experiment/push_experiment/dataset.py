"""Algorithm 1 of Danielczuk et al. (CASE 2018): pushing scenarios from grasping heaps.

For one heap attempt, seeded by ``attempt_seed(heap_seed, attempt)``:

1. sample the heap size N (uniform in ``StudyConfig.n_objects_range``), the camera pose
   (small offset and tilt around the cell's top-down pose), and a sim seed from which
   ``SimCell.load_heap`` draws the friction, the N objects and their drop poses; drop
   and settle;
2. evaluate the ground-truth grasps (Q_j*, Q_s*, Q_o* = max); while Q_o* is at least
   ``quality_threshold``, execute the best grasp. Execution is *probabilistic*, not
   physical: success is drawn with probability Q_o* from the attempt's seeded
   generator (the robust quality is by definition that probability); on success the
   grasped object is removed and the remaining objects settle, on failure nothing
   moves;
3. when Q_o* falls below the threshold, or ``max_grasp_failures`` grasps in a row
   failed, save the heap state (objects, poses, friction) as the pushing scenario.

An attempt that ends with fewer than ``min_objects`` objects (the heap was cleared),
needs more than ``max_grasps`` grasps, or draws an object the sim cannot build
(``load_heap`` raises ValueError) is discarded and the next attempt seed is
tried, up to ``max_attempts``. The saved :class:`HeapState` restores exactly with
``SimCell.restore`` (same objects, same poses; no stepping).
"""

from dataclasses import dataclass, field

import numpy as np
from push_experiment.config import StudyConfig
from push_experiment.quality import evaluate_state_quality, GraspQuality
from push_sim import heap as sim_heap
from push_sim.camera import DEFAULT_SENSOR_TO_BIN
from push_sim.heap import HeapState
from scipy.spatial.transform import Rotation


@dataclass
class Scenario:
    """A saved pushing scenario (the output of Algorithm 1 for one heap).

    Attributes
    ----------
    heap_id : int
    seed : int
        The heap task's seed (``runner.heap_seed``).
    attempt : int
        Which attempt produced it (0 unless earlier ones were discarded).
    state : HeapState
        The heap to push, restorable exactly.
    camera_pose : tuple of 7 float
        Sampled ``sensor_to_bin`` of the heap (used by ``input='cloud'``).
    quality : GraspQuality
        Ground-truth Q_j*, Q_s*, Q_o* of ``state``.
    grasps : int
        Grasps executed (drawn) before saving.
    removed : int
        Objects removed by successful grasps.
    stop_reason : str
        'quality' (Q_o* below the threshold) or 'failures' (n failures in a row).
    """

    heap_id: int
    seed: int
    attempt: int
    state: HeapState
    camera_pose: tuple
    quality: GraspQuality
    grasps: int = 0
    removed: int = 0
    stop_reason: str = ''
    history: list = field(default_factory=list)

    @property
    def quality_key(self) -> list:
        """Seed key of the evaluation that produced :attr:`quality` (Algorithm 1's last).

        Rollouts evaluate the heap after a push with this same key (common random
        numbers): grasp_quality gives each object its own stream, so an object that
        did not move keeps its sampled grasps and perturbations, and a gain measures
        what the push changed rather than sampling noise.
        """
        return [attempt_seed(self.seed, self.attempt), self.grasps]

    def to_dict(self) -> dict:
        """JSON-ready dictionary (round-trips through :meth:`from_dict`)."""
        return {'heap_id': self.heap_id, 'seed': self.seed, 'attempt': self.attempt,
                'state': self.state.to_dict(), 'camera_pose': list(self.camera_pose),
                'quality': self.quality.to_dict(), 'grasps': self.grasps,
                'removed': self.removed, 'stop_reason': self.stop_reason,
                'history': list(self.history)}

    @classmethod
    def from_dict(cls, data: dict) -> 'Scenario':
        """Inverse of :meth:`to_dict`."""
        return cls(heap_id=int(data['heap_id']), seed=int(data['seed']),
                   attempt=int(data['attempt']), state=HeapState.from_dict(data['state']),
                   camera_pose=tuple(float(v) for v in data['camera_pose']),
                   quality=GraspQuality.from_dict(data['quality']), grasps=int(data['grasps']),
                   removed=int(data['removed']), stop_reason=str(data['stop_reason']),
                   history=list(data.get('history', [])))


def attempt_seed(heap_seed: int, attempt: int) -> int:
    """Seed of attempt ``attempt`` of a heap: SeedSequence(heap_seed, spawn_key=(a,))."""
    ss = np.random.SeedSequence(int(heap_seed), spawn_key=(int(attempt),))
    return int(ss.generate_state(1, dtype=np.uint32)[0])


def sample_camera_pose(rng: np.random.Generator, jitter: tuple) -> tuple:
    """The cell's top-down camera pose, offset by U(-a, a) per axis and tilted U(-b, b).

    Parameters
    ----------
    rng : numpy.random.Generator
    jitter : (offset a in metres, tilt b in radians)

    Returns
    -------
    tuple of 7 float
        ``sensor_to_bin`` [x, y, z, qx, qy, qz, qw].
    """
    offset, tilt = float(jitter[0]), float(jitter[1])
    if offset < 0 or tilt < 0:
        raise ValueError(f'expected non-negative camera jitter, got {jitter}')
    base = np.asarray(DEFAULT_SENSOR_TO_BIN, dtype=np.float64)
    pos = base[:3] + rng.uniform(-offset, offset, 3)
    tilt_rot = Rotation.from_euler('xy', rng.uniform(-tilt, tilt, 2))
    quat = (tilt_rot * Rotation.from_quat(base[3:])).as_quat()
    return tuple(float(v) for v in np.concatenate([pos, quat]))


def remove_object(cell, object_id: int) -> None:
    """Remove one object from the cell's heap and let the rest settle.

    Adapter over the sim's public API (SimCell has no remove call): restore the current
    state without the object, then settle with ``heap.settle``.
    """
    state = cell.state()
    keep = [o for o in state.objects if o.id != int(object_id)]
    if len(keep) == len(state.objects):
        raise ValueError(f'expected an object id of the heap {[o.id for o in state.objects]}, '
                         f'got {object_id}')
    cell.restore(HeapState(seed=state.seed, friction=state.friction, bin_size=state.bin_size,
                           objects=keep, settle_time=state.settle_time))
    sim_heap.settle(cell.client, list(cell.bodies.values()), cell.config.heap,
                    cell.config.bin.time_step)


def _grasp_until_stuck(cell, config: StudyConfig, rng: np.random.Generator,
                       quality_seed: int) -> tuple:
    """Steps 2-3 of Algorithm 1 on the loaded heap; (quality, grasps, removed, why, log)."""
    failures, grasps, removed, log = 0, 0, 0, []
    while True:
        if len(cell.bodies) < config.min_objects:
            return None, grasps, removed, 'cleared', log
        quality = evaluate_state_quality(cell, config, [quality_seed, grasps])
        log.append({'n_objects': len(cell.bodies), 'q_overall': quality.overall})
        if quality.overall < config.quality_threshold:
            return quality, grasps, removed, 'quality', log
        if grasps >= config.max_grasps:
            return quality, grasps, removed, 'max_grasps', log
        grasps += 1
        if rng.random() < quality.overall and quality.best_object >= 0:
            remove_object(cell, quality.best_object)
            removed += 1
            failures = 0
        else:
            failures += 1
            if failures >= config.max_grasp_failures:
                return quality, grasps, removed, 'failures', log


def draw_heap(rng: np.random.Generator, config: StudyConfig) -> tuple:
    """Line 1 of Algorithm 1 from an attempt's generator: (heap size N, camera pose,
    sim seed of the drop), drawn in that order."""
    lo, hi = config.n_objects_range
    n_objects = int(rng.integers(lo, hi + 1))
    camera_pose = sample_camera_pose(rng, config.camera_jitter)
    sim_seed = int(rng.integers(0, 2**31 - 1))
    return n_objects, camera_pose, sim_seed


def generate_scenario(heap_id: int, heap_seed: int, config: StudyConfig, cell
                      ) -> tuple:
    """Run Algorithm 1 for one heap, redrawing discarded attempts.

    Parameters
    ----------
    heap_id : int
    heap_seed : int
    config : StudyConfig
    cell : push_sim.sim_cell.SimCell
        Used (and left holding the scenario's heap).

    Returns
    -------
    scenario : Scenario or None
        None when every attempt was discarded.
    attempts : list of dict
        Per attempt: its seed, stop reason, grasps and objects left.
    """
    attempts = []
    for attempt in range(config.max_attempts):
        seed = attempt_seed(heap_seed, attempt)
        rng = np.random.default_rng(seed)
        n_objects, camera_pose, sim_seed = draw_heap(rng, config)
        try:
            cell.load_heap(sim_seed, n_objects)
        except ValueError as err:
            # An object model the sim cannot build (e.g. random_urdfs/168 loads as an
            # empty mesh): discard the attempt like a cleared heap, keep the reason.
            attempts.append({'attempt': attempt, 'seed': seed, 'sim_seed': sim_seed,
                             'n_dropped': n_objects, 'stop_reason': f'load error: {err}',
                             'grasps': 0, 'n_objects': 0})
            continue
        quality, grasps, removed, why, log = _grasp_until_stuck(cell, config, rng, seed)
        attempts.append({'attempt': attempt, 'seed': seed, 'sim_seed': sim_seed,
                         'n_dropped': n_objects, 'stop_reason': why, 'grasps': grasps,
                         'n_objects': len(cell.bodies)})
        if why in ('quality', 'failures'):
            return Scenario(heap_id, int(heap_seed), attempt, cell.state(), camera_pose,
                            quality, grasps, removed, why, log), attempts
    return None, attempts
