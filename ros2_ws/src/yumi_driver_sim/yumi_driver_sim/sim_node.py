"""driver_node ``mode:=sim``: a thin shell over :class:`.sim_executor.SimExecutor`.

Serves ``/execute_push`` and ``/execute_grasp`` in pybullet (one motion at a time, under
the executor's lock), publishes the simulated ``/camera/points`` and the colour
``/camera/image`` of the same view (on ``/capture``, after every heap load, push and
grasp, and at ``publish_rate`` if > 0; each cloud fuses ``scan_multiplier`` scans, the
PhoXi's ``CapturingSettings.ScanMultiplier``), loads heaps on ``/load_heap`` (the HeapState
file ``heap_file`` if set, else the seeded heap of ``heap_seed`` and ``n_objects``; all
three may change at run time), and publishes the ground truth on ``/sim/ground_truth``
and the heap JSON on ``/sim/heap_state`` (both latched). A picked object is carried to
``place_pose`` and released over the output tray beside the bin (phases ``place``,
``release``, ``return``; :mod:`push_sim.grasp_place`): it leaves the heap, the truth and
the camera, rests in the output area (its own pybullet world, never touching the bin's
objects), and /diagnostics counts it (``placed``). An object that falls off the gripper
on the way fails the grasp. A ``place_pose`` with no tray beside the bin under it is
refused (at start and at run time). With ``refuse_unreachable_grasps`` (default) a
grasp is first planned on the YuMi model, as the real driver plans it, and one no arm
reaches (with the place) is refused before anything moves.
"""

import time

from push_core.health import HealthMonitor
from push_core.params import declare_from_defaults
from push_interfaces.msg import SegmentedScene
from push_ros.conversions import SESSION
from push_sim.bin_world import BinParams
from push_sim.camera import CameraParams
from push_sim.output_area import OutputAreaParams, tray_box
from push_sim.sim_cell import SimConfig
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import Image, PointCloud2
from std_msgs.msg import String
from std_srvs.srv import Trigger
from yumi_driver_sim import conversions
from yumi_driver_sim.node_base import DriverNodeBase
from yumi_driver_sim.sim_executor import SimExecutor
from yumi_driver_sim.sim_params import (CAMERA_PARAM_NAMES, camera_params_from_values,
                                        SIM_PARAM_NAMES, sim_params_from_values, SimParams)

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class SimDriverNode(DriverNodeBase):
    """The simulated cell's driver (see the module docstring)."""

    def __init__(self, **node_kwargs):
        super().__init__(**node_kwargs)
        camera = camera_params_from_values(declare_from_defaults(
            self, CameraParams(), CAMERA_PARAM_NAMES))
        self.params = sim_params_from_values(
            declare_from_defaults(self, SimParams(), SIM_PARAM_NAMES), SimParams())
        p = self.params
        self.sim = SimExecutor(SimConfig(camera=camera, layout=self.layout, noise=p.noise,
                                         cache_dir=self.common.cache_dir))
        self.cloud_pub = self.create_publisher(PointCloud2, p.cloud_topic, 2)
        self.image_pub = self.create_publisher(Image, p.image_topic, 2) \
            if p.publish_image else None
        self.truth_pub = self.create_publisher(SegmentedScene, '/sim/ground_truth', LATCHED)
        self.state_pub = self.create_publisher(String, '/sim/heap_state', LATCHED)
        self.heap_loads = 0  # heaps loaded by this process: with SESSION, the world's id
        services = MutuallyExclusiveCallbackGroup()
        self.create_service(Trigger, '/capture', self._on_capture, callback_group=services)
        self.create_service(Trigger, '/load_heap', self._on_load_heap, callback_group=services)
        if p.publish_rate > 0:
            self.create_timer(1.0 / p.publish_rate, self._publish_frame,
                              callback_group=services)
        if p.load_heap_on_start:
            try:
                self._load_heap()
            except ValueError as exc:
                self.get_logger().error(f'no heap loaded at start: {exc}')
        self.watch_parameters()
        # Goals come on demand: an idle driver is not a stopped input, so never STALE.
        self.start_diagnostics(HealthMonitor('goal', float('inf'), stale_from='arrival'),
                               'goals')
        self.get_logger().info(
            f'driver_node up in sim mode: jaws modelled closed for every push, pushes in '
            f"frame '{self.bin_frame}', clouds on {p.cloud_topic} in "
            f"'{camera.frame_id}'")

    def goal_arrived(self) -> None:
        now = self._now_ns()
        self.health.input(now, now)

    def extra_diagnostics(self) -> tuple:
        """``world``: which pybullet world the goals run in. It changes when a heap is
        loaded and when the process restarts (a new world): a client that saw another
        value before knows the heap it worked on is gone."""
        world = f'{SESSION}/heap {self.heap_loads}' if self.heap_loads else f'{SESSION}/empty'
        return (('world', world), ('placed', str(len(self.sim.placed))))

    def checked_place(self, pose) -> tuple:
        """As the layout checks it, and over the sim's output tray."""
        place = super().checked_place(pose)
        tray_box(place[:3], BinParams(), OutputAreaParams())
        return place

    def apply_runtime_params(self, values: dict) -> None:
        self.params = sim_params_from_values(values, self.params)

    def _load_heap(self) -> str:
        p = self.params
        if p.heap_file:
            message, state = self.sim.load_heap_file(p.heap_file)
        else:
            message, state = self.sim.load_heap(p.heap_seed, p.n_objects)
        self.heap_loads += 1
        self.state_pub.publish(String(data=state))
        self._publish_frame()
        return message

    def _on_load_heap(self, _request, response):
        try:
            response.message = self._load_heap()
            response.success = True
        except ValueError as exc:
            response.success, response.message = False, f'load_heap failed: {exc}'
        return response

    def _on_capture(self, _request, response):
        response.success = self.sim.has_heap
        if response.success:
            # The heap has not moved since the last render: publish that frame again, so
            # a client that lost a best-effort cloud gets the same one (same numbers).
            response.message = self._publish_frame(reuse=True)
        else:
            response.message = 'no heap loaded; call /load_heap first'
        return response

    def _publish_frame(self, reuse: bool = False) -> str:
        """Publish the cloud, the image and the ground truth of one frame, one stamp."""
        frame = self.sim.frame(reuse=reuse)
        if frame is None:
            return 'no heap'
        stamp = self.get_clock().now().to_msg()
        frame_id = self.sim.camera.frame_id
        self.cloud_pub.publish(conversions.cloud_msg_from_organised(frame.points, frame_id,
                                                                    stamp))
        if self.image_pub is not None:
            self.image_pub.publish(conversions.image_msg_from_rgb(frame.rgb, frame_id, stamp))
        self.truth_pub.publish(conversions.scene_msg_from_ground_truth(
            frame.truth, frame.visible, self.bin_frame, stamp))
        return f'published a {frame.points.shape[1]}x{frame.points.shape[0]} cloud'

    def _hold(self, goal_handle) -> bool:
        """Hold the goal ``min_goal_time`` wall seconds before its motion; False when it
        was cancelled meanwhile."""
        end = time.monotonic() + self.params.min_goal_time
        while time.monotonic() < end:
            if goal_handle.is_cancel_requested:
                return False
            time.sleep(0.02)
        return True

    def run_push(self, goal_handle, start, end) -> tuple[bool, str]:
        if not self._hold(goal_handle):
            return False, 'push cancelled before its motion'
        outcome = self.sim.execute_push(
            start, end,
            feedback=lambda progress, tcp: self.publish_feedback(goal_handle, progress, tcp),
            should_cancel=lambda: goal_handle.is_cancel_requested)
        if outcome.arm:
            self.state_pub.publish(String(data=self.sim.state_json()))
            self._publish_frame()
        return outcome.success, outcome.message

    def run_grasp(self, goal_handle, kind, position, quat, width) -> tuple[bool, str]:
        if self.params.refuse_unreachable_grasps:
            # The real driver plans every grasp on the arm first; the sim's free gripper
            # would execute one no arm reaches. GraspRefused is a ValueError: the base
            # answers 'grasp refused: ...', nothing moved.
            self.sim.plan_grasp(kind, position, quat, width, self.common.place_pose)
        if not self._hold(goal_handle):
            return False, f'{kind} grasp cancelled before its motion'
        # object_id None: a grasp from grasp_quality_node names a perception cluster,
        # not a simulator body; the outcome says which body the gripper closed on.
        outcome = self.sim.execute_grasp(
            kind, position, quat, width,
            feedback=lambda progress, phase: self.publish_grasp_feedback(
                goal_handle, progress, phase),
            should_cancel=lambda: goal_handle.is_cancel_requested,
            place=self.common.place_pose[:3])
        # Whatever happened, the heap may have moved: new state, new frame.
        self.state_pub.publish(String(data=self.sim.state_json()))
        self._publish_frame()
        what = 'nothing' if outcome.object_id is None else f'object {outcome.object_id}'
        return outcome.success, (f'{kind} grasp on {what}: {outcome.message} (phase '
                                 f'{outcome.phase}, rise {outcome.rise:.3f} m)')

    def destroy_node(self):
        if hasattr(self, 'sim'):
            self.sim.close()
        super().destroy_node()
