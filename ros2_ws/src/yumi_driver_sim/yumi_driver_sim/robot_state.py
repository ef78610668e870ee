"""Is the robot ready to move? The controller state abb_ros2's RWS client reports (no rclpy).

abb_ros2's ``abb_rws_client`` (node ``rws_client``) polls the controller over RWS
(``polling_rate``, 5 Hz by default) and publishes, stamped with its clock:

- ``~/system_states`` (``abb_robot_msgs/msg/SystemState``): ``motors_on``,
  ``auto_mode``, ``rapid_running`` and the RAPID tasks;
- ``~/sm_addin/runtime_states`` (``abb_rapid_sm_addin_msgs/msg/RuntimeState``, only
  with the StateMachine Add-In): per RAPID task ``sm_state`` and ``egm_action``; EGM
  joint motion runs when a task is in ``SM_STATE_RUN_EGM_ROUTINE`` with
  ``EGM_ACTION_RUN_JOINT``.

:class:`RobotStateMonitor` keeps the latest of both (with their receipt times) and says
why the robot is not ready, or ''. After an e-stop or a lost EGM session ``/joint_states``
keep arriving frozen with fresh stamps, so only this state tells that the arm cannot move.
"""

from dataclasses import dataclass, field
import threading

#: abb_rapid_sm_addin_msgs/msg/StateMachineState constants (gbartyzel/abb_ros2_msgs).
SM_STATE_RUN_EGM_ROUTINE = 5
EGM_ACTION_RUN_JOINT = 3
SM_STATE_NAMES = {1: 'UNKNOWN', 2: 'IDLE', 3: 'INITIALIZE', 4: 'RUN_RAPID_ROUTINE',
                  5: 'RUN_EGM_ROUTINE'}
EGM_ACTION_NAMES = {1: 'UNKNOWN', 2: 'NONE', 3: 'RUN_JOINT', 4: 'RUN_POSE', 5: 'STOP',
                    6: 'START_STREAM', 7: 'STOP_STREAM'}


@dataclass
class _Latest:
    received: float = float('-inf')
    values: dict = field(default_factory=dict)


class RobotStateMonitor:
    """The latest RWS system and runtime states, checked against what a motion needs.

    Parameters
    ----------
    tasks : sequence of str
        The RAPID tasks that must run EGM joint motion (the YuMi's two arms).
    timeout : float
        Seconds after which a state not received again counts as lost.
    names : (str, str)
        The two topics, for messages.
    """

    def __init__(self, tasks, timeout: float, names=('system_states', 'runtime_states')):
        self.tasks = tuple(tasks)
        self.timeout = float(timeout)
        self.names = tuple(names)
        self._lock = threading.Lock()
        self._system = _Latest()
        self._runtime = _Latest()

    def update_system(self, received: float, motors_on: bool, auto_mode: bool,
                      rapid_running: bool) -> None:
        with self._lock:
            self._system = _Latest(received, {'motors on': bool(motors_on),
                                              'AUTO mode': bool(auto_mode),
                                              'RAPID running': bool(rapid_running)})

    def update_runtime(self, received: float, machines) -> None:
        """``machines``: iterable of (rapid_task, sm_state, egm_action)."""
        with self._lock:
            self._runtime = _Latest(received, {str(t): (int(s), int(a))
                                               for t, s, a in machines})

    def not_ready(self, now: float) -> str:
        """'' when motors are on, AUTO, RAPID running and EGM runs on every task; else why."""
        with self._lock:
            system, runtime = self._system, self._runtime
        for latest, name in ((system, self.names[0]), (runtime, self.names[1])):
            if latest.received == float('-inf'):
                return f'no {name} received yet (is abb_rws_client running?)'
            age = now - latest.received
            if age > self.timeout:
                return (f'{name} not received for {age:.2f} s (robot_state_timeout '
                        f'{self.timeout} s)')
        for what, ok in system.values.items():
            if not ok:
                return f'RWS reports {what}: false'
        for task in self.tasks:
            if task not in runtime.values:
                return (f'no StateMachine runtime state for RAPID task {task} (tasks: '
                        f'{sorted(runtime.values)})')
            sm_state, action = runtime.values[task]
            if sm_state != SM_STATE_RUN_EGM_ROUTINE or action != EGM_ACTION_RUN_JOINT:
                return (f'EGM joint motion not active on {task}: sm_state '
                        f'{SM_STATE_NAMES.get(sm_state, sm_state)}, egm_action '
                        f'{EGM_ACTION_NAMES.get(action, action)}')
        return ''


__all__ = ['EGM_ACTION_RUN_JOINT', 'RobotStateMonitor', 'SM_STATE_RUN_EGM_ROUTINE']
