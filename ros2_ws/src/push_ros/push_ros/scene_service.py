"""The shell planner_node and grasp_quality_node share: a service answered on a scene.

Both keep the latest ``/perception/objects``, answer one service on the request's scene
or that latest one (refused when older than ``max_scene_age``), validate their
parameters as a whole at start and on every change, and report on ``/diagnostics``
(1 Hz). The service runs in its own callback group, so scenes, parameter services and
diagnostics are served while a request is computed (run the node on a multi-threaded
executor, :func:`push_ros.node_runner.run_node`).

A subclass gives its parameters (a frozen dataclass with a ``max_scene_age`` field and
the function that validates changes) and :meth:`SceneServiceNode.answer`, the one core
call; everything else is here.
"""

import time
from typing import Callable, Optional

from diagnostic_msgs.msg import DiagnosticArray
from push_core.health import HealthMonitor
from push_core.params import declare_from_defaults
from push_core.scene_check import check_scene_age
from push_interfaces.msg import SegmentedScene
from push_ros.conversions import diagnostic_array_from_report, stamp_ns_from_msg
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy


def scene_for_request(request_scene: SegmentedScene, latest: Optional[SegmentedScene],
                      max_scene_age: float, now_ns: Optional[int] = None) -> SegmentedScene:
    """The scene a request is answered on: its own, else the latest, if fresh and not empty.

    A request's own scene (with objects) is used as sent; otherwise ``latest`` (the last
    ``/perception/objects``), refused when older than ``max_scene_age`` at ``now_ns``
    (the node's clock; None: the system clock).

    Raises
    ------
    ValueError
        No scene at all, a latest scene too old (its age in the message), or no objects.
    """
    if request_scene.objects:
        return request_scene
    if latest is None:
        raise ValueError('expected a scene in the request or on /perception/objects, '
                         'got an empty request scene and no /perception/objects yet')
    now_ns = time.time_ns() if now_ns is None else now_ns
    check_scene_age(stamp_ns_from_msg(latest.header.stamp), now_ns, max_scene_age)
    if not latest.objects:
        raise ValueError('expected at least one object in the scene, got 0 (the '
                         'latest /perception/objects is empty)')
    return latest


class SceneServiceNode(Node):
    """Serves ``service_name`` on scenes; keeps the latest /perception/objects; reports
    on /diagnostics.

    Parameters
    ----------
    node_name : str
    defaults : frozen dataclass
        The parameters' defaults (each field is a declared parameter; one is
        ``max_scene_age``).
    param_names : tuple of str
    params_from_values : callable
        ``params_from_values(values, base) -> params``, validating as a whole
        (raises ValueError).
    service_type, service_name
    """

    def __init__(self, node_name: str, defaults, param_names: tuple,
                 params_from_values: Callable, service_type, service_name: str,
                 **node_kwargs) -> None:
        super().__init__(node_name, **node_kwargs)
        self._params_from_values = params_from_values
        self.service_name = service_name
        self.service_type = service_type
        self.params = params_from_values(
            declare_from_defaults(self, defaults, param_names), defaults)
        self.latest: Optional[SegmentedScene] = None
        self.health = HealthMonitor('scene', self.params.max_scene_age)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        # A request runs in its own group: scenes, parameters and diagnostics go on meanwhile.
        serving, inputs = MutuallyExclusiveCallbackGroup(), MutuallyExclusiveCallbackGroup()
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_subscription(SegmentedScene, '/perception/objects', self._on_scene,
                                 QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE),
                                 callback_group=inputs)
        self.create_service(service_type, service_name, self._on_request,
                            callback_group=serving)
        self.create_timer(1.0, self._publish_diagnostics, callback_group=inputs)

    # ------------------------------------------------------------ for subclasses
    def answer(self, request, params):
        """The response to ``request`` under ``params`` (one consistent set)."""
        raise NotImplementedError

    def params_changed(self, old, new) -> None:
        """Called after a validated change replaced ``old`` by ``new``."""

    def answered(self, answer, params) -> None:
        """Called with every answer before it is sent (e.g. to draw markers)."""

    # ------------------------------------------------------------------- shell
    def now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        try:
            new = self._params_from_values({p.name: p.value for p in changes}, self.params)
        except Exception as err:  # noqa: B902 - any refusal is a reason, never a crash
            return SetParametersResult(successful=False, reason=str(err))
        self.health.stale_after = new.max_scene_age
        old, self.params = self.params, new  # validated as a whole before any request
        self.params_changed(old, new)
        return SetParametersResult(successful=True)

    def _on_scene(self, msg: SegmentedScene) -> None:
        try:
            self.health.input(stamp_ns_from_msg(msg.header.stamp), self.now_ns())
            self.latest = msg
        except Exception as err:  # noqa: B902 - an input must not end the process
            self.get_logger().error(f'/perception/objects callback failed: {err!r}')

    def _on_request(self, request, response):
        start = time.perf_counter()
        params = self.params  # one consistent set for the whole request
        try:
            answer = self.answer(request, params)
        except Exception as err:  # noqa: B902 - a core bug must not stop the service
            self.get_logger().error(f'{self.service_name.lstrip("/")} failed: {err!r}')
            self.health.failed(repr(err), self.now_ns())
            answer = self.service_type.Response(success=False,
                                                message=f'internal error: {err!r}')
        self.health.processed(time.perf_counter() - start, self.now_ns(),
                              '' if answer.success else answer.message)
        if answer.success:
            self.get_logger().debug(answer.message)
        else:
            self.get_logger().warning(f'{self.service_name}: {answer.message}')
        self.answered(answer, params)
        return answer

    def _publish_diagnostics(self) -> None:
        try:
            now = self.get_clock().now()
            report = self.health.report(now.nanoseconds)
            self.diagnostics_pub.publish(diagnostic_array_from_report(
                report, f'{self.get_name()}: {self.service_name}', self.get_name(),
                now.to_msg()))
        except Exception as err:  # noqa: B902 - diagnostics must not end the process
            self.get_logger().error(f'/diagnostics failed: {err!r}')
