"""The YuMi (ABB IRB 14000) stand-in: a generated URDF, IK along a push, execution.

Kinematics, joint position and speed limits and the smart gripper layout are taken
from the ABB ROS 2 driver's description package, PickNikRobotics/abb_ros2,
``robot_specific_config/abb_irb14000_support/urdf/irb14000_macro.xacro`` (arm
mounting on the body), ``irb14000_arm_macro.xacro`` (joint origins, axes, limits;
chain order 1, 2, 7, 3, 4, 5, 6 as ABB numbers the joints) and
``smart_gripper_macro.xacro`` (gripper base 7 mm above tool0, prismatic fingers
0 to 25 mm each, 83.7 mm above the gripper base). The meshes are replaced by simple
cylinders and boxes. The fingers are 50 mm long boxes, 10 x 20 mm each, so the closed
jaws form the 20 x 20 x 50 mm pushing tool of docs/CONVENTIONS.md; the TCP is the
fingertip centre.

No rclpy here: the real-mode driver and the simulated cell both use
:class:`YumiKinematics` on a pybullet client.
"""

from dataclasses import dataclass
import math
import os
import tempfile

import numpy as np
from numpy.typing import ArrayLike, NDArray
from push_core.frames import check_point, matrix_from_pose
import pybullet
from scipy.spatial.transform import Rotation

ARMS = ('left', 'right')
ARM_PREFIX = {'left': 'robl_', 'right': 'robr_'}
# ABB numbering of the seven joints along the chain (the elbow joint 7 sits third).
CHAIN_ORDER = (1, 2, 7, 3, 4, 5, 6)

# (xyz, rpy) of each joint in its parent link, joint number -> origin; abb_ros2 values.
_JOINT_ORIGINS = {
    2: ((0.03, 0.0, 0.1), (math.pi / 2, 0.0, 0.0)),
    7: ((-0.03, 0.17283, 0.0), (-math.pi / 2, 0.0, 0.0)),
    3: ((-0.04188, 0.0, 0.07873), (math.pi / 2, -math.pi / 2, 0.0)),
    4: ((0.0405, 0.16461, 0.0), (-math.pi / 2, 0.0, 0.0)),
    5: ((-0.027, 0.0, 0.10039), (math.pi / 2, 0.0, 0.0)),
    6: ((0.027, 0.029, 0.0), (-math.pi / 2, 0.0, 0.0)),
}
# Joint position limits (degrees) and speed limits (degrees per second), abb_ros2.
JOINT_LIMITS_DEG = {
    1: (-168.5, 168.5), 2: (-143.5, 43.5), 7: (-168.5, 168.5), 3: (-123.5, 80.0),
    4: (-290.0, 290.0), 5: (-88.0, 138.0), 6: (-229.0, 229.0),
}
JOINT_SPEED_DEG = {1: 180.0, 2: 180.0, 7: 180.0, 3: 180.0, 4: 400.0, 5: 400.0, 6: 400.0}
# Arm mounting on the body (xyz, rpy), abb_ros2 irb14000_macro.xacro.
_ARM_MOUNT = {
    'right': ((0.05355, -0.07250, 0.41492), (-0.9795, -0.5682, -2.3155)),
    'left': ((0.05355, 0.07250, 0.41492), (0.9781, -0.5716, 2.3180)),
}
GRIPPER_BASE_Z = 0.007      # gripper base above tool0
FINGER_Z = 0.0837           # finger joint origin above the gripper base
FINGER_LENGTH = 0.05
FINGER_STROKE = 0.025       # each finger, metres
TCP_Z = GRIPPER_BASE_Z + FINGER_Z + FINGER_LENGTH   # fingertip above tool0
LINK_RADIUS = 0.035
# Degrees, chain order 1, 2, 7, 3, 4, 5, 6. HOME: the arm parked beside the body
# (fingertip near (0.15, +-0.35, 0.30) in the base frame, out of the camera's view of
# the bin); READY: tool pointing down above the bin, the IK seed for pushes.
HOME_DEG = {'left': (52.0, -33.0, 70.0, 55.0, -52.0, 36.0, -44.0),
            'right': (-39.0, -50.0, -75.0, 55.0, 21.0, 21.0, 71.0)}
READY_DEG = {'left': (13.0, -8.0, 9.0, 45.0, -79.0, -28.0, -95.0),
             'right': (-4.0, -8.0, -17.0, 45.0, 79.0, -29.0, 94.0)}


def joint_name(arm: str, number: int, prefix: str = '') -> str:
    """Return the abb_ros2 joint name, e.g. ``robl_joint_1`` (with an optional prefix)."""
    if arm not in ARM_PREFIX:
        raise ValueError(f'expected arm in {ARMS}, got {arm!r}')
    if number not in JOINT_LIMITS_DEG:
        raise ValueError(f'expected joint number 1..7, got {number!r}')
    return f'{prefix}{ARM_PREFIX[arm]}joint_{number}'


def _fmt(values) -> str:
    return ' '.join(f'{v:.6g}' for v in values)


def _cylinder_between(offset) -> str:
    """Collision/visual cylinder of the link from its origin to the child joint."""
    vec = np.asarray(offset, dtype=np.float64)
    length = float(np.linalg.norm(vec))
    if length < 1e-6:
        return ''
    axis = vec / length
    rot, _ = Rotation.align_vectors([axis], [[0.0, 0.0, 1.0]])
    rpy = rot.as_euler('xyz')
    geom = (f'<origin xyz="{_fmt(vec / 2)}" rpy="{_fmt(rpy)}"/>'
            f'<geometry><cylinder radius="{LINK_RADIUS}" length="{length:.6g}"/></geometry>')
    return (f'<visual>{geom}<material name="grey"/></visual>'
            f'<collision>{geom}</collision>')


def _link(name: str, body: str = '', mass: float = 2.0) -> str:
    inertia = 0.01 * mass / 2.0
    return (f'<link name="{name}"><inertial><mass value="{mass}"/>'
            f'<inertia ixx="{inertia}" ixy="0" ixz="0" iyy="{inertia}" iyz="0" '
            f'izz="{inertia}"/></inertial>{body}</link>')


def _box(size, xyz) -> str:
    geom = f'<origin xyz="{_fmt(xyz)}"/><geometry><box size="{_fmt(size)}"/></geometry>'
    return f'<visual>{geom}<material name="white"/></visual><collision>{geom}</collision>'


def _arm_urdf(arm: str) -> str:
    pre = ARM_PREFIX[arm]
    parts = []
    parent = 'body'
    xyz, rpy = _ARM_MOUNT[arm]
    for i, number in enumerate(CHAIN_ORDER):
        link = f'{pre}link_{i + 1}'
        nxt = CHAIN_ORDER[i + 1] if i + 1 < len(CHAIN_ORDER) else None
        child_offset = _JOINT_ORIGINS[nxt][0] if nxt else (0.0, 0.0, 0.0)
        parts.append(_link(link, _cylinder_between(child_offset)))
        lo, hi = JOINT_LIMITS_DEG[number]
        parts.append(
            f'<joint name="{joint_name(arm, number)}" type="revolute">'
            f'<parent link="{parent}"/><child link="{link}"/>'
            f'<origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/><axis xyz="0 0 1"/>'
            f'<limit lower="{math.radians(lo):.6f}" upper="{math.radians(hi):.6f}" '
            f'effort="300" velocity="{math.radians(JOINT_SPEED_DEG[number]):.6f}"/>'
            f'<dynamics damping="0.5"/></joint>')
        parent = link
        if nxt:
            xyz, rpy = _JOINT_ORIGINS[nxt]
    return ''.join(parts) + _gripper_urdf(arm, parent)


def _gripper_urdf(arm: str, parent: str) -> str:
    pre = ARM_PREFIX[arm]
    grip = f'{pre}gripper'
    parts = [
        _link(grip, _box((0.07, 0.05, 0.075), (0.0, 0.0, 0.045)), mass=0.2),
        f'<joint name="{pre}gripper_mount" type="fixed"><parent link="{parent}"/>'
        f'<child link="{grip}"/><origin xyz="0 0 {GRIPPER_BASE_Z}" rpy="0 0 {math.pi:.6f}"/>'
        '</joint>',
    ]
    # Each finger pad spans 10 mm along the opening axis from the jaw centre outwards;
    # the 6.5 mm offset of the finger origin (abb_ros2) is undone so closed jaws are
    # centred on the tool axis.
    for side, y_origin, yaw in (('r', -0.0065, 0.0), ('l', 0.0065, math.pi)):
        finger = f'{pre}finger_{side}'
        parts.append(_link(finger, _box((0.01, 0.02, FINGER_LENGTH),
                                        (-0.005, 0.0065, FINGER_LENGTH / 2)), mass=0.04))
        parts.append(
            f'<joint name="{pre}finger_joint_{side}" type="prismatic">'
            f'<parent link="{grip}"/><child link="{finger}"/>'
            f'<origin xyz="0 {y_origin} {FINGER_Z}" rpy="0 0 {yaw:.6f}"/>'
            f'<axis xyz="-1 0 0"/><limit lower="0" upper="{FINGER_STROKE}" effort="20" '
            'velocity="2"/><dynamics damping="1.0"/></joint>')
    parts.append(_link(f'{pre}tcp', mass=0.001))
    parts.append(
        f'<joint name="{pre}tcp_joint" type="fixed"><parent link="{grip}"/>'
        f'<child link="{pre}tcp"/><origin xyz="0 0 {FINGER_Z + FINGER_LENGTH}"/></joint>')
    return ''.join(parts)


def yumi_urdf() -> str:
    """Return the URDF text of the YuMi stand-in (both arms, smart grippers)."""
    body = _box((0.22, 0.40, 0.36), (-0.06, 0.0, 0.18))
    return ('<?xml version="1.0"?><robot name="yumi_stand_in">'
            '<material name="grey"><color rgba="0.35 0.35 0.38 1"/></material>'
            '<material name="white"><color rgba="0.9 0.9 0.9 1"/></material>'
            + _link('body', body, mass=15.0)
            + _arm_urdf('right') + _arm_urdf('left') + '</robot>')


def default_cache_dir() -> str:
    """Where generated URDF/OBJ files go: ``$YUMI_SIM_CACHE`` or a per-user temp folder."""
    return os.environ.get('YUMI_SIM_CACHE') or os.path.join(
        tempfile.gettempdir(), f'yumi_driver_sim_cache_{os.getuid()}')


def write_yumi_urdf(cache_dir: str) -> str:
    """Write the URDF into ``cache_dir`` (created if missing) and return its path."""
    os.makedirs(cache_dir, exist_ok=True)
    path = os.path.join(cache_dir, 'yumi_stand_in.urdf')
    text = yumi_urdf()
    if not os.path.exists(path) or open(path).read() != text:
        tmp = f'{path}.{os.getpid()}.tmp'
        with open(tmp, 'w') as f:
            f.write(text)
        os.replace(tmp, path)
    return path


@dataclass(frozen=True)
class IkParams:
    """Tolerances of the Cartesian push planner.

    Attributes
    ----------
    step : float
        Waypoint spacing along a Cartesian segment, metres.
    position_tol : float
        Largest FK position error accepted at any waypoint, metres.
    angle_tol : float
        Largest FK tool-axis error accepted, radians.
    max_joint_step : float
        Largest joint change between neighbouring waypoints (no flips), radians.
    limit_margin : float
        Keep this far inside every joint limit, radians.
    iterations : int
        pybullet IK iterations per waypoint.
    refine_steps : int
        Damped least-squares refinement steps after pybullet's IK.
    """

    step: float = 0.005
    position_tol: float = 0.001
    angle_tol: float = math.radians(2.0)
    max_joint_step: float = 0.25
    limit_margin: float = math.radians(1.0)
    iterations: int = 200
    refine_steps: int = 30


@dataclass
class ArmPath:
    """Joint-space path of one arm along a Cartesian path.

    Attributes
    ----------
    arm : str
        'left' or 'right'.
    q : (n, 7) float64
        Joint positions in chain order (ABB joints 1, 2, 7, 3, 4, 5, 6), radians.
    tcp : (n, 3) float64
        FK fingertip positions, base frame, metres.
    yaw : float
        Tool yaw about the vertical, radians.
    """

    arm: str
    q: NDArray[np.float64]
    tcp: NDArray[np.float64]
    yaw: float = 0.0


def tool_rotation(yaw: float) -> Rotation:
    """The tool pointing straight down, its x axis (the fingers' opening) at world ``yaw``."""
    return Rotation.from_euler('xyz', [math.pi, 0.0, float(yaw)])


def upright(rotation: ArrayLike) -> NDArray[np.float64]:
    """The tool turned to point straight down, keeping the yaw of its x axis (3, 3)."""
    return tool_rotation(tool_yaw(rotation)).as_matrix()


def tool_yaw(rotation: ArrayLike) -> float:
    """World yaw (radians) of the tool's x axis (the fingers' opening); of its y axis
    when x is vertical."""
    rot = _check_rotation(rotation).as_matrix()
    x = rot[:, 0] if np.linalg.norm(rot[:2, 0]) > 1e-6 else rot[:, 1]
    return math.atan2(x[1], x[0])


def _check_rotation(rotation: ArrayLike) -> Rotation:
    arr = np.asarray(rotation, dtype=np.float64)
    if arr.shape != (3, 3) or not np.all(np.isfinite(arr)) or not np.allclose(
            arr.T @ arr, np.eye(3), atol=1e-6) or np.linalg.det(arr) < 0.0:
        raise IkError(f'expected a (3, 3) rotation matrix for the tool, got {arr.tolist()}')
    return Rotation.from_matrix(arr)


def _angle(a: NDArray, b: NDArray) -> float:
    """Angle between unit vectors ``a`` and ``b``, radians."""
    return math.acos(float(np.clip(np.dot(a, b), -1.0, 1.0)))


class IkError(ValueError):
    """A Cartesian target or path the arm cannot follow."""


class YumiKinematics:
    """The stand-in loaded into a pybullet client, with FK and IK per arm.

    Parameters
    ----------
    client : int
        pybullet physics client id.
    base_pose : (7,) float
        Pose of the YuMi base in the pybullet world frame. Keep it the identity on
        a client used for IK: pybullet's IK and Jacobian misbehave for a rotated base.
    cache_dir : str
        Where the URDF is written.
    params : IkParams, optional
    world_T_bin : (4, 4) float, optional
        Pose of the bin frame in this client's world frame (default identity: the
        simulated cell's world is the bin frame; a planning client with the robot at
        the origin uses the layout's base_T_bin).
    """

    def __init__(self, client: int, base_pose: ArrayLike, cache_dir: str,
                 params: IkParams | None = None, world_T_bin: ArrayLike | None = None):
        self.client = client
        self.params = params or IkParams()
        self.world_T_base = matrix_from_pose(base_pose)
        self.world_T_bin = np.eye(4) if world_T_bin is None else np.asarray(
            world_T_bin, dtype=np.float64)
        pose = np.asarray(base_pose, dtype=np.float64)
        self.body = pybullet.loadURDF(write_yumi_urdf(cache_dir), pose[:3].tolist(),
                                      pose[3:].tolist(), useFixedBase=True,
                                      physicsClientId=client)
        self._index_joints()
        for arm in ARMS:
            self.set_arm(arm, self.home(arm))

    def _index_joints(self):
        names = {}
        self.movable = []
        for j in range(pybullet.getNumJoints(self.body, physicsClientId=self.client)):
            info = pybullet.getJointInfo(self.body, j, physicsClientId=self.client)
            names[info[1].decode()] = j
            names['link:' + info[12].decode()] = j
            if info[2] != pybullet.JOINT_FIXED:
                self.movable.append(j)
        self.arm_joints = {arm: [names[joint_name(arm, n)] for n in CHAIN_ORDER]
                           for arm in ARMS}
        self.finger_joints = {arm: [names[f'{ARM_PREFIX[arm]}finger_joint_{s}'] for s in 'rl']
                              for arm in ARMS}
        self.tcp_link = {arm: names[f'link:{ARM_PREFIX[arm]}tcp'] for arm in ARMS}
        lo = np.radians([JOINT_LIMITS_DEG[n][0] for n in CHAIN_ORDER])
        hi = np.radians([JOINT_LIMITS_DEG[n][1] for n in CHAIN_ORDER])
        self.lower, self.upper = lo, hi
        self.speed = np.radians([JOINT_SPEED_DEG[n] for n in CHAIN_ORDER])

    @staticmethod
    def home(arm: str) -> NDArray[np.float64]:
        """Home (parked) joint positions (7,) of ``arm`` in chain order, radians."""
        return np.radians(HOME_DEG[arm])

    @staticmethod
    def ready(arm: str) -> NDArray[np.float64]:
        """Joint positions (7,) with the tool pointing down above the bin, radians."""
        return np.radians(READY_DEG[arm])

    def set_arm(self, arm: str, q: ArrayLike, fingers: float = 0.0):
        """Teleport one arm to ``q`` (7,) chain order and the fingers to ``fingers`` m."""
        for j, v in zip(self.arm_joints[arm], np.asarray(q, dtype=np.float64)):
            pybullet.resetJointState(self.body, j, float(v), physicsClientId=self.client)
        for j in self.finger_joints[arm]:
            pybullet.resetJointState(self.body, j, fingers, physicsClientId=self.client)

    def arm_q(self, arm: str) -> NDArray[np.float64]:
        """Current joint positions (7,) of one arm, chain order."""
        states = pybullet.getJointStates(self.body, self.arm_joints[arm],
                                         physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def tcp_world(self, arm: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Fingertip position (3,) and orientation (3, 3) in the world frame."""
        state = pybullet.getLinkState(self.body, self.tcp_link[arm],
                                      computeForwardKinematics=True,
                                      physicsClientId=self.client)
        rot = np.array(pybullet.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        return np.array(state[4]), rot

    def fk(self, arm: str, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Fingertip position and orientation (world frame) at joint positions ``q``.

        The arm is left at ``q`` afterwards.
        """
        self.set_arm(arm, q)
        return self.tcp_world(arm)

    def within_limits(self, q: ArrayLike, margin: float = 0.0) -> bool:
        """Whether (7,) or (n, 7) joint positions lie inside the limits minus ``margin``."""
        arr = np.asarray(q, dtype=np.float64)
        return bool(np.all(arr >= self.lower + margin) and np.all(arr <= self.upper - margin))

    def _ik_call(self, arm, target, quat):
        dof_lo, dof_hi, rest = [], [], []
        q_now = {j: s[0] for j, s in zip(
            self.movable, pybullet.getJointStates(self.body, self.movable,
                                                  physicsClientId=self.client))}
        margin = self.params.limit_margin
        limits = {j: (lo + margin, hi - margin) for j, lo, hi in zip(
            self.arm_joints[arm], self.lower, self.upper)}
        for j in self.movable:
            lo, hi = limits.get(j, (q_now[j] - 1e-3, q_now[j] + 1e-3))
            dof_lo.append(lo)
            dof_hi.append(hi)
            rest.append(q_now[j])
        sol = pybullet.calculateInverseKinematics(
            self.body, self.tcp_link[arm], target.tolist(), quat.tolist(),
            lowerLimits=dof_lo, upperLimits=dof_hi,
            jointRanges=[h - lo for lo, h in zip(dof_lo, dof_hi)], restPoses=rest,
            maxNumIterations=self.params.iterations, residualThreshold=1e-5,
            physicsClientId=self.client)
        by_joint = dict(zip(self.movable, sol))
        return np.array([by_joint[j] for j in self.arm_joints[arm]])

    def solve(self, arm: str, target_world: ArrayLike, yaw: float, seed_q: ArrayLike,
              rotation: ArrayLike | None = None) -> NDArray[np.float64]:
        """IK of the fingertip at ``target_world`` with the tool pointing down at yaw ``yaw``.

        With ``rotation`` ((3, 3), world frame: columns x = the fingers' opening axis,
        z = the tool axis, pointing from the gripper out of the fingertips) the tool
        takes that orientation instead and ``yaw`` is ignored: a tilted tool for a
        tilted grasp. Starts from ``seed_q``, refines up to four times, then checks the
        answer by forward kinematics (position and tool axis) and the joint limits.

        Raises
        ------
        IkError
            If no solution within the tolerances of :class:`IkParams` is found.
        """
        target = check_point(target_world, 'target')
        want = tool_rotation(yaw) if rotation is None else _check_rotation(rotation)
        self.set_arm(arm, seed_q)
        for _ in range(4):
            # Each pybullet IK call starts from the current joint state: repeat to converge.
            q = np.clip(self._ik_call(arm, target, want.as_quat()), self.lower, self.upper)
            pos, _ = self.fk(arm, q)
            if np.linalg.norm(pos - target) < 0.01:
                break
        q, err, axis_err = self._refine(arm, q, target, want)
        if err > self.params.position_tol or axis_err > self.params.angle_tol:
            raise IkError(f'{arm} arm cannot reach {np.round(target, 4).tolist()} '
                          f'(FK error {err * 1000:.1f} mm, tool axis {math.degrees(axis_err):.1f}'
                          ' deg)')
        if not self.within_limits(q):
            raise IkError(f'{arm} arm solution outside joint limits at '
                          f'{np.round(target, 4).tolist()}')
        return q

    def _refine(self, arm, q, target, want):
        """Damped least-squares steps on pybullet's Jacobian from pybullet's IK guess.

        pybullet's null-space IK stops a few millimetres short near the workspace
        boundary; a few Newton steps on the full 6-D error bring it under tolerance.
        """
        movable_q = None
        axis = want.as_matrix()[:, 2]
        for _ in range(self.params.refine_steps):
            pos, rot = self.fk(arm, q)
            err_p = target - pos
            err_r = (want * Rotation.from_matrix(rot).inv()).as_rotvec()
            err, axis_err = np.linalg.norm(err_p), _angle(rot[:, 2], axis)
            if err <= self.params.position_tol / 4 and axis_err <= self.params.angle_tol / 4:
                break
            movable_q = [s[0] for s in pybullet.getJointStates(
                self.body, self.movable, physicsClientId=self.client)]
            jac_t, jac_r = pybullet.calculateJacobian(
                self.body, self.tcp_link[arm], [0.0, 0.0, 0.0], movable_q,
                [0.0] * len(movable_q), [0.0] * len(movable_q), physicsClientId=self.client)
            cols = [self.movable.index(j) for j in self.arm_joints[arm]]
            jac = np.vstack([np.asarray(jac_t)[:, cols], np.asarray(jac_r)[:, cols]])
            e = np.concatenate([err_p, 0.3 * err_r])
            jac[3:] *= 0.3
            dq = jac.T @ np.linalg.solve(jac @ jac.T + 1e-4 * np.eye(6), e)
            dq *= min(1.0, 0.1 / max(float(np.max(np.abs(dq))), 1e-12))
            q = np.clip(q + dq, self.lower, self.upper)
        pos, rot = self.fk(arm, q)
        return q, float(np.linalg.norm(target - pos)), _angle(rot[:, 2], axis)

    def follow_line(self, arm: str, start_world: ArrayLike, end_world: ArrayLike,
                    yaw: float, seed_q: ArrayLike,
                    rotation: ArrayLike | None = None) -> ArmPath:
        """IK along the straight segment ``start -> end`` (world frame), seeded forward.

        The tool points down at ``yaw``, or holds ``rotation`` (see :meth:`solve`).

        Raises
        ------
        IkError
            If a waypoint is unreachable or neighbouring solutions jump more than
            ``max_joint_step`` (a flip of the wrist or elbow).
        """
        start = check_point(start_world, 'start')
        end = check_point(end_world, 'end')
        n = max(2, int(math.ceil(np.linalg.norm(end - start) / self.params.step)) + 1)
        points = start + np.linspace(0.0, 1.0, n)[:, None] * (end - start)
        qs, tcps = [], []
        q = np.asarray(seed_q, dtype=np.float64)
        for point in points:
            q_new = self.solve(arm, point, yaw, q, rotation)
            if qs and np.max(np.abs(q_new - qs[-1])) > self.params.max_joint_step:
                raise IkError(f'{arm} arm path jumps in joint space near '
                              f'{np.round(point, 4).tolist()}')
            q = q_new
            qs.append(q)
            tcps.append(self.tcp_world(arm)[0])
        return ArmPath(arm=arm, q=np.array(qs), tcp=np.array(tcps),
                       yaw=yaw if rotation is None else tool_yaw(rotation))
