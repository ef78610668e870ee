"""Settings of the simulation study, one frozen dataclass shared by every stage.

A study is fully determined by a :class:`StudyConfig` and the master seed: heap i
gets the seed ``SeedSequence(seed, spawn_key=(i,))`` (see ``runner.heap_tasks``), so
heap i is the same heap whatever ``--heaps``, ``--workers`` or ``--ray`` are.
"""

from dataclasses import asdict, dataclass
import hashlib
import json

from push_planner.registry import installed_policies

PAPER_POLICIES = ('quasi_random', 'boundary_shear', 'free_space', 'max_clearance',
                  'cluster_diffusion')
INPUTS = ('state', 'cloud')
#: How the simulated cell sees and grasps in the grasp calibration and the cell-cycle
#: study: scans fused per frame (the PhoXi's ScanMultiplier, the sim driver's
#: ``scan_multiplier``), and the grasp execution error, m per axis and rad (rotation
#: vector): hand-eye and robot errors of a PhoXi + YuMi cell, of the order of 1-3 mm
#: [ours].
CELL_SCAN_MULTIPLIER = 3
CELL_GRASP_ERROR = (0.002, 0.02)


def registered_policies() -> list[str]:
    """Names of every installed policy (push_planner's registry: entry points), sorted."""
    return installed_policies()


@dataclass(frozen=True)
class StudyConfig:
    """Everything that changes the numbers of a study (Algorithm 1 and the rollouts).

    Attributes
    ----------
    policies : tuple of str
        Push policies run on every heap (names of installed policies,
        :func:`registered_policies`).
    input : str
        'state' (plan on ground-truth objects) or 'cloud' (render the simulated depth
        cloud, segment it with push_perception, plan on the segmented objects).
    n_objects_range : tuple of 2 int
        Heap size drawn uniformly in this inclusive range (Algorithm 1, line 1).
    quality_threshold : float
        Algorithm 1 stops grasping and saves the heap as a pushing scenario once the
        best ground-truth grasp quality Q_o* falls below this.
    max_grasp_failures : int
        ... or once this many grasps in a row failed.
    max_grasps : int
        Cap on grasp attempts per heap (safety; the heap is then discarded).
    min_objects : int
        Scenarios with fewer objects left are discarded (the heap was cleared) and the
        heap is redrawn with the next attempt seed.
    max_attempts : int
        Redraws per heap before the heap is reported as failed.
    camera_jitter : tuple of 2 float
        Camera pose sampling of Algorithm 1: position offset (m, uniform per axis) and
        tilt (rad, uniform about x and y) around the cell's default top-down pose.
    grasps_per_object : int
        Grasp samples per object for the ground-truth quality (Dex-Net: 100).
    quality_samples : int
        Perturbation samples of the robust quality.
    push_length : float
        Push length, metres.
    render_size : tuple of 2 int
        Width and height of the simulated depth image for ``input='cloud'``.
    push_speed, approach_speed : float
        Cartesian speeds of the simulated YuMi (m/s) during the push and the vertical
        approach/retract (``CellLayout``; the driver's defaults are 0.05 and 0.1).
    joint_speed_scale : float
        Fraction of the YuMi joint speed limits used by the joint moves.
    excluded_kinds : tuple of str
        Object kinds of push_sim.objects never drawn. Default: 'bottle', the
        only non-convex kind, excluded when grasp_quality's non-convex ray casts still
        needed rtree; kept so the committed studies' heaps stay the same (grasp_quality
        now casts rays on non-convex meshes itself).
    quality_uncertainty : tuple of 6 float
        The quality model's noise (``grasp_quality.grippers.Uncertainty`` fields in
        order: grasp translation, grasp rotation, object translation, object rotation,
        friction sd, centre-of-mass translation); empty (the default): grasp_quality's
        defaults. Set by the calibration's fit phase (the pre-calibration values) and
        for sensitivity analyses.
    """

    policies: tuple = PAPER_POLICIES
    input: str = 'state'
    n_objects_range: tuple = (6, 12)
    quality_threshold: float = 0.5
    max_grasp_failures: int = 3
    max_grasps: int = 30
    min_objects: int = 2
    max_attempts: int = 8
    camera_jitter: tuple = (0.01, 0.03)
    grasps_per_object: int = 100
    quality_samples: int = 32
    push_length: float = 0.10
    render_size: tuple = (320, 240)
    push_speed: float = 0.1
    approach_speed: float = 0.2
    joint_speed_scale: float = 1.0
    excluded_kinds: tuple = ('bottle',)
    quality_uncertainty: tuple = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, 'policies', tuple(str(p) for p in self.policies))
        object.__setattr__(self, 'n_objects_range', tuple(int(n) for n in self.n_objects_range))
        object.__setattr__(self, 'camera_jitter', tuple(float(v) for v in self.camera_jitter))
        object.__setattr__(self, 'render_size', tuple(int(v) for v in self.render_size))
        object.__setattr__(self, 'excluded_kinds', tuple(str(k) for k in self.excluded_kinds))
        object.__setattr__(self, 'quality_uncertainty',
                           tuple(float(v) for v in self.quality_uncertainty))
        if len(self.quality_uncertainty) not in (0, 6):
            raise ValueError(f'expected quality_uncertainty empty or 6 floats, got '
                             f'{list(self.quality_uncertainty)}')
        if not self.policies or len(set(self.policies)) != len(self.policies):
            raise ValueError(f'expected a non-empty list of distinct policies, '
                             f'got {list(self.policies)}')
        if self.input not in INPUTS:
            raise ValueError(f'expected input one of {INPUTS}, got {self.input!r}')
        lo, hi = self.n_objects_range if len(self.n_objects_range) == 2 else (0, -1)
        if not 1 <= lo <= hi:
            raise ValueError(f'expected n_objects_range (lo, hi) with 1 <= lo <= hi, '
                             f'got {self.n_objects_range}')
        if not 0.0 < self.quality_threshold <= 1.0:
            raise ValueError(f'expected quality_threshold in (0, 1], '
                             f'got {self.quality_threshold}')
        for name in ('max_grasp_failures', 'max_grasps', 'min_objects', 'max_attempts',
                     'grasps_per_object', 'quality_samples'):
            if int(getattr(self, name)) < 1:
                raise ValueError(f'expected {name} >= 1, got {getattr(self, name)}')
        if self.push_length <= 0:
            raise ValueError(f'expected push_length > 0, got {self.push_length}')

    def sim_key(self) -> tuple:
        """The settings that change the simulated cell (one cell per key and process)."""
        return (self.push_speed, self.approach_speed, self.joint_speed_scale,
                self.excluded_kinds)

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return json.loads(json.dumps(asdict(self)))

    @classmethod
    def from_dict(cls, data: dict) -> 'StudyConfig':
        """Inverse of :meth:`to_dict`."""
        return cls(**data)

    def digest(self) -> str:
        """Short stable hash of the settings (resume refuses a different one)."""
        return hashlib.sha1(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:12]
