"""STAND-IN for abb_ros2's RWS client (``abb_rws_client``, node ``rws_client``): not it.

A test process with the real node's names and types (abb_ros2's
``rws_state_publisher_ros.cpp`` and ``rws_service_provider_ros.cpp``; the types from
gbartyzel/abb_ros2_msgs, here the test-only copies of tests/interfaces):

- ``~/system_states`` (``abb_robot_msgs/msg/SystemState``: ``motors_on``, ``auto_mode``,
  ``rapid_running``, one RAPID task per arm) and ``~/sm_addin/runtime_states``
  (``abb_rapid_sm_addin_msgs/msg/RuntimeState``: per task ``sm_state`` and
  ``egm_action``) at ``polling_rate`` Hz (default 5, the real default), stamped now;
- ``~/set_sg_command`` (``abb_rapid_sm_addin_msgs/srv/SetSGCommand``),
  ``~/run_sg_routine`` (``abb_robot_msgs/srv/TriggerWithResultCode``) and
  ``~/get_rapid_num`` (``abb_robot_msgs/srv/GetRAPIDNum``: ``command_input`` reads the
  task's pending SmartGripper command, 0 (NONE) once the routine ran, as TRobSG keeps
  it; any other symbol the task's jaw position, the last MOVE_TO target once the
  routine ran); one command per task, a second set before the run replaces it;
  result_code 1
  (RC_SUCCESS), 3001 (not in AUTO) when ``auto_mode`` is false.

The controller's state is set by parameter, also at run time: ``motors_on``,
``auto_mode``, ``rapid_running``, ``egm`` (both tasks run EGM joint motion, else IDLE)
and ``publish`` (false: the client stops publishing, a lost RWS connection).
``jaw_offset`` (mm, default 0, also at run time) is a gripper fault: the jaws end that far
from a MOVE_TO target (fingers blocked), which only a read-back can tell.

    python tests/standins/rws_client_standin.py --ros-args -p egm:=false
"""

from abb_rapid_sm_addin_msgs.msg import RuntimeState, StateMachineState
from abb_rapid_sm_addin_msgs.srv import SetSGCommand
from abb_robot_msgs.msg import RAPIDTaskState, SystemState
from abb_robot_msgs.srv import GetRAPIDNum, TriggerWithResultCode
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

FLAGS = ('motors_on', 'auto_mode', 'rapid_running', 'egm', 'publish')
RC_SUCCESS, RC_NOT_IN_AUTO_MODE = 1, 3001


class RwsClientStandin(Node):
    """The RWS client stand-in (see the module docstring)."""

    def __init__(self):
        super().__init__('rws_client')
        self.tasks = list(self.declare_parameter('tasks', ['T_ROB_L', 'T_ROB_R']).value)
        self.flags = {name: bool(self.declare_parameter(name, True).value) for name in FLAGS}
        self.jaw_offset = float(self.declare_parameter('jaw_offset', 0.0).value)
        rate = float(self.declare_parameter('polling_rate', 5.0).value)
        self.add_on_set_parameters_callback(self._on_params)
        self.system_pub = self.create_publisher(SystemState, '~/system_states', 10)
        self.runtime_pub = self.create_publisher(RuntimeState, '~/sm_addin/runtime_states', 10)
        self.commands = {}       # task -> (command, target) set, not yet run
        self.jaws = {task: 0.0 for task in self.tasks}
        self.create_service(SetSGCommand, '~/set_sg_command', self._set_sg_command)
        self.create_service(TriggerWithResultCode, '~/run_sg_routine', self._run_sg_routine)
        self.create_service(GetRAPIDNum, '~/get_rapid_num', self._get_rapid_num)
        self.create_timer(1.0 / rate, self._publish)

    def _on_params(self, params) -> SetParametersResult:
        for p in params:
            if p.name in FLAGS:
                self.flags[p.name] = bool(p.value)
            elif p.name == 'jaw_offset':
                self.jaw_offset = float(p.value)
        return SetParametersResult(successful=True)

    def _publish(self) -> None:
        if not self.flags['publish']:
            return
        stamp = self.get_clock().now().to_msg()
        system = SystemState(motors_on=self.flags['motors_on'],
                             auto_mode=self.flags['auto_mode'],
                             rapid_running=self.flags['rapid_running'])
        system.header.stamp = stamp
        running = (RAPIDTaskState.EXECUTION_STATE_STARTED if self.flags['rapid_running']
                   else RAPIDTaskState.EXECUTION_STATE_STOPPED)
        system.rapid_tasks = [RAPIDTaskState(name=t, activated=True, execution_state=running,
                                             motion_task=True) for t in self.tasks]
        runtime = RuntimeState()
        runtime.header.stamp = stamp
        egm = self.flags['egm']
        runtime.state_machines = [StateMachineState(
            rapid_task=t,
            sm_state=(StateMachineState.SM_STATE_RUN_EGM_ROUTINE if egm
                      else StateMachineState.SM_STATE_IDLE),
            egm_action=(StateMachineState.EGM_ACTION_RUN_JOINT if egm
                        else StateMachineState.EGM_ACTION_NONE)) for t in self.tasks]
        self.system_pub.publish(system)
        self.runtime_pub.publish(runtime)

    def _refused(self, response):
        if not self.flags['auto_mode']:
            response.result_code = RC_NOT_IN_AUTO_MODE
            response.message = 'Robot controller is not in AUTO mode'
            return True
        return False

    def _set_sg_command(self, request, response):
        if self._refused(response):
            return response
        if request.task not in self.tasks:
            response.result_code = 4002
            response.message = 'RAPID task not found among known StateMachine Add-In instances'
            return response
        self.commands[request.task] = (request.command, float(request.target_position))
        self.get_logger().info(f'set_sg_command {request.task} {request.command} '
                               f'{request.target_position}')
        response.result_code = RC_SUCCESS
        return response

    def _run_sg_routine(self, request, response):
        if self._refused(response):
            return response
        for task, (command, target) in self.commands.items():
            if command == SetSGCommand.Request.SG_COMMAND_MOVE_TO:
                self.jaws[task] = target + self.jaw_offset
            elif command == SetSGCommand.Request.SG_COMMAND_GRIP_IN:
                self.jaws[task] = 0.0
            self.get_logger().info(f'run_sg_routine {task} {command}')
        self.commands.clear()
        response.result_code = RC_SUCCESS
        return response

    def _get_rapid_num(self, request, response):
        if request.path.symbol == 'command_input':   # TRobSG: NONE (0) once it ran
            response.value = float(self.commands.get(request.path.task, (0, 0.0))[0])
        else:
            response.value = float(self.jaws.get(request.path.task, 0.0))
        response.result_code = RC_SUCCESS
        return response


def main():
    rclpy.init()
    node = RwsClientStandin()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
