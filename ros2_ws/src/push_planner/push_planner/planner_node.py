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

Intake (issue 13): a latest scene older than ``max_scene_age`` (by its stamp, the
cloud's) is refused with its age, a request's own scene is planned as sent; every
scene passes :func:`push_core.scene_check.check_scene` (the same refusals as
grasp_quality_node) within the limits ``max_objects`` and ``max_points``. /plan_push
runs in its own callback group on a multi-threaded executor, so the scene
subscription, the parameter services and ``/diagnostics`` (1 Hz) are served while a
plan is computed.

The ``policy`` parameter's one-off set-up (``push_planner.registry.prepare_policy``:
``sim_lookahead`` starts its helper processes) runs in a background thread at start and
whenever ``policy`` or ``lookahead_workers`` change, so a cell's first plan does not pay
for it; its outcome is logged.
"""

from dataclasses import dataclass, fields
import sys
import threading
import time
from typing import Optional

import numpy as np
from push_core.constants import DEFAULT_BIN_SIZE
from push_core.params import check_ranges, replace_known
from push_core.scene_check import check_scene, SceneLimits
from push_interfaces.msg import SegmentedScene
from push_interfaces.srv import PlanPush
from push_planner import conversions
from push_planner.candidates import plan_problem
from push_planner.policies import check_policy_name, plan_push, PlanFailure
from push_planner.registry import PolicyLoadError, prepare_policy
from push_planner.scene import BinGeometry, PlannerConfig, PusherGeometry, Scene
from push_ros.node_runner import run_node
from push_ros.scene_service import scene_for_request, SceneServiceNode
from visualization_msgs.msg import MarkerArray

_DEFAULT_CONFIG = PlannerConfig()
#: Policies whose pushes are not collision-checked by the policy itself (the paper's
#: literal quasi-random draw): the node checks each before it answers one.
UNCHECKED_POLICIES = ('quasi_random_paper',)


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
    wall_clearance: float = _DEFAULT_CONFIG.wall_clearance
    min_travel: float = _DEFAULT_CONFIG.min_travel
    cluster_distance: float = _DEFAULT_CONFIG.cluster_distance
    collision_backend: str = _DEFAULT_CONFIG.collision_backend
    lookahead_workers: int = 2
    lookahead_budget: float = 10.0
    max_scene_age: float = 2.0
    max_objects: int = 50
    max_points: int = 1_000_000

    def scene_limits(self) -> SceneLimits:
        """Per-request bounds of :func:`push_core.scene_check.check_scene`."""
        return SceneLimits(max_objects=self.max_objects, max_points=self.max_points)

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
            approach_clearance=self.approach_clearance,
            wall_clearance=self.wall_clearance, min_travel=self.min_travel,
            cluster_distance=self.cluster_distance,
            collision_backend=self.collision_backend,
            lookahead_workers=self.lookahead_workers,
            lookahead_budget=self.lookahead_budget,
            pusher=PusherGeometry(*pusher_size))

    def bin_geometry(self) -> BinGeometry:
        """The bin these parameters describe (validates ``bin_size``)."""
        return BinGeometry(tuple(self.bin_size))


PARAM_NAMES = tuple(f.name for f in fields(PlannerNodeParams))

#: Accepted ranges (inclusive) of the numeric parameters: what bounds a request's work
#: (image pixels, directions, scene size) and what is physically meaningful in a bin.
PARAM_RANGES = {
    'seed': (0, 2 ** 63 - 1),
    'bin_size': (0.01, 5.0),
    'pusher_size': (0.001, 0.5),
    'push_length': (0.001, 2.0),
    'push_height': (0.0, 1.0),
    'free_space_weight': (0.0, 100.0),
    'n_directions': (1, 64),
    'resolution': (0.001, 0.05),
    'free_space_resolution': (0.001, 0.05),
    'approach_clearance': (0.0, 0.2),
    'wall_clearance': (0.0, 0.1),
    'min_travel': (0.0, 2.0),
    'cluster_distance': (0.001, 5.0),
    'lookahead_workers': (1, 64),
    'lookahead_budget': (0.1, 3600.0),
    'max_scene_age': (0.01, 3600.0),
    'max_objects': (1, 500),
    'max_points': (0, 10_000_000),
}
#: Largest occupancy image side (pixels) the resolution parameters may ask for.
MAX_IMAGE_SIDE = 4000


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
    check_ranges(params, PARAM_RANGES)
    side = max(params.bin_size[:2]) / min(params.resolution, params.free_space_resolution)
    if side > MAX_IMAGE_SIDE:
        raise ValueError(f'expected bin_size / resolution <= {MAX_IMAGE_SIDE} pixels per '
                         f'side, got {side:.0f} (raise resolution)')
    return params


def respond(request: PlanPush.Request, latest: Optional[SegmentedScene],
            params: PlannerNodeParams, rng: np.random.Generator,
            now_ns: Optional[int] = None) -> PlanPush.Response:
    """Answer one PlanPush request (no rclpy: testable without a graph).

    Empty ``request.policy`` means ``params.policy``; empty ``request.scene.objects``
    means ``latest`` (the last ``/perception/objects``), refused when older than
    ``params.max_scene_age`` at ``now_ns`` (the node's clock; None: the system clock).
    Every problem becomes ``success=false`` with a message naming it.
    """
    response = PlanPush.Response()
    policy = request.policy or params.policy
    try:
        check_policy_name(policy)
        scene_msg = scene_for_request(request.scene, latest, params.max_scene_age, now_ns)
        scene = intake(scene_msg, params)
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
    if policy in UNCHECKED_POLICIES:
        problem = plan_problem(scene, params.planner_config(), result)
        if problem is not None:
            response.success = False
            response.message = (f'{policy}: the drawn push of object {result.object_id} is '
                                f'not sent to a robot: {problem} (the literal baseline '
                                'of the paper is neither collision-checked nor redrawn)')
            return response
    response.success = True
    response.push = conversions.push_msg_from_plan(result, params.bin_frame,
                                                   scene_msg.header.stamp)
    response.message = (f'{policy}: object {result.object_id}, score {result.score:.4g}, '
                        f'{len(scene.objects)} objects, planned in {elapsed_ms:.1f} ms'
                        + (f'; {result.note}' if result.note else ''))
    return response


def intake(scene_msg: SegmentedScene, params: PlannerNodeParams) -> Scene:
    """The request's Scene, after the frame check and the shared scene validation.

    Raises
    ------
    ValueError
        Wrong frame, or any refusal of :func:`push_core.scene_check.check_scene`.
    """
    conversions.check_frame(scene_msg.header.frame_id, params.bin_frame)
    check_scene(conversions.scene_data_from_msg(scene_msg), params.bin_size,
                params.scene_limits())
    return conversions.scene_from_msg(scene_msg, params.bin_geometry(), params.bin_frame)


class PlannerNode(SceneServiceNode):
    """Serves /plan_push; keeps the latest /perception/objects; draws /planner/markers;
    reports on /diagnostics."""

    def __init__(self, **node_kwargs) -> None:
        super().__init__('planner_node', PlannerNodeParams(), PARAM_NAMES,
                         params_from_values, PlanPush, '/plan_push', **node_kwargs)
        self.rng = np.random.default_rng(self.params.seed)
        self.marker_pub = self.create_publisher(MarkerArray, '/planner/markers', 10)
        self.get_logger().info(f'serving /plan_push in {self.params.bin_frame!r}: '
                               f'{self.params}')
        self._prepare(self.params)

    def _prepare(self, params: PlannerNodeParams) -> None:
        """Run ``params.policy``'s one-off set-up in a daemon thread; log the outcome."""
        def run():
            start = time.perf_counter()
            try:
                done = prepare_policy(params.policy, params.planner_config())
            except Exception as err:  # noqa: B902 - set-up is an optimisation, not a plan
                self.get_logger().warning(f'policy {params.policy!r}: set-up failed '
                                          f'({err!r}); its first plan will do it')
                return
            if done:
                self.get_logger().info(f'policy {params.policy!r} prepared in '
                                       f'{time.perf_counter() - start:.1f} s: {done}')
        threading.Thread(target=run, name='prepare_policy', daemon=True).start()

    def params_changed(self, old: PlannerNodeParams, new: PlannerNodeParams) -> None:
        if new.seed != old.seed:
            self.rng = np.random.default_rng(new.seed)
        if (new.policy, new.lookahead_workers) != (old.policy, old.lookahead_workers):
            self._prepare(new)

    def answer(self, request: PlanPush.Request, params: PlannerNodeParams
               ) -> PlanPush.Response:
        return respond(request, self.latest, params, self.rng, self.now_ns())

    def answered(self, answer: PlanPush.Response, params: PlannerNodeParams) -> None:
        try:
            self.marker_pub.publish(conversions.marker_array_from_push(
                answer.push if answer.success else None, params.bin_frame,
                answer.push.header.stamp))
        except Exception as err:  # noqa: B902 - markers are optional, the answer is not
            self.get_logger().error(f'/planner/markers failed: {err!r}')


def main(args: Optional[list] = None) -> int:
    return run_node(PlannerNode, args, name='planner_node', num_threads=3)


if __name__ == '__main__':
    sys.exit(main())
