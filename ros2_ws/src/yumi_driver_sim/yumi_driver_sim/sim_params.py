"""driver_node's ``mode:=sim`` parameters: the simulated camera and heap (no rclpy).

Declared by the sim node beside :mod:`yumi_driver_sim.driver_params`' common ones.
"""

from dataclasses import dataclass, fields

from push_core.params import check_ranges, replace_known
from push_sim.camera import CameraParams
from push_sim.heap import HeapParams
from push_sim.sim_cell import SimConfig

#: The CameraParams fields that are node parameters (the rest keep their defaults).
CAMERA_PARAM_NAMES = ('width', 'height', 'hfov_deg', 'sensor_to_bin', 'frame_id',
                      'scan_multiplier')
#: Accepted ranges (inclusive) of the numeric camera parameters. ``scan_multiplier``: scans
#: fused into one frame (the PhoXi's CapturingSettings.ScanMultiplier; 1 = one scan); the
#: upper bound keeps a frame's k scans (k x 4 bytes x 3 per pixel) in memory.
CAMERA_RANGES = {'scan_multiplier': (1, 64)}


@dataclass(frozen=True)
class SimParams:
    """``mode:=sim``: the heap, the camera topics and when clouds are published.

    ``publish_rate`` in Hz (0: only on /capture, heap load, push and grasp).
    ``heap_file``: a HeapState JSON (bare or under a ``'state'`` key) that /load_heap
    rebuilds; '' = the seeded heap of ``heap_seed`` and ``n_objects``.
    ``min_goal_time``: wall seconds every goal takes at least, held before its motion
    (cancellable): the simulator runs a motion faster than an arm, and whole-graph tests
    need goals that last to stop, cancel or kill one mid-goal; 0 = as fast as it runs.
    ``refuse_unreachable_grasps``: plan every grasp on the YuMi model from home to
    ``place_pose`` first, as the real driver does, and refuse one no arm reaches (the
    sim's free gripper would execute it); false executes every checked grasp.
    """

    n_objects: int = HeapParams.n_objects
    heap_seed: int = 0
    heap_file: str = ''
    noise: bool = SimConfig.noise
    cloud_topic: str = '/camera/points'
    image_topic: str = '/camera/image'
    publish_image: bool = True
    publish_rate: float = 0.0
    load_heap_on_start: bool = True
    min_goal_time: float = 0.0
    refuse_unreachable_grasps: bool = True


SIM_PARAM_NAMES = tuple(f.name for f in fields(SimParams))


def check_sim_params(params: SimParams) -> SimParams:
    """Raise ValueError on a negative seed or object count, a negative rate, or a
    heap_file that is not a string."""
    for name in ('heap_seed', 'n_objects'):
        value = getattr(params, name)
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ValueError(f'expected {name} a non-negative integer, got {value!r}')
    if not params.publish_rate >= 0:
        raise ValueError(f'expected publish_rate >= 0 Hz, got {params.publish_rate!r}')
    if not 0.0 <= params.min_goal_time <= 60.0:
        raise ValueError(f'expected min_goal_time in [0, 60] s, got {params.min_goal_time!r}')
    if not isinstance(params.heap_file, str):
        raise ValueError(f'expected heap_file a path string, got {params.heap_file!r}')
    return params


def check_camera_params(params: CameraParams) -> CameraParams:
    """Raise ValueError on a camera parameter outside :data:`CAMERA_RANGES`, e.g.
    ``expected scan_multiplier an integer in [1, 64], got 0``."""
    check_ranges(params, CAMERA_RANGES)
    return params


def camera_params_from_values(values: dict, base: CameraParams = CameraParams()
                              ) -> CameraParams:
    """``base`` with the camera entries of ``values`` (:data:`CAMERA_PARAM_NAMES`),
    validated."""
    return check_camera_params(replace_known(base, values, CAMERA_PARAM_NAMES))


def sim_params_from_values(values: dict, base: SimParams) -> SimParams:
    """``base`` with ``values`` applied (unknown keys ignored), validated as a whole."""
    return check_sim_params(replace_known(base, values, SIM_PARAM_NAMES))
