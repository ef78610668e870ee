"""The YuMi SmartGripper over abb_ros2's RWS client (``gripper:=rws_smart_gripper``).

abb_ros2's ``abb_rws_client`` (launched as ``rws_client``) offers, when the controller
runs the RobotWare StateMachine Add-In with the SmartGripper option:

- ``/rws_client/set_sg_command`` (``abb_rapid_sm_addin_msgs/srv/SetSGCommand``: request
  ``task``, ``command``, ``target_position`` in mm; response ``result_code``,
  ``message``): writes the command into the RAPID task's SmartGripper symbols;
- ``/rws_client/run_sg_routine`` (``abb_robot_msgs/srv/TriggerWithResultCode``):
  runs the commanded routine (RAPID must be running).

One gripper step is one ``set_sg_command``, then ``run_sg_routine``. The add-in's RAPID
module ``TRobSG`` keeps one ``command_input`` per task, runs it and then sets it back to
NONE (0): a sequence (INITIALIZE, then CALIBRATE) is run step by step, each next step
only once ``command_input`` reads NONE again (``~/get_rapid_num``), or a second command
would overwrite the first before it ran. A
``result_code`` of RC_SUCCESS means the RAPID routine was run, not that the fingers
moved: the step is verified only where RWS offers the gripper's state, a RAPID num the
cell's program keeps (``sg_position_module`` / ``sg_position_symbol``) read with
``~/get_rapid_num``; otherwise the step's message says it is unverified. The
message packages come with abb_ros2 (``gbartyzel/abb_ros2_msgs``), not from PyPI or apt
here: they are imported only when this interface is built, and a missing package raises
:class:`GripperUnavailable` with what to install (the node then refuses every live grasp;
it never reports a grasp it could not command). ``result_code`` 1 is RC_SUCCESS in
abb_robot_msgs/msg/ServiceResponses; anything else fails the step with the controller's
message.
"""

import importlib
import threading
import time

from push_core.gripper import SG_MAX_TARGET_MM, sg_target_from_opening

#: abb_rapid_sm_addin_msgs/srv/SetSGCommand enumeration.
SG_COMMANDS = {'INITIALIZE': 3, 'CALIBRATE': 4, 'MOVE_TO': 5, 'GRIP_IN': 6, 'GRIP_OUT': 7,
               'BLOW_ON_1': 8, 'BLOW_OFF_1': 10, 'VACUUM_ON_1': 12, 'VACUUM_OFF_1': 14}
#: abb_robot_msgs/msg/ServiceResponses RC_SUCCESS (gbartyzel/abb_ros2_msgs).
RESULT_SUCCESS = 1
#: Jaw opening before a parallel-jaw approach: the grasp width plus this, m (less where
#: the jaws open no further; the width itself is never cut).
OPEN_MARGIN = 0.010
#: Initialise, then calibrate, each SmartGripper once when the node activates.
INIT_STEPS = [('INITIALIZE', 0.0), ('CALIBRATE', 0.0)]
#: The StateMachine Add-In's SmartGripper module and its command symbol (NONE = 0 once the
#: routine ran).
SG_MODULE, SG_COMMAND_SYMBOL = 'TRobSG', 'command_input'
#: Seconds between reads of ``command_input`` while a step runs.
SG_POLL_PERIOD = 0.05


def poll(read, done, timeout: float) -> tuple:
    """``read()`` (an (ok, value, message) of :meth:`RwsSmartGripper.read_num`) every
    :data:`SG_POLL_PERIOD` s until ``done(answer)`` or ``timeout`` s passed; the last
    answer."""
    deadline = time.monotonic() + timeout
    while True:
        answer = read()
        if done(answer) or time.monotonic() >= deadline:
            return answer
        time.sleep(SG_POLL_PERIOD)


class GripperUnavailable(RuntimeError):
    """The SmartGripper interface cannot be used here (message says why)."""


def gripper_steps(kind: str, width: float, target_is_gap: bool = False) -> tuple:
    """([(command, target mm)] before the approach, [...] at the grasp) for a grasp.

    Parallel jaw: open to the grasp width plus :data:`OPEN_MARGIN` (MOVE_TO, within the
    SmartGripper's range: :func:`push_core.gripper.sg_target_from_opening`), then
    GRIP_IN (the SmartGripper closes until it holds with its force limit). Suction:
    nothing before (the cup is passive), VACUUM_ON_1 at the contact.

    Raises
    ------
    ValueError
        An unknown kind, or a width the jaws cannot open to.
    """
    if kind == 'parallel_jaw':
        target = sg_target_from_opening(width, target_is_gap)   # beyond the range: refused
        target = min(target + sg_target_from_opening(OPEN_MARGIN, target_is_gap),
                     SG_MAX_TARGET_MM)
        return [('MOVE_TO', target)], [('GRIP_IN', 0.0)]
    if kind == 'suction':
        return [], [('VACUUM_ON_1', 0.0)]
    raise ValueError(f"expected grasp kind 'parallel_jaw' or 'suction', got {kind!r}")


def release_steps(kind: str, width: float, target_is_gap: bool = False) -> list:
    """[(command, target mm)] that let go of the object at the place pose.

    Parallel jaw: the opening step of the approach again (MOVE_TO the grasp width plus
    :data:`OPEN_MARGIN`, so it is read back like that one). Suction: VACUUM_OFF_1.

    Raises
    ------
    ValueError
        As :func:`gripper_steps`.
    """
    open_steps, _ = gripper_steps(kind, width, target_is_gap)
    return open_steps if kind == 'parallel_jaw' else [('VACUUM_OFF_1', 0.0)]


def jaw_verdict(target: float, read: tuple | None, tolerance: float) -> tuple[bool, str]:
    """(ok, message) of a jaw step from what RWS read back.

    Parameters
    ----------
    target : float
        The commanded MOVE_TO target, mm.
    read : tuple or None
        ``(ok, value mm, message)`` of :meth:`RwsSmartGripper.read_num`; None where the
        cell offers no jaw position (``sg_position_symbol`` ''): the step is then
        unverified, not failed (RWS only said the routine ran).
    tolerance : float
        Largest accepted ``|value - target|``, mm.
    """
    if read is None:
        return True, ('gripper steps unverified: RWS reports only that the routine ran '
                      '(set sg_position_module/sg_position_symbol to read the jaws back)')
    ok, value, message = read
    if not ok:
        return False, f'reading the jaws back: {message}'
    if not abs(value - target) <= tolerance:     # NaN fails too
        return False, (f'jaws at {value:.1f} mm read back, commanded {target:.1f} mm '
                       f'(sg_position_tolerance {tolerance} mm)')
    return True, f'jaws read back at {value:.1f} mm (commanded {target:.1f} mm)'


class RwsSmartGripper:
    """Clients of ``<namespace>/set_sg_command`` and ``<namespace>/run_sg_routine``.

    Raises
    ------
    GripperUnavailable
        When abb_rapid_sm_addin_msgs or abb_robot_msgs cannot be imported.
    """

    def __init__(self, node, namespace: str = '/rws_client', callback_group=None):
        try:
            self._set_type = importlib.import_module(
                'abb_rapid_sm_addin_msgs.srv').SetSGCommand
            self._run_type = importlib.import_module(
                'abb_robot_msgs.srv').TriggerWithResultCode
            self._num_type = importlib.import_module('abb_robot_msgs.srv').GetRAPIDNum
        except ImportError as exc:
            raise GripperUnavailable(
                'gripper:=rws_smart_gripper needs abb_rapid_sm_addin_msgs and abb_robot_msgs '
                '(abb_ros2_msgs, built with abb_ros2 on the cell), which are not importable '
                f'here ({exc})') from None
        ns = namespace.rstrip('/')
        self.names = (f'{ns}/set_sg_command', f'{ns}/run_sg_routine')
        self._set = node.create_client(self._set_type, self.names[0],
                                       callback_group=callback_group)
        self._run = node.create_client(self._run_type, self.names[1],
                                       callback_group=callback_group)
        self._num = node.create_client(self._num_type, f'{ns}/get_rapid_num',
                                       callback_group=callback_group)

    def run(self, task: str, steps: list, timeout: float) -> tuple[bool, str]:
        """Command each (command, target mm) of ``steps`` on ``task``, then run them."""
        if not steps:
            return True, 'no gripper step'
        for client, name in ((self._set, self.names[0]), (self._run, self.names[1])):
            if not client.service_is_ready():
                return False, f'no service {name} (is abb_rws_client running?)'
        message = ''
        for i, (command, target) in enumerate(steps):
            if i and not self._ran(task, timeout):
                return False, (f'{steps[i - 1][0]} on {task} did not finish within '
                               f'{timeout} s ({SG_MODULE}/{SG_COMMAND_SYMBOL} never read '
                               f'NONE); {command} not sent')
            request = self._set_type.Request(task=task, command=SG_COMMANDS[command],
                                             target_position=float(target))
            ok, message, _ = self._call(self._set, request, timeout, f'{command} on {task}')
            if not ok:
                return False, message
            ok, message, _ = self._call(self._run, self._run_type.Request(), timeout,
                                        f'run_sg_routine ({command} on {task})')
            if not ok:
                return False, message
        return True, message

    def _ran(self, task: str, timeout: float) -> bool:
        """Did the task's last routine end (``command_input`` back to NONE) within
        ``timeout`` s?"""
        def idle(answer):
            return answer[0] and answer[1] == 0.0
        return idle(poll(lambda: self.read_num(task, SG_MODULE, SG_COMMAND_SYMBOL, timeout),
                         idle, timeout))

    def read_num(self, task: str, module: str, symbol: str,
                 timeout: float) -> tuple[bool, float, str]:
        """(ok, value, message) of the RAPID num ``task/module/symbol`` (get_rapid_num)."""
        request = self._num_type.Request()
        request.path.task, request.path.module, request.path.symbol = task, module, symbol
        what = f'get_rapid_num {task}/{module}/{symbol}'
        if not self._num.service_is_ready():
            return False, float('nan'), f'{what}: no service (is abb_rws_client running?)'
        ok, message, answer = self._call(self._num, request, timeout, what)
        return ok, (float(answer.value) if ok else float('nan')), message

    @staticmethod
    def _call(client, request, timeout: float, what: str) -> tuple[bool, str, object]:
        """(ok, message, answer or None) of one call; ok = answered with RC_SUCCESS."""
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _: done.set())
        if not done.wait(timeout) or future.result() is None:
            client.remove_pending_request(future)
            return False, f'{what}: no answer within {timeout} s', None
        answer = future.result()
        if answer.result_code != RESULT_SUCCESS:
            return False, f'{what}: result_code {answer.result_code} ({answer.message})', answer
        return True, f'{what}: ok', answer
