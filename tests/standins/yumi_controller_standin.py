"""STAND-IN for abb_ros2's YuMi joint_trajectory_controller + joint_state_broadcaster.

Not the real driver: a test process that behaves, on the interfaces driver_node uses,
as ros2_controllers' JointTrajectoryController (Jazzy) and JointStateBroadcaster do
with abb_ros2's YuMi (read from ros2_controllers branch jazzy,
joint_trajectory_controller.cpp, and abb_ros2's bring-up):

- node ``joint_trajectory_controller``, subscribing ``~/joint_trajectory``
  (``/joint_trajectory_controller/joint_trajectory``), 14 joints by default
  (``robl_joint_1..7``, ``robr_joint_1..7``), ``allow_partial_joints_goal: false``:
  a trajectory that does not name every joint is rejected with the controller's own
  error text ("Joints on incoming trajectory don't match the controller joints."),
  as are an empty one ("Empty trajectory received."), unknown joint names and times
  that do not strictly increase;
- an accepted trajectory replaces the current one and is interpolated linearly in
  time (position-only waypoints) from the state at receipt (header stamp zero) or at
  the header stamp;
- ``/joint_states`` (position and velocity of every joint) at ``publish_rate`` Hz
  (default 125; the real broadcaster publishes at the controller manager's 250 Hz).

Faults, set by parameter (also at run time, ``ros2 param set``): ``fault`` is
``none``, ``stall`` (stop broadcasting /joint_states), ``stick`` (never move) or
``lag`` (follow the trajectory ``lag`` seconds late); it starts ``fault_after``
seconds after the next accepted trajectory starts and lasts until ``fault`` changes
or ``~/reset`` (a hold sent after the fault does not end it). ``~/reset`` (std_srvs/Trigger)
puts the joints back at ``initial_positions`` and forgets the trajectory.

    python tests/standins/yumi_controller_standin.py --ros-args \\
        -p initial_positions:=[...] -p fault:=stall -p fault_after:=1.0
"""

import threading
import time

import numpy as np
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

YUMI_JOINTS = [f'rob{side}_joint_{n}' for side in 'lr' for n in range(1, 8)]
FAULTS = ('none', 'stall', 'stick', 'lag')


def seconds(duration) -> float:
    return duration.sec + 1e-9 * duration.nanosec


class ControllerStandin(Node):
    """The 14-joint controller stand-in (see the module docstring)."""

    def __init__(self):
        super().__init__('joint_trajectory_controller')
        self.joints = list(self.declare_parameter('joints', YUMI_JOINTS).value)
        initial = self.declare_parameter('initial_positions', [0.0] * len(self.joints)).value
        self.initial = np.array(initial, dtype=np.float64).reshape(len(self.joints))
        rate = float(self.declare_parameter('publish_rate', 125.0).value)
        self.fault = self.declare_parameter('fault', 'none').value
        self.fault_after = float(self.declare_parameter('fault_after', 0.0).value)
        self.lag = float(self.declare_parameter('lag', 0.0).value)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.lock = threading.Lock()
        self.current = self.initial.copy()
        self.traj = None          # (t0, start (m,), times (n,), positions (n, m))
        self.stuck = None
        self.fault_start = None   # when the fault set by parameter begins (monotonic)
        self._last = time.monotonic()
        self.accepted = self.rejected = 0
        self.pub = self.create_publisher(JointState, '/joint_states', 10)
        self.create_subscription(JointTrajectory, '~/joint_trajectory', self._on_trajectory,
                                 10)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_timer(1.0 / rate, self._publish)
        self.get_logger().info(f'STAND-IN joint_trajectory_controller: {self.joints} at '
                               f'{rate} Hz, fault {self.fault}')

    def _on_set_parameters(self, params) -> SetParametersResult:
        for p in params:
            if p.name == 'fault' and p.value not in FAULTS:
                return SetParametersResult(successful=False, reason=f'fault in {FAULTS}')
        with self.lock:
            for p in params:
                if p.name == 'fault':
                    self.fault, self.stuck, self.fault_start = p.value, None, None
                elif p.name == 'fault_after':
                    self.fault_after = float(p.value)
                elif p.name == 'lag':
                    self.lag = float(p.value)
        return SetParametersResult(successful=True)

    def _reject(self, text: str) -> None:
        self.rejected += 1
        self.get_logger().error(text)

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        """validate_trajectory_msg of ros2_controllers' JTC, then replace the trajectory."""
        if len(msg.joint_names) != len(self.joints):
            return self._reject("Joints on incoming trajectory don't match the controller "
                                'joints.')
        if not msg.points:
            return self._reject('Empty trajectory received.')
        unknown = [n for n in msg.joint_names if n not in self.joints]
        if unknown:
            return self._reject(f"Incoming joint {unknown[0]} doesn't match the "
                                "controller's joints.")
        times = np.array([seconds(p.time_from_start) for p in msg.points])
        if np.any(np.diff(times) <= 0):
            return self._reject('Time between points is not strictly increasing')
        if any(len(p.positions) != len(msg.joint_names) for p in msg.points):
            return self._reject('Mismatched positions size')
        cols = [list(msg.joint_names).index(n) for n in self.joints]
        positions = np.array([[p.positions[c] for c in cols] for p in msg.points])
        now = time.monotonic()
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        t0 = now if stamp == 0.0 else now - (self.get_clock().now().nanoseconds * 1e-9
                                             - stamp)
        with self.lock:
            self.current = self._state(now)
            self.traj = (t0, self.current.copy(), times, positions)
            if self.fault != 'none' and self.fault_start is None:
                self.fault_start = t0 + self.fault_after
            self.accepted += 1
        self.get_logger().info(f'accepted a trajectory of {len(times)} points, '
                               f'{times[-1]:.2f} s')

    def _fault_active(self, now: float) -> bool:
        return (self.fault != 'none' and self.fault_start is not None
                and now >= self.fault_start)

    def _state(self, now: float) -> np.ndarray:
        """Joint positions at ``now`` (the lock is held)."""
        if self.traj is None:
            return self.current
        active = self._fault_active(now)
        if active and self.fault == 'stick':
            if self.stuck is None:
                self.stuck = self.current.copy()
            return self.stuck
        t0, start, times, positions = self.traj
        t = now - t0 - (self.lag if active and self.fault == 'lag' else 0.0)
        all_t = np.concatenate([[0.0], times])
        path = np.vstack([start[None], positions])
        return np.array([np.interp(t, all_t, path[:, j]) for j in range(path.shape[1])])

    def _publish(self) -> None:
        now = time.monotonic()
        with self.lock:
            before = self.current
            self.current = self._state(now)
            stalled = self._fault_active(now) and self.fault == 'stall'
            dt = now - self._last
            self._last = now
        if stalled:
            return
        velocity = (self.current - before) / dt if dt > 0 else np.zeros_like(self.current)
        msg = JointState(name=list(self.joints), position=self.current.tolist(),
                         velocity=velocity.tolist())
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub.publish(msg)

    def _on_reset(self, _request, response):
        with self.lock:
            self.current, self.traj, self.stuck = self.initial.copy(), None, None
            self.fault_start = None
        response.success, response.message = True, 'joints at initial_positions'
        return response


def main():
    rclpy.init()
    node = None
    try:
        node = ControllerStandin()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
