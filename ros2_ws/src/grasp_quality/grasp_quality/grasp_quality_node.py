"""grasp_quality_node: serves /evaluate_grasps (push_interfaces/srv/EvaluateGrasps).

A thin shell around :func:`grasp_quality.evaluate.evaluate_observed_scene`: parameters
are read once into a frozen :class:`GraspQualityNodeParams` (runtime changes validated
as a whole in the on-set callback), the request's scene (or the latest
``/perception/objects``) becomes observed objects, one core call evaluates both
grippers, and the qualities and best grasps go back in the response. Every request
uses a generator seeded with ``seed``, so the same scene always gives the same answer.
Bad input yields ``success=false`` with a message naming the problem; the node keeps
serving.
"""

from dataclasses import dataclass, fields, replace
import time
from typing import Optional

from grasp_quality import conversions
from grasp_quality.evaluate import evaluate_observed_scene, QualityParams
from grasp_quality.grippers import ParallelJawGripper, SuctionGripper, Uncertainty
import numpy as np
from push_core.constants import DEFAULT_BIN_SIZE
from push_core.params import declare_from_defaults, replace_known
from push_core.validation import check_bin_size
from push_interfaces.msg import SegmentedScene
from push_interfaces.srv import EvaluateGrasps
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy

MAX_GRASPS_PER_OBJECT = 1000
_JAW, _CUP, _UNC, _Q = ParallelJawGripper(), SuctionGripper(), Uncertainty(), QualityParams()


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
                             density=self.density, max_best_grasps=self.max_best_grasps)


PARAM_NAMES = tuple(f.name for f in fields(GraspQualityNodeParams))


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
    return params


def respond(request: EvaluateGrasps.Request, latest: Optional[SegmentedScene],
            params: GraspQualityNodeParams) -> EvaluateGrasps.Response:
    """Answer one EvaluateGrasps request (no rclpy: testable without a graph).

    Empty ``request.scene.objects`` means ``latest``; ``grasps_per_object`` 0 means
    the parameter. Every problem becomes ``success=false`` with a message naming it.
    """
    scene_msg = request.scene if request.scene.objects else latest
    try:
        if scene_msg is None:
            raise ValueError('expected a scene in the request or on /perception/objects, '
                             'got an empty request scene and no /perception/objects yet')
        if not scene_msg.objects:
            raise ValueError('expected at least one object in the scene, got 0 (the '
                             'latest /perception/objects is empty)')
        count = int(request.grasps_per_object) or params.grasps_per_object
        if count > MAX_GRASPS_PER_OBJECT:
            raise ValueError(f'expected grasps_per_object <= {MAX_GRASPS_PER_OBJECT}, '
                             f'got {count}')
        quality = replace(params.quality_params(), grasps_per_object=count)
        objects = conversions.observed_objects_from_scene_msg(scene_msg, params.bin_frame)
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


class GraspQualityNode(Node):
    """Serves /evaluate_grasps; keeps the latest /perception/objects."""

    def __init__(self, **node_kwargs) -> None:
        super().__init__('grasp_quality_node', **node_kwargs)
        defaults = GraspQualityNodeParams()
        self.params = params_from_values(
            declare_from_defaults(self, defaults, PARAM_NAMES), defaults)
        self.latest: Optional[SegmentedScene] = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_subscription(SegmentedScene, '/perception/objects', self._on_scene,
                                 QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        self.create_service(EvaluateGrasps, '/evaluate_grasps', self._on_evaluate)
        self.get_logger().info(f'serving /evaluate_grasps in {self.params.bin_frame!r}: '
                               f'{self.params}')

    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        try:
            new = params_from_values({p.name: p.value for p in changes}, self.params)
        except (ValueError, TypeError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        self.params = new  # validated as a whole before any request sees it
        return SetParametersResult(successful=True)

    def _on_scene(self, msg: SegmentedScene) -> None:
        self.latest = msg

    def _on_evaluate(self, request: EvaluateGrasps.Request,
                     response: EvaluateGrasps.Response) -> EvaluateGrasps.Response:
        try:
            answer = respond(request, self.latest, self.params)
        except Exception as err:  # noqa: B902 - a core bug must not stop the service
            self.get_logger().error(f'evaluate_grasps failed: {err!r}')
            answer = EvaluateGrasps.Response(success=False, message=f'internal error: {err!r}')
        if answer.success:
            self.get_logger().debug(answer.message)
        else:
            self.get_logger().warning(f'/evaluate_grasps: {answer.message}')
        return answer


def main(args: Optional[list] = None) -> None:
    rclpy.init(args=args)
    node = None
    try:
        node = GraspQualityNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
