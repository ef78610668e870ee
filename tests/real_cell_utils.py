"""Helpers for tests against the 14-joint controller STAND-IN (tests/standins/).

``start_standin(ros_env, **params)`` starts the stand-in process; ``Cell(node, ros_env)``
is the test's view of the real-mode graph (joint states and trajectories with their
stamps, pushes, parameters, reset).
"""

import pathlib
import subprocess
import sys
import time

import graph_utils
from graph_utils import call_service, spin_until, wait_until_driver_has_joint_states
import numpy as np

STANDINS = pathlib.Path(__file__).resolve().parent / 'standins'
STANDIN = STANDINS / 'yumi_controller_standin.py'
RWS_STANDIN = STANDINS / 'rws_client_standin.py'
TRAJECTORY_TOPIC = '/joint_trajectory_controller/joint_trajectory'
START, END = (-0.06, 0.02, 0.015), (0.06, 0.02, 0.015)
#: Fast motions keep the tests short: the whole push lasts about 3 s. The controller
#: stand-in has no EGM speed bound (max_joint_velocity above the joints' own limits) and
#: no RWS (robot_state_check off; tests/test_driver_rws_graph.py runs with it on).
DRIVER = {'mode': 'real', 'dry_run': False, 'joint_speed_scale': 1.0, 'push_speed': 0.15,
          'approach_speed': 0.25, 'start_delay': 0.2, 'goal_time_slack': 0.5,
          'robot_state_check': False, 'max_joint_velocity': 10.0}
#: The bound on "within 1 s of the fault", test side (includes two DDS hops).
FAULT_BOUND = 1.0
#: Subscription depth of the test's view: 4 s of 125 Hz joint states, so none is lost
#: while this process is busy (it handles them later, in order).
DEPTH = 500


def yumi_home():
    """The 14 controller joints (robl 1..7, robr 1..7) at the driver's home pose."""
    from yumi_motion.yumi import CHAIN_ORDER, YumiKinematics
    return [float(YumiKinematics.home(arm)[CHAIN_ORDER.index(n)])
            for arm in ('left', 'right') for n in range(1, 8)]


def start_standin(ros_env, script=STANDIN, **params):
    """Start a stand-in process (default the controller's; stopped at teardown)."""
    from graph_launch import param_text
    args = [sys.executable, str(script), '--ros-args']
    if script == STANDIN:
        params = {'initial_positions': yumi_home(), **params}
    for name, value in params.items():
        args += ['-p', f'{name}:={param_text(value)}']
    log = open(ros_env.log_dir / f'standin-{len(ros_env.processes)}.log', 'w')
    proc = subprocess.Popen(args, env=ros_env.env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    proc.log_file, proc.log_path = log, log.name
    ros_env.processes.append(proc)
    return proc


def push_goal(start=START, end=END):
    return graph_utils.push_goal(start, end)


class Cell:
    """The test's view of the graph: joint states and trajectories with arrival times."""

    def __init__(self, node, ros_env):
        from push_interfaces.action import ExecutePush
        from rclpy.action import ActionClient
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory
        self.node = node
        self.states, self.trajectories = [], []
        node.create_subscription(JointState, '/joint_states',
                                 lambda m: self.states.append((stamp(m), m)), DEPTH)
        node.create_subscription(JointTrajectory, TRAJECTORY_TOPIC,
                                 lambda m: self.trajectories.append((stamp(m), m)), DEPTH)
        self.client = ActionClient(node, ExecutePush, '/execute_push')
        # check_alive raises at once if a node process died.
        assert spin_until(node, lambda: ros_env.check_alive() or (
            self.states and self.client.server_is_ready()), 60.0)
        wait_until_driver_has_joint_states(node, self.client)

    def send(self, start=START, end=END):
        sent = self.client.send_goal_async(push_goal(start, end))
        assert spin_until(self.node, sent.done, 30.0) and sent.result().accepted
        return sent.result()

    def result(self, handle, timeout=30.0):
        """(status, result, ROS time in seconds when the result arrived here)."""
        done = handle.get_result_async()
        assert spin_until(self.node, done.done, timeout)
        return done.result().status, done.result().result, time.time()

    def push(self, **kwargs):
        n = len(self.trajectories)
        handle = self.send(**kwargs)
        status, result, t_result = self.result(handle)
        assert spin_until(self.node, lambda: len(self.trajectories) > n, 5.0), result.message
        return status, result, t_result, self.trajectories[n]

    def state_at(self, t: float, timeout: float = 5.0):
        """The latest joint state stamped at or before ``t`` (ROS time, seconds).

        Spins until one stamped after ``t`` arrived first: when a result arrives, the
        states published before it may still wait in this process's queue.
        """
        assert spin_until(self.node, lambda: self.states and self.states[-1][0] > t, timeout)
        return [m for s, m in self.states if s <= t][-1]

    def set_params(self, node_name, **values):
        from rclpy.parameter import Parameter
        from rcl_interfaces.srv import SetParameters
        req = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg()
                                                for k, v in values.items()])
        reply = call_service(self.node, SetParameters, f'/{node_name}/set_parameters', req)
        assert all(r.successful for r in reply.results), reply

    def reset(self):
        from std_srvs.srv import Trigger
        self.set_params('joint_trajectory_controller', fault='none')
        assert call_service(self.node, Trigger, '/joint_trajectory_controller/reset',
                            Trigger.Request()).success
        n = len(self.states)
        assert spin_until(self.node, lambda: len(self.states) > n + 5, 10.0)


def stamp(msg):
    """Header stamp in seconds (ROS time: the system clock here)."""
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def trajectory(msg, start):
    """(names, desired(t) over a 1 ms grid, grid, duration) of a received trajectory."""
    from yumi_driver_sim.conversions import positions_from_trajectory_msg
    names, q, t = positions_from_trajectory_msg(msg)
    grid = np.arange(0.0, t[-1] + 1e-3, 1e-3)
    times, path = np.concatenate([[0.0], t]), np.vstack([np.asarray(start)[None], q])
    desired = np.stack([np.interp(grid, times, path[:, j]) for j in range(len(names))], 1)
    return names, desired, grid, float(t[-1])


def first_time_above(error, grid, tolerance):
    return float(grid[np.flatnonzero(np.max(error, axis=1) > tolerance)[0]])


def positions(state_msg, names):
    return np.array([state_msg.position[list(state_msg.name).index(n)] for n in names])
