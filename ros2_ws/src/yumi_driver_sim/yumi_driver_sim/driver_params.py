"""driver_node's parameters as frozen dataclasses, and their validation (no rclpy).

Three groups, declared by the node from these defaults (nothing is repeated there):

- every mode: ``mode``, ``bin_frame``, ``cache_dir``, ``place_pose``
  (:class:`DriverParams`) and the
  cell layout and safety limits (the fields of
  :class:`~yumi_motion.cell_layout.CellLayout`);
- ``mode:=sim``: :mod:`yumi_driver_sim.sim_params` (the simulated world's camera and
  heap; this module imports nothing of the world, so the real mode does not either);
- ``mode:=real``: :class:`RealParams` (abb_ros2's YuMi controller and the tolerances
  that decide whether the arm arrived).
"""

from dataclasses import dataclass, fields
import math

from push_core.constants import DEFAULT_BIN_FRAME
from push_core.params import replace_known
from yumi_motion.grasp_motion import check_place_pose, DEFAULT_PLACE_POSE
from yumi_motion.yumi import ARMS, joint_name

MODES = ('sim', 'real')
#: Gripper interfaces of the real mode.
GRIPPERS = ('none', 'rws_smart_gripper')
#: abb_ros2's joint_trajectory_controller (ros2_controllers, Jazzy): '~/joint_trajectory'
#: and '<name>/follow_joint_trajectory' of the controller named in abb_control.launch.py.
DEFAULT_TRAJECTORY_TOPIC = '/joint_trajectory_controller/joint_trajectory'
DEFAULT_ACTION_NAME = '/joint_trajectory_controller/follow_joint_trajectory'
#: abb_ros2's sample RAPID (robot_studio_resources/TRob1Main.mod) activates EGM joint
#: motion with ``\MaxSpeedDeviation:=20.0`` (deg/s): faster commands are not followed.
EGM_SAMPLE_MAX_SPEED = math.radians(20.0)


def default_controller_joints(prefix: str = '') -> tuple:
    """The 14 joints of abb_ros2's YuMi controller, in its ros2_control order.

    ``robl_joint_1..7`` then ``robr_joint_1..7`` (abb_irb14000_support, PR #86), each
    with ``prefix`` prepended.
    """
    return tuple(joint_name(arm, n, prefix) for arm in ARMS for n in range(1, 8))


@dataclass(frozen=True)
class DriverParams:
    """Parameters of both modes (the layout's fields are declared beside them)."""

    mode: str = 'sim'
    bin_frame: str = DEFAULT_BIN_FRAME
    cache_dir: str = ''
    #: Configure and activate the lifecycle node at start (false: wait for
    #: ``ros2 lifecycle set /driver_node configure`` and ``activate``).
    autostart: bool = True
    #: Where a grasp puts the object (bin frame, x y z qx qy qz qw: the fingertip, tool
    #: pointing down): an output bin outside the bin, within the layout's
    #: place_min..place_max (:func:`yumi_motion.grasp_motion.check_place_pose`).
    place_pose: tuple = DEFAULT_PLACE_POSE


@dataclass(frozen=True)
class RealParams:
    """``mode:=real``: the abb_ros2 YuMi controller and what counts as arrived.

    Attributes
    ----------
    trajectory_topic : str
        The JointTrajectory topic of the controller.
    joint_prefix : str
        Prepended to ``robl_joint_N`` / ``robr_joint_N``.
    joint_states_topic : str
    controller_joints : tuple of str
        The controller's joints in order; () means :func:`default_controller_joints`
        with ``joint_prefix``. Every trajectory names all of them.
    dry_run : bool
        Plan, check and log only; nothing is sent.
    start_delay : float
        Seconds added before the first waypoint (the controller starts from the arm's
        actual state).
    joint_state_timeout : float
        Joint states older than this (seconds) are stale: refused before a push, a
        fault during one.
    wait_for_execution : bool
        Follow the motion on /joint_states (false: answer at once, success=false,
        that the trajectory was sent and its arrival not checked; not for the cell).
    goal_tolerance : float
        Every joint of the moving arm within this of the final point (rad) = arrived.
    goal_time_slack : float
        Seconds after the trajectory's duration the arm may still arrive.
    path_tolerance : float
        Largest |actual - desired| (rad, any controller joint) during the motion.
    monitor_rate : float
        Hz at which the motion is checked against /joint_states.
    use_action : bool
        Send the trajectory as a control_msgs FollowJointTrajectory goal to
        ``action_name`` and take its result into account (needs control_msgs).
    action_name : str
    gripper : str
        'none' (grasps are refused unless dry_run) or 'rws_smart_gripper' (the YuMi
        SmartGripper over abb_ros2's RWS client; needs abb_ros2's message packages).
    rws_namespace : str
        Where abb_rws_client serves set_sg_command and run_sg_routine.
    sg_task_left, sg_task_right : str
        The RAPID tasks of the arms' grippers (YuMi: T_ROB_L, T_ROB_R; check
        get_robot_controller_description on the cell).
    gripper_timeout : float
        Longest wait for each RWS answer, s.
    gripper_time : float
        Seconds given to the gripper after GRIP_IN / VACUUM_ON before the lift.
    sg_target_is_gap : bool
        The SmartGripper program's MOVE_TO target is the gap between the fingers (true)
        or one finger's travel (false, the default); check it on the cell.
    gripper_init_on_start : bool
        INITIALIZE and CALIBRATE both SmartGrippers when the node activates (live only).
    sg_position_module, sg_position_symbol : str
        A RAPID num holding the jaw position (mm) that ``~/get_rapid_num`` reads back
        after each jaw step; '' (default) = not read back, the result says unverified.
    sg_position_tolerance : float
        mm between that position and the target for a verified MOVE_TO.
    robot_state_check : bool
        Move only while abb_rws_client reports motors on, AUTO, RAPID running and EGM
        joint motion on both arms' tasks; losing any mid-motion holds and fails the
        motion (false only for stand-ins without RWS).
    robot_state_timeout : float
        Seconds after which an RWS state not received again counts as lost.
    max_joint_velocity : float
        rad/s, every joint: trajectories are slowed to it (default abb_ros2's sample
        EGM ``MaxSpeedDeviation``, 20 deg/s).
    speed_override : float
        (0, 1], settable at run time: the fraction of every speed used.
    """

    trajectory_topic: str = DEFAULT_TRAJECTORY_TOPIC
    joint_prefix: str = ''
    joint_states_topic: str = '/joint_states'
    controller_joints: tuple = ()
    dry_run: bool = True
    start_delay: float = 0.5
    joint_state_timeout: float = 0.2
    wait_for_execution: bool = True
    goal_tolerance: float = 0.01
    goal_time_slack: float = 1.0
    path_tolerance: float = 0.2
    monitor_rate: float = 50.0
    use_action: bool = False
    action_name: str = DEFAULT_ACTION_NAME
    gripper: str = 'none'
    rws_namespace: str = '/rws_client'
    sg_task_left: str = 'T_ROB_L'
    sg_task_right: str = 'T_ROB_R'
    gripper_timeout: float = 5.0
    gripper_time: float = 1.0
    sg_target_is_gap: bool = False
    gripper_init_on_start: bool = True
    sg_position_module: str = ''
    sg_position_symbol: str = ''
    sg_position_tolerance: float = 2.0
    robot_state_check: bool = True
    robot_state_timeout: float = 0.6
    max_joint_velocity: float = EGM_SAMPLE_MAX_SPEED
    speed_override: float = 1.0

    def joints(self) -> tuple:
        """The controller joints (the default 14 with ``joint_prefix`` if unset)."""
        return tuple(self.controller_joints) or default_controller_joints(self.joint_prefix)


DRIVER_PARAM_NAMES = tuple(f.name for f in fields(DriverParams))
REAL_PARAM_NAMES = tuple(f.name for f in fields(RealParams))
#: Real-mode parameters that may change on a running node (they apply to the next push).
REAL_RUNTIME_NAMES = ('goal_tolerance', 'goal_time_slack', 'path_tolerance',
                      'joint_state_timeout', 'speed_override', 'place_pose')
SIM_RUNTIME_NAMES = ('heap_seed', 'n_objects', 'heap_file', 'place_pose')


def check_driver_params(params: DriverParams) -> DriverParams:
    """Raise ValueError on an unknown mode or an empty bin frame."""
    if params.mode not in MODES:
        raise ValueError(f"expected mode 'sim' or 'real', got {params.mode!r}")
    if not isinstance(params.bin_frame, str) or not params.bin_frame:
        raise ValueError(f'expected a non-empty bin_frame, got {params.bin_frame!r}')
    return params


def check_place_param(pose, layout) -> tuple:
    """``pose`` (driver_node's ``place_pose``) as 7 floats, checked against ``layout``.

    Raises
    ------
    ValueError
        (GraspRefused) Naming what is wrong: not 7 finite values, inside the bin, tilted,
        or outside the layout's place limits.
    """
    try:
        values = tuple(float(v) for v in pose)
    except (TypeError, ValueError):
        raise ValueError(f'expected place_pose as 7 numbers, got {pose!r}') from None
    check_place_pose(values, layout)
    return values


#: Upper bounds of the real driver's tolerances and times (inclusive). Beyond them a
#: check stops meaning anything: a path tolerance of 10 rad never faults, a joint
#: state 3 s old is not "fresh", and a lost state or stalled arm must be held within
#: about 1 s (the monitor notices a timeout one period after it passes).
REAL_MAXIMA = {
    'goal_tolerance': 0.1,          # rad
    'path_tolerance': 1.0,          # rad
    'goal_time_slack': 10.0,        # s
    'joint_state_timeout': 1.0,     # s
    'robot_state_timeout': 1.0,     # s
    'start_delay': 5.0,             # s
    'gripper_timeout': 60.0,        # s
    'gripper_time': 10.0,           # s
    'sg_position_tolerance': 10.0,  # mm
}
#: The monitor's rate bounds, Hz: at least 10 (a fault seen within 0.1 s), at most 1000.
MONITOR_RATE_RANGE = (10.0, 1000.0)


def check_real_params(params: RealParams) -> RealParams:
    """Raise ValueError on tolerances or times not positive or above
    :data:`REAL_MAXIMA`, a monitor rate outside :data:`MONITOR_RATE_RANGE`, or bad joint
    lists."""
    for name in ('goal_tolerance', 'path_tolerance', 'joint_state_timeout', 'monitor_rate',
                 'gripper_timeout', 'robot_state_timeout', 'max_joint_velocity',
                 'sg_position_tolerance'):
        value = getattr(params, name)
        if isinstance(value, bool) or not (isinstance(value, (int, float))
                                           and math.isfinite(value) and value > 0):
            raise ValueError(f'expected {name} > 0, got {value!r}')
    for name in ('goal_time_slack', 'start_delay', 'gripper_time'):
        value = getattr(params, name)
        if isinstance(value, bool) or not (isinstance(value, (int, float))
                                           and math.isfinite(value) and value >= 0):
            raise ValueError(f'expected {name} >= 0 s, got {value!r}')
    for name, top in REAL_MAXIMA.items():
        if getattr(params, name) > top:
            raise ValueError(f'expected {name} <= {top:g}, got {getattr(params, name)!r}')
    low, high = MONITOR_RATE_RANGE
    if not low <= params.monitor_rate <= high:
        raise ValueError(f'expected monitor_rate in [{low:g}, {high:g}] Hz, got '
                         f'{params.monitor_rate!r}')
    override = params.speed_override
    if isinstance(override, bool) or not (isinstance(override, (int, float))
                                          and 0.0 < override <= 1.0):
        raise ValueError(f'expected speed_override in (0, 1], got {override!r}')
    if params.goal_tolerance >= params.path_tolerance:
        raise ValueError(f'expected goal_tolerance < path_tolerance, got '
                         f'{params.goal_tolerance} and {params.path_tolerance}')
    joints = params.joints()
    if not all(isinstance(j, str) and j for j in joints) or len(set(joints)) != len(joints):
        raise ValueError(f'expected controller_joints as distinct non-empty names, got '
                         f'{list(joints)}')
    for name in ('trajectory_topic', 'joint_states_topic', 'action_name', 'rws_namespace',
                 'sg_task_left', 'sg_task_right'):
        if not getattr(params, name):
            raise ValueError(f'expected a non-empty {name}')
    if params.gripper not in GRIPPERS:
        raise ValueError(f'expected gripper in {GRIPPERS}, got {params.gripper!r}')
    return params


def real_params_from_values(values: dict, base: RealParams) -> RealParams:
    """``base`` with ``values`` applied (unknown keys ignored), validated as a whole."""
    return check_real_params(replace_known(base, values, REAL_PARAM_NAMES))


def sim_time_error(mode: str, use_sim_time) -> str:
    """'' unless ``use_sim_time`` is true in real mode: the real driver's ages (joint
    states, robot state, the trajectory's start) must run on the wall clock; on /clock,
    absent or frozen on a cell, nothing would ever go stale."""
    if mode == 'real' and bool(use_sim_time):
        return ('use_sim_time must be false in real mode: joint state and robot state ages '
                'would run on /clock, and with /clock absent or frozen nothing goes stale')
    return ''


def runtime_change_error(names, mode: str) -> str:
    """'' if every name may change at run time in ``mode``, else the reason it may not."""
    allowed = set(SIM_RUNTIME_NAMES if mode == 'sim' else REAL_RUNTIME_NAMES)
    allowed.add('use_sim_time')
    for name in names:
        if name not in allowed:
            return (f'{name} is read at start-up; restart the node to change it (may change '
                    f'at run time in {mode} mode: {", ".join(sorted(allowed))})')
    return ''
