"""planner_node: serves /plan_push (push_interfaces/srv/PlanPush).

A thin shell around :func:`push_planner.policies.plan_push`, serving every installed
policy by name (``push_planner.registry``: the entry points of group
``push_planner.policies``, e.g. ``sim_lookahead`` when push_lookahead is installed;
this package does not depend on the plugins). Parameters are read once
into a frozen :class:`PlannerNodeParams` (runtime changes are validated as a whole in
the on-set callback), the request's scene (or the latest ``/perception/objects``) is
converted to a Scene, one core call plans the push, and the answer goes back as a
PushAction and as an arrow on ``/planner/markers``. Bad input yields
``success=false`` with a message naming the problem; the node keeps serving.
"""

from dataclasses import dataclass, fields
import time
from typing import Optional

import numpy as np
from push_core.constants import DEFAULT_BIN_SIZE
from push_core.params import declare_from_defaults, replace_known
from push_interfaces.msg import SegmentedScene
from push_interfaces.srv import PlanPush
from push_planner import conversions
from push_planner.policies import check_policy_name, plan_push, PlanFailure
from push_planner.registry import PolicyLoadError
from push_planner.scene import BinGeometry, PlannerConfig, PusherGeometry
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import MarkerArray

_DEFAULT_CONFIG = PlannerConfig()


@dataclass(frozen=True)
class PlannerNodeParams:
    """The node's parameters (names as declared; lengths in metres).

    ``bin_size`` is [L, W, H]; ``pusher_size`` is [depth along the push, width across,
    height] of the closed jaws. The rest map onto :class:`PlannerConfig`.
    """

    policy: str = 'boundary_shear'
    seed: int = 0
    bin_frame: str = 'bin'
    bin_size: tuple = DEFAULT_BIN_SIZE
    pusher_size: tuple = (0.02, 0.02, 0.05)
    push_length: float = _DEFAULT_CONFIG.push_length
    push_height: float = _DEFAULT_CONFIG.push_height
    free_space_weight: float = _DEFAULT_CONFIG.free_space_weight
    n_directions: int = _DEFAULT_CONFIG.n_directions
    resolution: float = _DEFAULT_CONFIG.resolution
    free_space_resolution: float = _DEFAULT_CONFIG.free_space_resolution
    approach_clearance: float = _DEFAULT_CONFIG.approach_clearance
    min_travel: float = _DEFAULT_CONFIG.min_travel
    cluster_distance: float = _DEFAULT_CONFIG.cluster_distance
    collision_backend: str = _DEFAULT_CONFIG.collision_backend

    def planner_config(self) -> PlannerConfig:
        """The core configuration these parameters describe (validates them)."""
        pusher_size = np.asarray(self.pusher_size, dtype=np.float64)
        if pusher_size.shape != (3,):
            raise ValueError(f'expected pusher_size as [depth, width, height], got '
                             f'{list(self.pusher_size)}')
        return PlannerConfig(
            push_length=self.push_length, push_height=self.push_height,
            free_space_weight=self.free_space_weight, n_directions=self.n_directions,
            seed=self.seed, resolution=self.resolution,
            free_space_resolution=self.free_space_resolution,
            approach_clearance=self.approach_clearance, min_travel=self.min_travel,
            cluster_distance=self.cluster_distance,
            collision_backend=self.collision_backend,
            pusher=PusherGeometry(*pusher_size))

    def bin_geometry(self) -> BinGeometry:
        """The bin these parameters describe (validates ``bin_size``)."""
        return BinGeometry(tuple(self.bin_size))


PARAM_NAMES = tuple(f.name for f in fields(PlannerNodeParams))


def params_from_values(values: dict, base: PlannerNodeParams) -> PlannerNodeParams:
    """``base`` with ``values`` applied, validated as a whole.

    Raises
    ------
    ValueError
        A policy that is not installed (the message lists the installed ones), empty
        bin_frame, or any value PlannerConfig/BinGeometry reject.
    """
    params = replace_known(base, values, PARAM_NAMES)
    check_policy_name(params.policy)
    if not isinstance(params.bin_frame, str) or not params.bin_frame:
        raise ValueError(f'expected a non-empty bin_frame, got {params.bin_frame!r}')
    params.planner_config()
    params.bin_geometry()
    return params


def respond(request: PlanPush.Request, latest: Optional[SegmentedScene],
            params: PlannerNodeParams, rng: np.random.Generator) -> PlanPush.Response:
    """Answer one PlanPush request (no rclpy: testable without a graph).

    Empty ``request.policy`` means ``params.policy``; empty ``request.scene.objects``
    means ``latest`` (the last ``/perception/objects``). Every problem becomes
    ``success=false`` with a message naming it.
    """
    response = PlanPush.Response()
    policy = request.policy or params.policy
    scene_msg = request.scene if request.scene.objects else latest
    try:
        check_policy_name(policy)
        if scene_msg is None:
            raise ValueError('expected a scene in the request or on /perception/objects, '
                             'got an empty request scene and no /perception/objects yet')
        if not scene_msg.objects:
            raise ValueError('expected at least one object in the scene, got 0 (the '
                             'latest /perception/objects is empty)')
        scene = conversions.scene_from_msg(scene_msg, params.bin_geometry(), params.bin_frame)
        start = time.perf_counter()
        result = plan_push(scene, policy, params.planner_config(), rng)
        elapsed_ms = 1e3 * (time.perf_counter() - start)
    except ValueError as err:
        response.success, response.message = False, f'bad request: {err}'
        return response
    except PolicyLoadError as err:
        response.success, response.message = False, str(err)
        return response
    if isinstance(result, PlanFailure):
        response.success, response.message = False, result.reason
        return response
    response.success = True
    response.push = conversions.push_msg_from_plan(result, params.bin_frame,
                                                   scene_msg.header.stamp)
    response.message = (f'{policy}: object {result.object_id}, score {result.score:.4g}, '
                        f'{len(scene.objects)} objects, planned in {elapsed_ms:.1f} ms')
    return response


class PlannerNode(Node):
    """Serves /plan_push; keeps the latest /perception/objects; draws /planner/markers."""

    def __init__(self, **node_kwargs) -> None:
        super().__init__('planner_node', **node_kwargs)
        defaults = PlannerNodeParams()
        self.params = params_from_values(
            declare_from_defaults(self, defaults, PARAM_NAMES), defaults)
        self.rng = np.random.default_rng(self.params.seed)
        self.latest: Optional[SegmentedScene] = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.marker_pub = self.create_publisher(MarkerArray, '/planner/markers', 10)
        self.create_subscription(SegmentedScene, '/perception/objects', self._on_scene,
                                 QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        self.create_service(PlanPush, '/plan_push', self._on_plan_push)
        self.get_logger().info(f'serving /plan_push in {self.params.bin_frame!r}: '
                               f'{self.params}')

    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        try:
            new = params_from_values({p.name: p.value for p in changes}, self.params)
        except (ValueError, TypeError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        if new.seed != self.params.seed:
            self.rng = np.random.default_rng(new.seed)
        self.params = new  # validated as a whole before any request sees it
        return SetParametersResult(successful=True)

    def _on_scene(self, msg: SegmentedScene) -> None:
        self.latest = msg

    def _on_plan_push(self, request: PlanPush.Request,
                      response: PlanPush.Response) -> PlanPush.Response:
        try:
            answer = respond(request, self.latest, self.params, self.rng)
        except Exception as err:  # noqa: B902 - a planner bug must not stop the service
            self.get_logger().error(f'plan_push failed: {err!r}')
            answer = PlanPush.Response(success=False, message=f'internal error: {err!r}')
        if answer.success:
            self.get_logger().debug(answer.message)
        else:
            self.get_logger().warning(f'/plan_push: {answer.message}')
        self.marker_pub.publish(conversions.marker_array_from_push(
            answer.push if answer.success else None, self.params.bin_frame,
            answer.push.header.stamp))
        return answer


def main(args: Optional[list] = None) -> None:
    rclpy.init(args=args)
    node = None
    try:
        node = PlannerNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
