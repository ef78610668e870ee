"""Adapter from the simulated heap to grasp_quality: ground-truth Q_j*, Q_s*, Q_o* and metrics.

The study measures everything with the ground truth, as the paper does: the meshes,
poses, masses and centres of mass of the objects in the bin frame, evaluated by
``grasp_quality`` (Dex-Net 2.0 style parallel jaws, Dex-Net 3.0 style suction), and the
four metrics of Section IV from ``grasp_quality.metrics``. Every evaluation is seeded
by an explicit key so that the same heap state gives the same numbers in any process.
"""

from dataclasses import asdict, dataclass
import math

import numpy as np


@dataclass(frozen=True)
class GraspQuality:
    """Best ground-truth grasp qualities of a heap state.

    Attributes
    ----------
    parallel_jaw : float
        Q_j*, in [0, 1].
    suction : float
        Q_s*, in [0, 1].
    overall : float
        Q_o* = max(Q_j*, Q_s*).
    best_object : int
        Object id of the best grasp overall (-1 when there is none).
    best_kind : str
        'parallel_jaw', 'suction' or ''.
    """

    parallel_jaw: float
    suction: float
    overall: float
    best_object: int = -1
    best_kind: str = ''

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> 'GraspQuality':
        """Inverse of :meth:`to_dict`."""
        return cls(float(data['parallel_jaw']), float(data['suction']), float(data['overall']),
                   int(data['best_object']), str(data['best_kind']))


def evaluate_state_quality(cell, config, key) -> GraspQuality:
    """Ground-truth grasp quality of the cell's current heap.

    Parameters
    ----------
    cell : push_sim.sim_cell.SimCell
    config : StudyConfig
        ``grasps_per_object`` and ``quality_samples`` are used.
    key : int or sequence of int
        Seed of the evaluation's generator.
    """
    return evaluate_objects(cell.ground_truth(with_touches=False), cell.config.bin.size,
                            config, key)


def quality_params(config):
    """grasp_quality settings of the study (grasps per object, perturbation samples, and
    ``quality_uncertainty`` when set)."""
    from grasp_quality.evaluate import QualityParams
    from grasp_quality.grippers import Uncertainty
    extra = ({'uncertainty': Uncertainty(*config.quality_uncertainty)}
             if config.quality_uncertainty else {})
    return QualityParams(grasps_per_object=int(config.grasps_per_object),
                         num_samples=int(config.quality_samples), **extra)


def mesh_objects(objects: list) -> list:
    """``grasp_quality.scene.MeshObject`` of each ground-truth object: its bin-frame mesh,
    an identity pose, its simulated mass and centre of mass."""
    from grasp_quality.scene import MeshObject
    return [MeshObject(mesh=o.mesh, pose=np.eye(4), mass=float(o.mass),
                       center_of_mass=np.asarray(o.com, dtype=np.float64),
                       object_id=int(o.id)) for o in objects]


def evaluate_objects(objects: list, bin_size, config, key) -> GraspQuality:
    """Ground-truth grasp quality of ``objects`` (``heap.GroundTruthObject`` list).

    Each object is handed to ``grasp_quality.evaluate.evaluate_mesh_scene`` with its
    bin-frame mesh, an identity pose, its simulated mass and its centre of mass (the
    sim's object frame origin), so the suction wrench test sees the true gravity
    wrench.
    """
    from grasp_quality.evaluate import evaluate_mesh_scene
    result = evaluate_mesh_scene(mesh_objects(objects), tuple(bin_size), quality_params(config),
                                 np.random.default_rng(key))
    best = result.best_grasps[0] if result.best_grasps else None
    return GraspQuality(_finite(result.q_jaw), _finite(result.q_suction),
                        _finite(result.q_overall), -1 if best is None else int(best.object_id),
                        '' if best is None else str(best.kind))


def centroids_of(objects: list) -> np.ndarray:
    """(n, 3) centres of mass of ground-truth objects, bin frame."""
    return np.array([o.com for o in objects], dtype=np.float64).reshape(-1, 3)


def separation(objects: list, bin_size) -> float:
    """Mean object separation D of Section IV over the objects' centres of mass, metres."""
    from grasp_quality.metrics import mean_object_separation
    return float(mean_object_separation(centroids_of(objects), tuple(bin_size)))


def push_metrics(before_objects: list, after_objects: list, before: GraspQuality,
                 after: GraspQuality, bin_size) -> dict:
    """The four metrics of Section IV (``grasp_quality.metrics``), keyed by column name.

    Separation from the centres of mass in 3-D (the paper's centroids); quality gains
    Q*_1 - Q*_0 for each gripper and overall.
    """
    from grasp_quality.metrics import quality_gain, separation_gain
    return {'separation_gain': separation_gain(separation(before_objects, bin_size),
                                               separation(after_objects, bin_size)),
            'parallel_jaw_gain': quality_gain(before.parallel_jaw, after.parallel_jaw),
            'suction_gain': quality_gain(before.suction, after.suction),
            'overall_gain': quality_gain(before.overall, after.overall)}


def _finite(x: float) -> float:
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f'expected a finite quality, got {x}')
    return x
