"""Whole-graph tests of yumi_driver_sim's driver_node over real rclpy (sim and real mode)."""

import time

import graph_utils
from graph_utils import call_service, spin_until
import numpy as np
import pybullet
import pytest

pytestmark = pytest.mark.ros_graph


def send_goal(node, action_type, name, goal, timeout=60.0):
    """Send ``goal`` to action ``name``; (result, feedback list) once it is done."""
    from rclpy.action import ActionClient
    client = ActionClient(node, action_type, name)
    try:
        assert spin_until(node, client.server_is_ready, 30.0), f'no {name} server'
        feedback = []
        sent = client.send_goal_async(goal, feedback_callback=lambda m: feedback.append(
            m.feedback))
        assert spin_until(node, sent.done, timeout)
        handle = sent.result()
        assert handle.accepted
        done = handle.get_result_async()
        assert spin_until(node, done.done, timeout)
        return done.result().result, feedback
    finally:
        client.destroy()


def send_push(node, start, end, timeout=60.0, frame='bin'):
    from push_interfaces.action import ExecutePush
    return send_goal(node, ExecutePush, '/execute_push',
                     graph_utils.push_goal(start, end, frame), timeout)


def fk_in_bin(q_chain, arm):
    from yumi_motion.cell_layout import CellLayout
    from push_core.frames import invert_transform, transform_points
    from yumi_motion.yumi import YumiKinematics
    client = pybullet.connect(pybullet.DIRECT)
    try:
        kin = YumiKinematics(client, (0, 0, 0, 0, 0, 0, 1), '/tmp/yumi_graph_test_urdf')
        tcp = np.array([kin.fk(arm, q)[0] for q in q_chain])
        lo, hi, speed = kin.lower, kin.upper, kin.speed
    finally:
        pybullet.disconnect(client)
    return transform_points(invert_transform(CellLayout().base_T_bin()), tcp), lo, hi, speed


#: The drivers' joint_state_timeout in the tests whose joint states come from the test's
#: own 20 Hz timer: a loaded CI machine can leave the test process unscheduled for more
#: than the default 0.2 s (a push once refused at 0.27 s). What staleness refuses is
#: tested in yumi_driver_sim's test_real_executor and test_tracking.
STAND_IN_STATE_TIMEOUT = 1.0


def publish_joint_states(node, q_by_arm):
    """Publish the arms' joint states at 20 Hz (while the node is spun)."""
    from sensor_msgs.msg import JointState
    from yumi_motion.yumi import CHAIN_ORDER, joint_name
    pub = node.create_publisher(JointState, '/joint_states', 10)
    names, positions = [], []
    for arm, q in q_by_arm.items():
        names += [joint_name(arm, n) for n in CHAIN_ORDER]
        positions += [float(v) for v in q]
    msg = JointState(name=names, position=positions)
    return node.create_timer(0.05, lambda: pub.publish(msg))


def wait_until_driver_has_joint_states(node):
    """graph_utils.wait_until_driver_has_joint_states with a client of its own."""
    from push_interfaces.action import ExecutePush
    from rclpy.action import ActionClient
    client = ActionClient(node, ExecutePush, '/execute_push')
    try:
        assert spin_until(node, client.server_is_ready, 30.0), 'no /execute_push server'
        graph_utils.wait_until_driver_has_joint_states(node, client)
    finally:
        client.destroy()


def test_real_mode_trajectory_follows_the_push_and_limits_refuse(start_node, rclpy_node):
    from trajectory_msgs.msg import JointTrajectory
    from yumi_driver_sim.conversions import positions_from_trajectory_msg
    from yumi_motion.yumi import CHAIN_ORDER, YumiKinematics
    start_node('yumi_driver_sim', 'driver_node', params={
        'mode': 'real', 'dry_run': False, 'trajectory_topic': '/test/joint_trajectory',
        'wait_for_execution': False, 'robot_state_check': False, 'max_joint_velocity': 10.0,
        'joint_state_timeout': STAND_IN_STATE_TIMEOUT})
    received = []
    rclpy_node.create_subscription(JointTrajectory, '/test/joint_trajectory',
                                   received.append, 10)
    start, end = np.array([-0.06, 0.02, 0.015]), np.array([0.06, 0.02, 0.015])
    # Without joint states the arm's configuration is unknown: refused, nothing sent.
    result, _ = send_push(rclpy_node, start, end)
    assert not result.success and 'unknown configuration' in result.message
    assert 'robl_joint_1 on /joint_states never received' in result.message
    # The arms report a configuration near home (5 degrees off on every joint).
    current = {arm: YumiKinematics.home(arm) + np.radians(5.0) for arm in ('left', 'right')}
    publish_joint_states(rclpy_node, current)
    wait_until_driver_has_joint_states(rclpy_node)
    result, feedback = send_push(rclpy_node, start, end)
    # Sent, never confirmed by /joint_states (wait_for_execution:=false): not a success.
    assert not result.success and 'arrival not checked' in result.message, result.message
    assert 'not a motion the robot confirmed' in result.message
    assert result.message.startswith('push sent, not confirmed (')  # not "push failed"
    assert spin_until(rclpy_node, lambda: received, 10.0)
    msg = received[0]
    # All 14 controller joints in abb_ros2's order; the arm not pushing is held.
    names, q_all, t = positions_from_trajectory_msg(msg)
    assert names == [f'rob{s}_joint_{n}' for s in 'lr' for n in range(1, 8)]
    arm = 'left' if 'left arm' in result.message else 'right'
    other = 'right' if arm == 'left' else 'left'
    cols = {a: [names.index(f'rob{a[0]}_joint_{n}') for n in CHAIN_ORDER] for a in current}
    np.testing.assert_allclose(q_all[:, cols[other]],
                               np.repeat(current[other][None], len(t), 0), atol=1e-12)
    q = q_all[:, cols[arm]]
    # The first move starts from the reported configuration, within the speed limits.
    assert 'from joint states' in result.message
    assert np.all(np.abs(q[0] - current[arm]) / t[0] <= np.radians(180.0))
    tcp, lo, hi, speed = fk_in_bin(q, arm)
    assert np.all(q >= lo) and np.all(q <= hi)
    assert np.all(np.diff(t) > 0)
    assert np.all(np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None] <= speed * 1.001)
    # Waypoints at push height are the push: within 2 mm of the line, end reached.
    on = np.abs(tcp[:, 2] - 0.015) < 0.003
    d = end - start
    s = np.clip((tcp[on] - start) @ d / (d @ d), 0, 1)
    dist = np.linalg.norm(tcp[on] - (start + s[:, None] * d), axis=1)
    assert on.sum() >= 20 and dist.max() < 0.002
    assert s.min() < 0.02 and s.max() > 0.98
    # Feedback is a topic: the last messages may arrive after the result.
    assert feedback and all(0 < f.progress <= 1 for f in feedback)
    for bad, why in (((-0.3, 0.0, 0.015), 'outside the workspace'),
                     ((0.0, 0.0, -0.02), 'below the bin floor'),
                     ((float('nan'), 0.0, 0.015), 'finite')):
        result, _ = send_push(rclpy_node, bad, (bad[0] + 0.05, bad[1], bad[2]))
        assert not result.success and why in result.message
    result, _ = send_push(rclpy_node, start, end, frame='world')
    assert not result.success and "frame 'bin'" in result.message
    assert len(received) == 1


def test_real_mode_dry_run_publishes_nothing(start_node, rclpy_node):
    from trajectory_msgs.msg import JointTrajectory
    start_node('yumi_driver_sim', 'driver_node', params={
        'mode': 'real', 'trajectory_topic': '/test/joint_trajectory'})
    received = []
    rclpy_node.create_subscription(JointTrajectory, '/test/joint_trajectory',
                                   received.append, 10)
    # The driver's trajectory publisher is matched: anything it sent would arrive.
    assert spin_until(rclpy_node,
                      lambda: rclpy_node.count_publishers('/test/joint_trajectory') > 0, 30.0)
    result, feedback = send_push(rclpy_node, (-0.05, 0.0, 0.015), (0.05, 0.0, 0.015))
    assert result.success and 'dry_run' in result.message and 'from home' in result.message
    assert feedback
    # A dry-run grasp is planned and checked, nothing is sent, and nothing was picked.
    result, feedback = send_grasp(rclpy_node, 'parallel_jaw', (0.05, 0.03, 0.04),
                                  DOWN_Y_QUAT, 0.03)
    assert not result.success and 'dry_run: grasp planned and checked' in result.message
    assert 'parallel_jaw with the left arm from home' in result.message
    # The whole grasp is planned: place at the default place_pose, release, return.
    assert 'would place at place_pose [0.0, -0.22, 0.15] m' in result.message
    assert 'place ' in result.message and 'return ' in result.message
    # Feedback is a topic: what is sent just before the result can arrive after it and is
    # then dropped, so the phases that came are checked for their order only.
    spin_until(rclpy_node, lambda: len(feedback) >= 4, 5.0)
    order = ['approach', 'close', 'lift', 'place', 'release', 'return']
    phases = [f.phase for f in feedback]
    assert all(p in order for p in phases), phases
    assert [order.index(p) for p in phases] == sorted(order.index(p) for p in phases), phases
    spin_until(rclpy_node, lambda: received, 1.0)
    assert received == []


def _check_first_frame_and_recapture(rclpy_node, clouds, images, truths):
    """/load_heap publishes a cloud, an image and the truth; /capture repeats the frame."""
    from std_srvs.srv import Trigger
    reply = call_service(rclpy_node, Trigger, '/load_heap', Trigger.Request())
    assert reply.success and 'objects settled' in reply.message
    assert spin_until(rclpy_node, lambda: clouds and truths, 20.0)
    cloud = clouds[-1]
    assert (cloud.height, cloud.width, cloud.is_dense) == (120, 160, False)
    assert cloud.header.frame_id == 'phoxi_camera_sensor' and cloud.point_step == 12
    assert spin_until(rclpy_node, lambda: images, 5.0)
    assert (images[-1].height, images[-1].width, images[-1].encoding) == (120, 160, 'rgb8')
    assert images[-1].header.stamp == cloud.header.stamp
    # /capture before anything moved publishes the same frame again (same noise), so a
    # client that lost a best-effort cloud and asks again gets the same numbers.
    n_clouds = len(clouds)
    assert call_service(rclpy_node, Trigger, '/capture', Trigger.Request()).success
    assert spin_until(rclpy_node, lambda: len(clouds) > n_clouds, 10.0)
    assert bytes(clouds[-1].data) == bytes(cloud.data)


def _check_parameters_then_another_heap(rclpy_node, truths):
    """Another heap by seed: set the parameters over the graph, then /load_heap."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from std_srvs.srv import Trigger

    def int_param(name, value):
        return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_INTEGER,
                                                         integer_value=value))

    req = SetParameters.Request(parameters=[int_param('heap_seed', 5), int_param('n_objects', 2)])
    reply = call_service(rclpy_node, SetParameters, '/driver_node/set_parameters', req)
    assert all(r.successful for r in reply.results)
    req = SetParameters.Request(parameters=[int_param('n_objects', -1)])
    reply = call_service(rclpy_node, SetParameters, '/driver_node/set_parameters', req)
    assert not reply.results[0].successful
    # Limits are fixed at start-up: a runtime change is refused, not silently ignored.
    speed = Parameter(name='max_push_speed', value=ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE, double_value=5.0))
    reply = call_service(rclpy_node, SetParameters, '/driver_node/set_parameters',
                         SetParameters.Request(parameters=[speed]))
    assert not reply.results[0].successful and 'restart' in reply.results[0].reason
    reply = call_service(rclpy_node, Trigger, '/load_heap', Trigger.Request())
    assert reply.success and reply.message.startswith('heap seed 5:')
    assert spin_until(rclpy_node, lambda: len(truths[-1].objects) <= 2, 20.0)


def test_sim_mode_load_push_observe(start_node, rclpy_node):
    from push_interfaces.msg import SegmentedScene
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from sensor_msgs.msg import PointCloud2
    from std_srvs.srv import Trigger
    start_node('yumi_driver_sim', 'driver_node', params={
        'mode': 'sim', 'width': 160, 'height': 120, 'n_objects': 4, 'heap_seed': 3,
        'load_heap_on_start': False, 'push_speed': 0.1})
    from sensor_msgs.msg import Image
    clouds, truths, images = [], [], []
    rclpy_node.create_subscription(PointCloud2, '/camera/points', clouds.append, 10)
    rclpy_node.create_subscription(Image, '/camera/image', images.append, 10)
    rclpy_node.create_subscription(SegmentedScene, '/sim/ground_truth', truths.append,
                                   QoSProfile(depth=1,
                                              durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert not call_service(rclpy_node, Trigger, '/capture', Trigger.Request()).success
    _check_first_frame_and_recapture(rclpy_node, clouds, images, truths)
    before = {o.id: o for o in truths[-1].objects}
    target = min(before.values(), key=lambda o: o.centroid.x ** 2 + o.centroid.y ** 2)
    end = np.array([target.centroid.x, target.centroid.y, 0.015])
    start = end - np.array([0.1, 0.0, 0.0])
    start[0] = max(start[0], -0.18)
    n_clouds, n_truths = len(clouds), len(truths)
    result, feedback = send_push(rclpy_node, start, end, timeout=90.0)
    assert result.success, result.message
    assert len(feedback) > 5
    assert all(b.progress >= a.progress for a, b in zip(feedback, feedback[1:]))
    assert spin_until(rclpy_node, lambda: len(clouds) > n_clouds and len(truths) > n_truths,
                      20.0)
    after = {o.id: o for o in truths[-1].objects}
    assert after[target.id].centroid.x > target.centroid.x + 0.005
    assert truths[-1].header.stamp == clouds[-1].header.stamp
    result, _ = send_push(rclpy_node, (0.0, 0.0, 0.5), (0.05, 0.0, 0.5))
    assert not result.success and 'push height' in result.message
    _check_parameters_then_another_heap(rclpy_node, truths)


def test_sim_mode_cancel_is_honoured(start_node, rclpy_node):
    from action_msgs.msg import GoalStatus
    from push_interfaces.action import ExecutePush
    from rclpy.action import ActionClient
    from sensor_msgs.msg import PointCloud2
    start_node('yumi_driver_sim', 'driver_node', params={
        'mode': 'sim', 'width': 64, 'height': 48, 'n_objects': 2, 'heap_seed': 1,
        'push_speed': 0.02, 'publish_rate': 10.0})
    clouds = []
    rclpy_node.create_subscription(PointCloud2, '/camera/points', clouds.append, 10)
    # publish_rate: clouds keep coming without /capture.
    assert spin_until(rclpy_node, lambda: len(clouds) >= 5, 20.0)
    client = ActionClient(rclpy_node, ExecutePush, '/execute_push')
    assert spin_until(rclpy_node, client.server_is_ready, 30.0)
    goal = graph_utils.push_goal((-0.15, -0.05, 0.015), (0.0, -0.05, 0.015))
    feedback = []
    sent = client.send_goal_async(goal, feedback_callback=lambda m: feedback.append(m))
    assert spin_until(rclpy_node, sent.done, 30.0) and sent.result().accepted
    handle = sent.result()
    assert spin_until(rclpy_node, lambda: feedback, 30.0)
    cancel = handle.cancel_goal_async()
    assert spin_until(rclpy_node, cancel.done, 10.0)
    done = handle.get_result_async()
    assert spin_until(rclpy_node, done.done, 30.0)
    assert done.result().status == GoalStatus.STATUS_CANCELED
    assert not done.result().result.success and done.result().result.message == 'canceled'
    # A push at 2 cm/s lasts 7.5 s; the cancel ended it early.
    assert max(f.feedback.progress for f in feedback) < 0.9


def _first_plan(rclpy_node, scenes):
    """The first push a policy plans on a fresh latest scene, and that scene.

    The planner refuses a latest scene it has not got yet or one older than its
    ``max_scene_age`` (a loaded machine can take seconds from capture to plan): then a
    new cloud is captured, and the policies are tried again in order on its scene.
    Returns (push, the scene of ``scenes`` it was planned on) or (None, None).
    """
    from push_interfaces.srv import PlanPush
    from std_srvs.srv import Trigger
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        for policy in ('boundary_shear', 'free_space', 'max_clearance', 'quasi_random'):
            reply = call_service(rclpy_node, PlanPush, '/plan_push',
                                 PlanPush.Request(policy=policy))
            if reply.success:
                stamp = reply.push.header.stamp
                planned_on = [s for s in scenes if s.header.stamp == stamp]
                return reply.push, (planned_on[-1] if planned_on else None)
            if 'no /perception/objects yet' in reply.message or 's old' in reply.message:
                count = len(scenes)
                call_service(rclpy_node, Trigger, '/capture', Trigger.Request())
                spin_until(rclpy_node, lambda: len(scenes) > count, 5.0)
                break
    return None, None


def _scenes_after(rclpy_node, scenes, pushed_ns):
    """Scenes of clouds captured after ``pushed_ns``; capture until one is seen (40 s)."""
    from std_srvs.srv import Trigger

    def fresh():
        return [s for s in scenes
                if s.header.stamp.sec * 10**9 + s.header.stamp.nanosec > pushed_ns]
    deadline = time.monotonic() + 40.0
    while not fresh() and time.monotonic() < deadline:
        if not spin_until(rclpy_node, fresh, 3.0):
            call_service(rclpy_node, Trigger, '/capture', Trigger.Request())
    return fresh()


def test_whole_graph_sim_load_plan_execute_observe(start_node, rclpy_node):
    """driver (sim) -> segmentation -> planner -> /execute_push -> a new cloud and scene."""
    from conftest import INSTALL
    from push_interfaces.msg import SegmentedScene
    from std_srvs.srv import Trigger

    def params_file(pkg, name):
        return ['--params-file', str(INSTALL / pkg / 'share' / pkg / 'config' / name)]

    start_node('yumi_driver_sim', 'driver_node', '-p', 'mode:=sim', '-p', 'width:=320',
               '-p', 'height:=240', '-p', 'n_objects:=6', '-p', 'heap_seed:=2',
               '-p', 'push_speed:=0.1')
    # The simulated camera stamps the PhoXi ROS 2 driver's 'phoxi_camera_sensor', as the
    # installed config expects.
    start_node('push_perception', 'segmentation_node',
               *params_file('push_perception', 'segmentation.yaml'))
    start_node('push_planner', 'planner_node', *params_file('push_planner', 'planner.yaml'))
    scenes = []
    rclpy_node.create_subscription(SegmentedScene, '/perception/objects', scenes.append, 10)
    deadline = time.monotonic() + 40.0
    while not scenes and time.monotonic() < deadline:
        call_service(rclpy_node, Trigger, '/capture', Trigger.Request())
        spin_until(rclpy_node, lambda: scenes, 3.0)
    assert scenes and len(scenes[-1].objects) >= 2, 'no segmented scene from the sim cloud'
    plan, before = _first_plan(rclpy_node, scenes)
    assert plan is not None, 'planner found no push for the simulated heap'
    assert before is not None, 'the planned push is stamped with no scene this test saw'
    assert plan.header.frame_id == 'bin'
    start = (plan.start.x, plan.start.y, plan.start.z)
    end = (plan.end.x, plan.end.y, plan.end.z)
    result, _ = send_push(rclpy_node, start, end, timeout=90.0)
    assert result.success, result.message
    # Only a cloud captured after the push shows the pushed heap (scenes of captures made
    # before it may still arrive). One can be lost: ask for another until seen.
    pushed_ns = rclpy_node.get_clock().now().nanoseconds
    fresh = _scenes_after(rclpy_node, scenes, pushed_ns)
    assert fresh, 'no scene of the heap after the push'
    after = fresh[-1]
    stamp = lambda s: s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec  # noqa: E731
    assert stamp(after) > stamp(before)
    # The pushed heap looks different: some object is not where any object was.
    cb = np.array([[o.centroid.x, o.centroid.y, o.centroid.z] for o in before.objects])
    ca = np.array([[o.centroid.x, o.centroid.y, o.centroid.z] for o in after.objects])
    moved = np.linalg.norm(ca[:, None] - cb[None], axis=2).min(axis=1)
    assert moved.max() > 0.005


def send_grasp(node, kind, position, quat, width, timeout=60.0):
    from push_interfaces.action import ExecuteGrasp
    goal = ExecuteGrasp.Goal()
    goal.grasp.kind = kind
    p, q = goal.grasp.pose.position, goal.grasp.pose.orientation
    p.x, p.y, p.z = (float(v) for v in position)
    q.x, q.y, q.z, q.w = (float(v) for v in quat)
    goal.grasp.width = float(width)
    return send_goal(node, ExecuteGrasp, '/execute_grasp', goal, timeout)


# Jaw axis along bin y, approach straight down (x, y, z, w).
DOWN_Y_QUAT = (0.7071067811865476, 0.7071067811865475, 0.0, 0.0)


def test_real_mode_grasp_dry_run_plans_and_refuses_without_a_gripper(start_node, rclpy_node):
    from trajectory_msgs.msg import JointTrajectory
    from yumi_motion.yumi import YumiKinematics
    start_node('yumi_driver_sim', 'driver_node', params={
        'mode': 'real', 'dry_run': False, 'gripper': 'rws_smart_gripper',
        'trajectory_topic': '/test/joint_trajectory', 'robot_state_check': False,
        'joint_state_timeout': STAND_IN_STATE_TIMEOUT})
    received = []
    rclpy_node.create_subscription(JointTrajectory, '/test/joint_trajectory',
                                   received.append, 10)
    publish_joint_states(rclpy_node, {arm: YumiKinematics.home(arm) for arm in
                                      ('left', 'right')})
    wait_until_driver_has_joint_states(rclpy_node)
    # Planned and checked, then failed: no RWS client serves the SmartGripper here, and a
    # grasp the driver cannot command the gripper for is never executed.
    result, _ = send_grasp(rclpy_node, 'parallel_jaw', (0.05, 0.03, 0.04), DOWN_Y_QUAT, 0.03)
    assert not result.success
    assert 'grasp failed initialising the grippers' in result.message
    assert 'no service /rws_client/set_sg_command' in result.message
    # Limits first: a tilted or out-of-reach grasp names its problem.
    tilted = (0.6408563820557885, 0.6408563820557884, -0.2988362387301198, -0.2988362387301199)
    result, _ = send_grasp(rclpy_node, 'parallel_jaw', (0.0, 0.0, 0.04), tilted, 0.03)
    assert not result.success and 'approach 50.0 deg from vertical' in result.message
    result, _ = send_grasp(rclpy_node, 'suction', (0.3, 0.0, 0.04), DOWN_Y_QUAT, 0.0)
    assert not result.success and 'outside the workspace' in result.message
    spin_until(rclpy_node, lambda: received, 1.0)
    assert received == []


def _double_array(name, values):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    return Parameter(name=name, value=ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=list(values)))


def test_sim_mode_grasp_places_the_object_outside_the_bin(start_node, rclpy_node):
    from push_interfaces.msg import SegmentedScene
    from rcl_interfaces.srv import SetParameters
    from rclpy.qos import DurabilityPolicy, QoSProfile
    start_node('yumi_driver_sim', 'driver_node', params={
        'mode': 'sim', 'width': 160, 'height': 120, 'n_objects': 1, 'heap_seed': 0,
        'noise': False})
    truths = []
    rclpy_node.create_subscription(SegmentedScene, '/sim/ground_truth', truths.append,
                                   QoSProfile(depth=1,
                                              durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert spin_until(rclpy_node, lambda: truths and truths[-1].objects, 60.0)
    target = truths[-1].objects[0]
    n_truths = len(truths)
    # As the real driver: a grasp no arm of the YuMi model reaches is refused before
    # anything moves (the sim's free gripper could execute it).
    result, _ = send_grasp(rclpy_node, 'suction', (0.195, 0.0, 0.03), (1.0, 0, 0, 0), 0.0)
    assert not result.success and result.message.startswith('grasp refused:')
    assert 'outside the workspace' in result.message, result.message
    spin_until(rclpy_node, lambda: len(truths) > n_truths, 0.5)
    assert len(truths) == n_truths
    # Straight down on the top of the one object (seed 0: a seal, as the unit test finds).
    result, feedback = send_grasp(rclpy_node, 'suction', (target.centroid.x, target.centroid.y,
                                                          target.height), (1.0, 0, 0, 0), 0.0)
    assert result.success, result.message
    assert 'picked object' in result.message
    assert 'placed at [0.0, -0.22, 0.15] m (bin frame)' in result.message
    # The grasp ended in its last phase. Feedback is a topic and the result a service of
    # the action: feedback sent just before the result can arrive after the client has
    # the result (and is then dropped), so the phases are checked in the order they came.
    assert '(phase return,' in result.message, result.message
    spin_until(rclpy_node, lambda: [f.phase for f in feedback][-1:] == ['return'], 5.0)
    phases = [f.phase for f in feedback]
    order = ['approach', 'seal', 'lift', 'hold', 'place', 'release', 'return']
    assert phases and all(p in order for p in phases), phases
    assert [order.index(p) for p in phases] == sorted(order.index(p) for p in phases), phases
    assert 'seal' in phases and 'lift' in phases, phases
    # The object left the bin: the ground truth (and so the camera) no longer has it.
    assert spin_until(rclpy_node, lambda: len(truths) > n_truths, 20.0)
    assert not truths[-1].objects
    # place_pose may change at run time, but never into the bin or outside the limits.
    for pose, why in (((0.0, 0.0, 0.15, 1.0, 0, 0, 0), 'inside the bin'),
                      ((0.0, -0.5, 0.15, 1.0, 0, 0, 0), "outside the layout's place limits"),
                      ((0.0, -0.22, float('nan'), 1.0, 0, 0, 0), 'finite place_pose'),
                      ((0.0, -0.34, 0.15, 1.0, 0, 0, 0), 'place point over the output tray')):
        reply = call_service(rclpy_node, SetParameters, '/driver_node/set_parameters',
                             SetParameters.Request(parameters=[_double_array('place_pose',
                                                                             pose)]))
        assert not reply.results[0].successful and why in reply.results[0].reason
    reply = call_service(rclpy_node, SetParameters, '/driver_node/set_parameters',
                         SetParameters.Request(parameters=[_double_array(
                             'place_pose', (0.0, 0.22, 0.15, 1.0, 0, 0, 0))]))
    assert reply.results[0].successful, reply.results[0].reason
