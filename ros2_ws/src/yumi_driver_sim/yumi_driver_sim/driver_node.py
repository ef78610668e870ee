"""driver_node: the /execute_push action on the simulated cell or the real YuMi.

``mode:=sim`` owns a :class:`~yumi_driver_sim.sim_cell.SimCell`: it serves
``/execute_push``, publishes the simulated ``/camera/points`` and the colour
``/camera/image`` of the same view (on ``/capture``, after
every heap load and push, and at ``publish_rate`` if > 0), loads heaps on
``/load_heap`` (seed and size from the ``heap_seed`` and ``n_objects`` parameters),
and publishes the ground truth on ``/sim/ground_truth`` and the heap JSON on
``/sim/heap_state`` (both latched).

``mode:=real`` plans the same push (IK checked by FK, all limits) and sends it as a
``trajectory_msgs/JointTrajectory`` on ``trajectory_topic``; with ``dry_run`` (the
default) the trajectory is only logged.
"""

from dataclasses import fields
import threading
import time

import numpy as np
from push_core.frames import matrix_from_pose, transform_points
from push_interfaces.action import ExecutePush
from push_interfaces.msg import SegmentedScene
import pybullet
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import Image, JointState, PointCloud2
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from yumi_driver_sim import conversions
from yumi_driver_sim.camera import CameraParams
from yumi_driver_sim.cell_layout import CellLayout, layout_from_dict
from yumi_driver_sim.push_motion import plan_push, PushRefused
from yumi_driver_sim.sim_cell import default_cache_dir, SimCell, SimConfig
from yumi_driver_sim.yumi import ARMS, CHAIN_ORDER, joint_name, YumiKinematics

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class DriverNode(Node):
    """The push driver (see the module docstring)."""

    def __init__(self):
        super().__init__('driver_node')
        self.mode = self.declare_parameter('mode', 'sim').value
        self.bin_frame = self.declare_parameter('bin_frame', 'bin').value
        layout = CellLayout()
        values = {}
        for f in fields(CellLayout):
            default = getattr(layout, f.name)
            default = list(default) if isinstance(default, tuple) else default
            values[f.name] = self.declare_parameter(f.name, default).value
        self.layout = layout_from_dict(values)
        self.lock = threading.Lock()
        self._busy_lock = threading.Lock()
        self._busy = False
        group = ReentrantCallbackGroup()
        self.action = ActionServer(
            self, ExecutePush, '/execute_push', self._execute, callback_group=group,
            goal_callback=self._on_goal,
            cancel_callback=lambda _: CancelResponse.ACCEPT)
        if self.mode == 'sim':
            self._init_sim()
        elif self.mode == 'real':
            self._init_real()
        else:
            raise ValueError(f"expected mode 'sim' or 'real', got {self.mode!r}")
        self.add_on_set_parameters_callback(self._check_params)
        self.get_logger().info(f'driver_node up in {self.mode} mode')

    # ------------------------------------------------------------------ sim
    def _init_sim(self):
        p = self.declare_parameter
        cam = CameraParams(
            width=int(p('width', 640).value), height=int(p('height', 480).value),
            hfov_deg=float(p('hfov_deg', 50.0).value),
            sensor_to_bin=tuple(p('sensor_to_bin', [0.0, 0.0, 0.80, 1.0, 0.0, 0.0, 0.0]).value),
            frame_id=p('frame_id', 'phoxi_camera').value)
        self.declare_parameter('n_objects', 10)
        self.declare_parameter('heap_seed', 0)
        config = SimConfig(camera=cam, layout=self.layout, noise=bool(p('noise', True).value),
                           cache_dir=p('cache_dir', '').value)
        self.cell = SimCell(config)
        self._last_frame = None
        self.cloud_pub = self.create_publisher(PointCloud2, p('cloud_topic', '/camera/points')
                                               .value, 2)
        self.image_pub = None
        if bool(p('publish_image', True).value):
            self.image_pub = self.create_publisher(Image, p('image_topic', '/camera/image')
                                                   .value, 2)
        self.truth_pub = self.create_publisher(
            SegmentedScene, '/sim/ground_truth', LATCHED)
        self.state_pub = self.create_publisher(String, '/sim/heap_state', LATCHED)
        services = MutuallyExclusiveCallbackGroup()
        self.create_service(Trigger, '/capture', self._on_capture, callback_group=services)
        self.create_service(Trigger, '/load_heap', self._on_load_heap, callback_group=services)
        rate = float(p('publish_rate', 0.0).value)
        if rate > 0:
            self.create_timer(1.0 / rate, self._publish_cloud, callback_group=services)
        if bool(p('load_heap_on_start', True).value):
            self._load_heap()

    @staticmethod
    def _check_params(params):
        """Runtime changes: heap_seed and n_objects (validated); everything else is fixed.

        The layout and the safety limits are read once; changing them on a running
        node would silently not apply, so it is refused.
        """
        for param in params:
            if param.name in ('heap_seed', 'n_objects'):
                if not (isinstance(param.value, int) and param.value >= 0):
                    return SetParametersResult(
                        successful=False, reason=f'expected {param.name} a non-negative '
                                                 f'integer, got {param.value!r}')
            elif param.name != 'use_sim_time':
                return SetParametersResult(
                    successful=False,
                    reason=f'{param.name} is read at start-up; restart the node to change it')
        return SetParametersResult(successful=True)

    def _load_heap(self) -> str:
        seed = int(self.get_parameter('heap_seed').value)
        n_objects = int(self.get_parameter('n_objects').value)
        with self.lock:
            self._last_frame = None
            state = self.cell.load_heap(seed, n_objects)
        self.state_pub.publish(String(data=state.to_json()))
        self._publish_cloud()
        return f'heap seed {seed}: {len(state.objects)} objects settled'

    def _on_load_heap(self, _request, response):
        try:
            response.message = self._load_heap()
            response.success = True
        except ValueError as exc:
            response.success, response.message = False, f'load_heap failed: {exc}'
        return response

    def _on_capture(self, _request, response):
        response.success = self.cell.has_heap
        if response.success:
            # The heap has not moved since the last render: publish that frame again, so
            # a client that lost a best-effort cloud gets the same one (same numbers).
            response.message = self._publish_cloud(reuse=True)
        else:
            response.message = 'no heap loaded; call /load_heap first'
        return response

    def _publish_cloud(self, reuse: bool = False) -> str:
        """Render, publish the cloud and the ground truth with the same stamp.

        With ``reuse`` the last frame rendered since the heap last changed is published
        again instead of a new render (new noise); loads and pushes clear it.
        """
        with self.lock:
            if not self.cell.has_heap:
                return 'no heap'
            if reuse and self._last_frame is not None:
                points, ids, rgb, truth = self._last_frame
            else:
                points, ids = self.cell.render()
                rgb = self.cell.last_rgb
                truth = self.cell.ground_truth()
                self._last_frame = (points, ids, rgb, truth)
        stamp = self.get_clock().now().to_msg()
        cam = self.cell.config.camera
        self.cloud_pub.publish(conversions.cloud_msg_from_organised(points, cam.frame_id, stamp))
        if self.image_pub is not None:
            self.image_pub.publish(conversions.image_msg_from_rgb(rgb, cam.frame_id, stamp))
        bin_T = matrix_from_pose(cam.sensor_to_bin)
        visible = {o.id: transform_points(bin_T, points[ids == o.id].astype(np.float64))
                   for o in truth}
        self.truth_pub.publish(conversions.scene_msg_from_ground_truth(
            truth, visible, self.bin_frame, stamp))
        return f'published a {points.shape[1]}x{points.shape[0]} cloud'

    # ----------------------------------------------------------------- real
    def _init_real(self):
        p = self.declare_parameter
        self.topic = p('trajectory_topic', '/joint_trajectory_controller/joint_trajectory').value
        self.prefix = p('joint_prefix', '').value
        self.dry_run = bool(p('dry_run', True).value)
        self.start_delay = float(p('start_delay', 0.5).value)
        self.joint_state_timeout = float(p('joint_state_timeout', 1.0).value)
        self.wait_for_execution = bool(p('wait_for_execution', True).value)
        self.traj_pub = self.create_publisher(JointTrajectory, self.topic, 10)
        self.joint_states = {}
        self.joint_topic = p('joint_states_topic', '/joint_states').value
        self.create_subscription(JointState, self.joint_topic, self._on_joint_states, 10)
        self._kin_client = pybullet.connect(pybullet.DIRECT)
        self.kin = YumiKinematics(self._kin_client, (0, 0, 0, 0, 0, 0, 1),
                                  p('cache_dir', '').value or default_cache_dir(),
                                  world_T_bin=self.layout.base_T_bin())

    def _on_joint_states(self, msg):
        now = self.get_clock().now()
        for name, position in zip(msg.name, msg.position):
            self.joint_states[name] = (float(position), now)

    def _current_q(self) -> dict:
        """Joint positions per arm from fresh /joint_states (arms missing are left out)."""
        now = self.get_clock().now()
        out = {}
        for arm in ARMS:
            names = [joint_name(arm, n, self.prefix) for n in CHAIN_ORDER]
            values = [self.joint_states.get(n) for n in names]
            if all(v is not None and (now - v[1]).nanoseconds * 1e-9 <= self.joint_state_timeout
                   for v in values):
                out[arm] = np.array([v[0] for v in values])
        return out

    def _execute_real(self, goal_handle, start, end, speed):
        current = self._current_q()
        for arm, q in current.items():
            if not self.kin.within_limits(q):
                raise PushRefused(f'{arm} arm reports joint positions outside the limits')
        with self.lock:
            plan = plan_push(self.kin, self.layout, start, end, speed, q_start=current)
        if plan.arm not in current and not self.dry_run:
            raise PushRefused(f'no joint states of the {plan.arm} arm on {self.joint_topic} '
                              f'in the last {self.joint_state_timeout} s: refusing to move '
                              'from an unknown configuration')
        # Hard limits once more on exactly what would be sent.
        dq = np.abs(np.diff(plan.q, axis=0)) / np.diff(plan.t)[:, None]
        if not self.kin.within_limits(plan.q) or np.any(dq > self.kin.speed * 1.001):
            raise PushRefused('planned trajectory violates the joint limits')
        msg = conversions.trajectory_msg_from_plan(plan, self.prefix, self.start_delay)
        idx = plan.push_indices()
        if self.dry_run or not self.wait_for_execution:
            # Nothing to follow in time: report the planned path at once.
            for k, i in enumerate(idx):
                goal_handle.publish_feedback(ExecutePush.Feedback(
                    progress=(k + 1) / len(idx), tcp=conversions.point_msg(plan.tcp_bin[i])))
        start_from = 'joint states' if plan.arm in current else 'home (no joint states)'
        summary = (f'{plan.arm} arm from {start_from}, {len(msg.points)} points, '
                   f'{plan.t[-1] + self.start_delay:.2f} s on {self.topic}')
        if self.dry_run:
            self.get_logger().info(f'dry_run: trajectory NOT sent ({summary}): '
                                   f'joints {msg.joint_names}')
            return True, f'dry_run: trajectory logged, nothing sent ({summary})'
        self.traj_pub.publish(msg)
        if not self.wait_for_execution:
            return True, f'trajectory sent ({summary})'
        return self._follow_execution(goal_handle, plan, msg, summary)

    def _follow_execution(self, goal_handle, plan, msg, summary) -> tuple[bool, str]:
        """Stay active for the trajectory's duration (open-loop feedback); stop on cancel.

        A cancel sends an empty trajectory for the same joints, which makes the
        ros2_control joint trajectory controller hold the current position.
        """
        t0 = time.monotonic()
        t_end = plan.t[-1] + self.start_delay
        idx = plan.push_indices()
        t_push = plan.t[idx] + self.start_delay
        while (elapsed := time.monotonic() - t0) < t_end:
            if goal_handle.is_cancel_requested:
                self.traj_pub.publish(JointTrajectory(joint_names=list(msg.joint_names)))
                self.get_logger().warn('push canceled: stop trajectory sent')
                return False, 'canceled: stop trajectory sent'
            k = int(np.searchsorted(t_push, elapsed))
            if 0 < k:
                goal_handle.publish_feedback(ExecutePush.Feedback(
                    progress=min(1.0, k / len(idx)),
                    tcp=conversions.point_msg(plan.tcp_bin[idx[min(k, len(idx)) - 1]])))
            time.sleep(0.05)
        return True, f'trajectory executed ({summary})'

    # --------------------------------------------------------------- action
    def _on_goal(self, _goal):
        """One push at a time: a goal arriving while another runs is rejected."""
        with self._busy_lock:
            if self._busy:
                self.get_logger().warn('push rejected: another push is executing')
                return GoalResponse.REJECT
            self._busy = True
            return GoalResponse.ACCEPT

    def _execute(self, goal_handle):
        try:
            return self._execute_goal(goal_handle)
        finally:
            with self._busy_lock:
                self._busy = False

    def _execute_goal(self, goal_handle):
        result = ExecutePush.Result()
        frame, start, end = conversions.push_from_msg(goal_handle.request.push)
        try:
            if frame not in ('', self.bin_frame):
                raise PushRefused(f"expected the push in frame '{self.bin_frame}', got "
                                  f"'{frame}'")
            if self.mode == 'real':
                result.success, result.message = self._execute_real(goal_handle, start, end,
                                                                    None)
            else:
                result.success, result.message = self._execute_sim(goal_handle, start, end)
        except (ValueError, pybullet.error) as exc:
            # Bad goals (and a simulator error on one goal) end that goal, not the node.
            result.success, result.message = False, f'push refused: {exc}'
        if not result.success:
            self.get_logger().warn(result.message)
        if goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif result.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    def _execute_sim(self, goal_handle, start, end):
        def feedback(progress, tcp):
            goal_handle.publish_feedback(ExecutePush.Feedback(
                progress=float(progress), tcp=conversions.point_msg(tcp)))

        with self.lock:
            self._last_frame = None
            outcome = self.cell.execute_push(
                start, end, feedback=feedback,
                should_cancel=lambda: goal_handle.is_cancel_requested)
        if outcome.arm:
            self.state_pub.publish(String(data=self.cell.state().to_json()))
            self._publish_cloud()
        return outcome.success, outcome.message

    def destroy_node(self):
        if self.mode == 'sim' and hasattr(self, 'cell'):
            self.cell.close()
        elif hasattr(self, '_kin_client') and pybullet.isConnected(self._kin_client):
            pybullet.disconnect(self._kin_client)
        super().destroy_node()


def main(args=None):
    rclpy.init(args=args)
    node = None
    try:
        node = DriverNode()
        executor = MultiThreadedExecutor(num_threads=3)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


__all__ = ['DriverNode', 'main']
