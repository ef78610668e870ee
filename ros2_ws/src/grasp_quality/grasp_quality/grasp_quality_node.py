"""grasp_quality_node: serves /evaluate_grasps (push_interfaces/srv/EvaluateGrasps).

A thin shell around :func:`grasp_quality.evaluate.evaluate_observed_scene`: parameters
are read once into a frozen :class:`GraspQualityNodeParams` (runtime changes validated
as a whole in the on-set callback), the request's scene (or the latest
``/perception/objects``) becomes observed objects, one core call evaluates both
grippers, and the qualities and best grasps go back in the response. Every request
uses a generator seeded with ``seed``, so the same scene always gives the same answer.
Bad input yields ``success=false`` with a message naming the problem; the node keeps
serving.

Intake (issue 13): a latest scene older than ``max_scene_age`` (by its stamp, the
cloud's) is refused with its age, a request's own scene is evaluated as sent; every
scene passes :func:`push_core.scene_check.check_scene` (the same refusals as
planner_node) within ``max_objects``, ``max_points`` and ``max_grasps_per_object``.
/evaluate_grasps runs in its own callback group on a multi-threaded executor, so the
scene subscription, the parameter services and ``/diagnostics`` (1 Hz) are served
while a scene is evaluated.
"""

from dataclasses import dataclass, fields, replace
import sys
import time
from typing import Optional

from grasp_quality import conversions
from grasp_quality.evaluate import evaluate_observed_scene, QualityParams
from grasp_quality.grippers import (POINTS_JAW_CALIBRATION, POINTS_SUCTION_CALIBRATION,
                                    POINTS_UNCERTAINTY)
import numpy as np
from push_core import reach
from push_core.constants import DEFAULT_BIN_SIZE
from push_core.gripper import MAX_APPROACH_TILT, ParallelJawGripper, SuctionGripper
from push_core.params import check_ranges, replace_known
from push_core.scene_check import check_scene, SceneLimits
from push_core.validation import check_bin_size
from push_interfaces.msg import SegmentedScene
from push_interfaces.srv import EvaluateGrasps
from push_ros.node_runner import run_node
from push_ros.scene_service import scene_for_request, SceneServiceNode

#: Default of the parameter max_grasps_per_object (the request's grasps_per_object).
MAX_GRASPS_PER_OBJECT = 1000
_JAW, _CUP, _Q = ParallelJawGripper(), SuctionGripper(), QualityParams()
#: The node plans on the observed points: that model's noise.
_UNC = POINTS_UNCERTAINTY


@dataclass(frozen=True)
class GraspQualityNodeParams:
    """The node's parameters (names as declared; SI units, bin frame)."""

    bin_frame: str = 'bin'
    bin_size: tuple = DEFAULT_BIN_SIZE
    seed: int = 0
    friction: float = _Q.friction
    friction_sd: float = _UNC.friction_sd
    samples: int = _Q.num_samples
    screen_samples: int = _Q.screen_samples
    refine_count: int = _Q.refine_count
    grasps_per_object: int = _Q.grasps_per_object
    density: float = _Q.density
    max_best_grasps: int = _Q.max_best_grasps
    jaw_max_width: float = _JAW.max_width
    jaw_finger_radius: float = _JAW.finger_radius
    jaw_finger_length: float = _JAW.finger_length
    jaw_max_approach_angle: float = _JAW.max_approach_angle
    suction_cup_radius: float = _CUP.cup_radius
    suction_vacuum_force: float = _CUP.vacuum_force
    suction_max_approach_angle: float = _CUP.max_approach_angle
    grasp_translation_sd: float = _UNC.grasp_translation
    grasp_rotation_sd: float = _UNC.grasp_rotation
    object_translation_sd: float = _UNC.object_translation
    object_rotation_sd: float = _UNC.object_rotation
    jaw_calibration_quality: tuple = POINTS_JAW_CALIBRATION[0]
    jaw_calibration_probability: tuple = POINTS_JAW_CALIBRATION[1]
    suction_calibration_quality: tuple = POINTS_SUCTION_CALIBRATION[0]
    suction_calibration_probability: tuple = POINTS_SUCTION_CALIBRATION[1]
    jaw_rerank: bool = _Q.jaw_rerank
    workspace_min: tuple = reach.WORKSPACE_MIN
    workspace_max: tuple = reach.WORKSPACE_MAX
    approach_height: float = reach.APPROACH_HEIGHT
    min_push_height: float = reach.MIN_PUSH_HEIGHT
    max_scene_age: float = 2.0
    max_objects: int = 50
    max_points: int = 1_000_000
    max_grasps_per_object: int = MAX_GRASPS_PER_OBJECT
    max_quality_samples: int = 50 * (MAX_GRASPS_PER_OBJECT * _Q.screen_samples
                                     + _Q.refine_count * _Q.num_samples)

    def scene_limits(self) -> SceneLimits:
        """Per-request bounds of :func:`push_core.scene_check.check_scene`."""
        return SceneLimits(max_objects=self.max_objects, max_points=self.max_points)

    def quality_params(self) -> QualityParams:
        """The core parameters these describe (validates them)."""
        jaw = replace(_JAW, max_width=self.jaw_max_width,
                      finger_radius=self.jaw_finger_radius,
                      finger_length=self.jaw_finger_length,
                      max_approach_angle=self.jaw_max_approach_angle)
        cup = replace(_CUP, cup_radius=self.suction_cup_radius,
                      vacuum_force=self.suction_vacuum_force,
                      elastic_limit=self.suction_vacuum_force / np.pi,
                      max_approach_angle=self.suction_max_approach_angle)
        unc = replace(_UNC, friction_sd=self.friction_sd,
                      grasp_translation=self.grasp_translation_sd,
                      grasp_rotation=self.grasp_rotation_sd,
                      object_translation=self.object_translation_sd,
                      object_rotation=self.object_rotation_sd)
        return QualityParams(jaw=jaw, suction=cup, uncertainty=unc, friction=self.friction,
                             num_samples=self.samples, screen_samples=self.screen_samples,
                             refine_count=self.refine_count,
                             grasps_per_object=self.grasps_per_object,
                             density=self.density, max_best_grasps=self.max_best_grasps,
                             jaw_calibration=(tuple(self.jaw_calibration_quality),
                                              tuple(self.jaw_calibration_probability)),
                             suction_calibration=(tuple(self.suction_calibration_quality),
                                                  tuple(self.suction_calibration_probability)),
                             jaw_rerank=bool(self.jaw_rerank),
                             reach=reach.check_reach(reach.GraspReach(
                                 tuple(self.workspace_min), tuple(self.workspace_max),
                                 self.approach_height, self.min_push_height)))


PARAM_NAMES = tuple(f.name for f in fields(GraspQualityNodeParams))

#: Accepted ranges (inclusive) of the numeric parameters: what bounds a request's work
#: (samples, grasps, scene size) and what is physically meaningful for the YuMi cell.
PARAM_RANGES = {
    'bin_size': (0.01, 5.0),
    'seed': (0, 2 ** 63 - 1),
    'friction': (0.01, 5.0),
    'friction_sd': (0.0, 1.0),
    'samples': (1, 1024),
    'screen_samples': (1, 1024),
    'refine_count': (1, 100),
    'grasps_per_object': (1, 10_000),
    'density': (1.0, 25_000.0),
    'max_best_grasps': (1, 1000),
    'jaw_max_width': (0.001, 0.5),
    'jaw_finger_radius': (0.0005, 0.1),
    'jaw_finger_length': (0.001, 0.5),
    'jaw_max_approach_angle': (1e-6, MAX_APPROACH_TILT),
    'suction_cup_radius': (0.001, 0.1),
    'suction_vacuum_force': (0.01, 10_000.0),
    'suction_max_approach_angle': (1e-6, MAX_APPROACH_TILT),
    'grasp_translation_sd': (0.0, 0.1),
    'grasp_rotation_sd': (0.0, 1.0),
    'object_translation_sd': (0.0, 0.1),
    'object_rotation_sd': (0.0, 1.0),
    'jaw_calibration_quality': (0.0, 1.0),
    'jaw_calibration_probability': (0.0, 1.0),
    'suction_calibration_quality': (0.0, 1.0),
    'suction_calibration_probability': (0.0, 1.0),
    'workspace_min': (-5.0, 5.0),
    'workspace_max': (-5.0, 5.0),
    'approach_height': (0.0, 5.0),
    'min_push_height': (0.0, 5.0),
    'max_scene_age': (0.01, 3600.0),
    'max_objects': (1, 500),
    'max_points': (0, 10_000_000),
    'max_grasps_per_object': (1, 10_000),
    'max_quality_samples': (1, 10_000_000),
}


def params_from_values(values: dict, base: GraspQualityNodeParams) -> GraspQualityNodeParams:
    """``base`` with ``values`` applied, validated as a whole.

    Raises
    ------
    ValueError
        Empty bin_frame, bad bin_size, or anything the gripper/quality models reject.
    """
    params = replace_known(base, values, PARAM_NAMES)
    if not isinstance(params.bin_frame, str) or not params.bin_frame:
        raise ValueError(f'expected a non-empty bin_frame, got {params.bin_frame!r}')
    check_bin_size(params.bin_size)
    params.quality_params()
    check_ranges(params, PARAM_RANGES)
    if params.grasps_per_object > params.max_grasps_per_object:
        raise ValueError(f'expected grasps_per_object <= max_grasps_per_object = '
                         f'{params.max_grasps_per_object}, got {params.grasps_per_object}')
    return params


def respond(request: EvaluateGrasps.Request, latest: Optional[SegmentedScene],
            params: GraspQualityNodeParams, now_ns: Optional[int] = None
            ) -> EvaluateGrasps.Response:
    """Answer one EvaluateGrasps request (no rclpy: testable without a graph).

    Empty ``request.scene.objects`` means ``latest``, refused when older than
    ``params.max_scene_age`` at ``now_ns`` (the node's clock; None: the system clock);
    ``grasps_per_object`` 0 means the parameter; ``include_zero_quality`` asks for the
    best executable grasps of quality 0 too (``QualityParams.include_zero_quality``).
    Every problem becomes
    ``success=false`` with a message naming it.
    """
    try:
        scene_msg = scene_for_request(request.scene, latest, params.max_scene_age, now_ns)
        count = int(request.grasps_per_object) or params.grasps_per_object
        if count > params.max_grasps_per_object:
            raise ValueError(f'expected grasps_per_object <= {params.max_grasps_per_object}'
                             f' (max_grasps_per_object), got {count}')
        quality = replace(params.quality_params(), grasps_per_object=count,
                          include_zero_quality=bool(request.include_zero_quality))
        objects = intake(scene_msg, params)
        check_quality_budget(len(objects), count, params)
        start = time.perf_counter()
        result = evaluate_observed_scene(objects, None, params.bin_size, quality,
                                         np.random.default_rng(params.seed))
        elapsed_ms = 1e3 * (time.perf_counter() - start)
    except ValueError as err:
        return EvaluateGrasps.Response(success=False, message=f'bad request: {err}')
    return conversions.response_from_result(
        result, f'{len(objects)} objects, {count} grasps per object and gripper: '
        f'Q_j* {result.q_jaw:.3f}, Q_s* {result.q_suction:.3f}, evaluated in '
        f'{elapsed_ms:.1f} ms')


def check_quality_budget(n_objects: int, count: int, params: GraspQualityNodeParams) -> None:
    """Refuse a request whose robust-quality work exceeds ``max_quality_samples``.

    Per gripper, a request evaluates ``n_objects x (count x screen_samples +
    refine_count x samples)`` perturbation samples (screening every sampled grasp, then
    refining the best); the default budget is that of 50 objects x 1000 grasps at the
    default sample counts, whose time is measured in the README.
    """
    work = n_objects * (count * params.screen_samples + params.refine_count * params.samples)
    if work > params.max_quality_samples:
        raise ValueError(
            f'expected objects x (grasps_per_object x screen_samples + refine_count x '
            f'samples) <= max_quality_samples = {params.max_quality_samples} perturbation '
            f'samples per gripper, got {n_objects} x ({count} x {params.screen_samples} + '
            f'{params.refine_count} x {params.samples}) = {work}')


def intake(scene_msg: SegmentedScene, params: GraspQualityNodeParams) -> list:
    """Observed objects of a scene, after the frame check and the shared validation.

    Raises
    ------
    ValueError
        Wrong frame (of the scene or a cluster cloud), or any refusal of
        :func:`push_core.scene_check.check_scene`.
    """
    conversions.check_frame(scene_msg.header.frame_id, params.bin_frame)
    conversions.check_cluster_frames(scene_msg)
    limits = params.scene_limits()
    data = conversions.scene_data_from_msg(scene_msg, with_points=False)
    check_scene(data, params.bin_size, limits)  # cheap checks (and limits) first
    data = conversions.scene_data_from_msg(scene_msg, with_points=True)
    check_scene(data, params.bin_size, limits)  # then the decoded points
    return [conversions.observed_object_from_data(o) for o in data.objects]


class GraspQualityNode(SceneServiceNode):
    """Serves /evaluate_grasps; keeps the latest /perception/objects; reports on
    /diagnostics."""

    def __init__(self, **node_kwargs) -> None:
        super().__init__('grasp_quality_node', GraspQualityNodeParams(), PARAM_NAMES,
                         params_from_values, EvaluateGrasps, '/evaluate_grasps',
                         **node_kwargs)
        self.get_logger().info(f'serving /evaluate_grasps in {self.params.bin_frame!r}: '
                               f'{self.params}')

    def answer(self, request: EvaluateGrasps.Request, params: GraspQualityNodeParams
               ) -> EvaluateGrasps.Response:
        return respond(request, self.latest, params, self.now_ns())


def main(args: Optional[list] = None) -> int:
    return run_node(GraspQualityNode, args, name='grasp_quality_node', num_threads=3)


if __name__ == '__main__':
    sys.exit(main())
