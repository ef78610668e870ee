"""Launch files compile and agree with the parameters; a recording round-trips."""

import json
import pathlib
import py_compile

import numpy as np
import pytest

PKG = pathlib.Path(__file__).resolve().parents[1]


@pytest.mark.parametrize('name', ['sim.launch.py', 'cell.launch.py'])
def test_launch_files_compile(name, tmp_path):
    py_compile.compile(str(PKG / 'launch' / name), cfile=str(tmp_path / 'x.pyc'), doraise=True)
    text = (PKG / 'launch' / name).read_text()
    exes = ['driver_node', 'segmentation_node', 'grasp_quality_node', 'planner_node']
    for exe in exes + (['cell_cycle_node'] if name.startswith('cell') else []):
        assert f"executable='{exe}'" in text
    mode = 'sim' if name.startswith('sim') else 'real'
    assert f"'mode': '{mode}'" in text


def test_cell_launch_remaps_the_phoxi_topic_and_defaults_to_dry_run():
    text = (PKG / 'launch' / 'cell.launch.py').read_text()
    assert "remappings=[('/camera/points', LaunchConfiguration('points_topic'))]" in text
    assert "DeclareLaunchArgument('dry_run', default_value='true')" in text


def test_recording_round_trips_through_rosbags(tmp_path):
    from push_perception.bag import read_messages, typestore
    from push_perception.cloud import xyz_from_cloud
    from push_sim.camera import CameraParams
    from push_sim.record import record
    out = tmp_path / 'rec'
    doc = record(str(out), [2], 3, 1, CameraParams(width=64, height=48), noise=False)
    msgs = list(read_messages(out, '/camera/points'))
    assert len(msgs) == 1 == len(doc['frames'])
    assert msgs[0].msgtype == 'sensor_msgs/msg/PointCloud2'
    cloud = typestore().deserialize_cdr(msgs[0].data, msgs[0].msgtype)
    assert msgs[0].timestamp_ns == doc['frames'][0]['stamp_ns']
    assert (cloud.height, cloud.width) == (48, 64)
    xyz = xyz_from_cloud(cloud)
    assert xyz.shape == (48, 64, 3) and np.isfinite(xyz[24, 32]).all()
    assert json.loads((tmp_path / 'rec.json').read_text()) == doc
    # The heap beside the recording restores to the recorded ground truth.
    from push_sim.heap import HeapState
    from push_sim.sim_cell import SimCell, SimConfig
    heaps = json.loads((tmp_path / 'rec_heaps.json').read_text())
    assert [h['seed'] for h in heaps] == [2]
    with SimCell(SimConfig(with_robot=False)) as cell:
        cell.restore(HeapState.from_dict(heaps[0]))
        heights = {o.id: o.height for o in cell.ground_truth()}
    for obj in doc['frames'][0]['objects']:
        assert obj['height'] == pytest.approx(heights[obj['id']], abs=1e-9)


def test_cell_launch_matches_the_driver_parameters_and_the_readme():
    import ast
    import re
    from dataclasses import fields
    from yumi_motion.cell_layout import CellLayout
    from yumi_driver_sim.driver_params import DRIVER_PARAM_NAMES, REAL_PARAM_NAMES
    text = (PKG / 'launch' / 'cell.launch.py').read_text()
    driver = text[text.index('driver = Node('):text.index('segmentation = Node(')]
    driver = driver.replace("typed('", "'")
    names = set(re.findall(r"'(\w+)': ", driver))
    known = set(DRIVER_PARAM_NAMES) | set(REAL_PARAM_NAMES) | {f.name for f in
                                                               fields(CellLayout)}
    assert names and names <= known, names - known
    assert {'controller_joints', 'trajectory_topic', 'joint_states_topic', 'dry_run',
            'use_action', 'goal_tolerance', 'path_tolerance', 'goal_time_slack'} <= names
    args = {node.args[0].value for node in ast.walk(ast.parse(text))
            if isinstance(node, ast.Call) and getattr(node.func, 'id', '') in
            ('arg', 'DeclareLaunchArgument') and isinstance(node.args[0], ast.Constant)}
    assert {'points_topic', 'sensor_to_bin', 'controller_joints', 'dry_run'} <= args
    readme = (PKG / 'README.md').read_text()
    cell = readme[readme.index('### 4. The graph: `cell.launch.py`'):]
    for name in args:
        assert f'`{name}`' in cell, name
    # The default joint list is abb_ros2's 14 YuMi joints, as the driver's default.
    from yumi_driver_sim.driver_params import default_controller_joints
    assert "for side in 'lr'" in text and len(default_controller_joints()) == 14


def _launch_defaults():
    """{argument: default} of cell.launch.py, and its module constants, read by ast."""
    import ast
    tree = ast.parse((PKG / 'launch' / 'cell.launch.py').read_text())
    consts = {t.id: n.value.value for n in tree.body if isinstance(n, ast.Assign)
              for t in n.targets if isinstance(n.value, ast.Constant)}
    defaults = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, 'id', '') == 'arg':
            value = node.args[1]
            if isinstance(value, ast.Name):
                defaults[node.args[0].value] = consts.get(value.id)
            elif isinstance(value, ast.JoinedStr):   # f'/{PHOXI_NODE}/trigger_frame'
                defaults[node.args[0].value] = ''.join(
                    consts[v.value.id] if isinstance(v, ast.FormattedValue) else v.value
                    for v in value.values)
            elif isinstance(value, ast.Constant):
                defaults[node.args[0].value] = value.value
    return defaults, consts, tree


def test_points_topic_default_is_where_the_phoxi_driver_publishes():
    """The PhoXi driver's publishers use relative names ('points'): as cell.launch.py
    starts it (node phoxi_camera, no namespace) its cloud is on /points; the launch
    default, the driver's node in the launch, the cycle's config comment and the README
    all say so, and the trigger service is the node's ~/trigger_frame."""
    import ast
    defaults, consts, tree = _launch_defaults()
    assert consts['PHOXI_POINTS'] == '/points' == defaults['points_topic']
    phoxi = [n for n in ast.walk(tree) if isinstance(n, ast.Call)
             and getattr(n.func, 'id', '') == 'LifecycleNode'][0]
    kw = {k.arg: k.value for k in phoxi.keywords}
    assert kw['namespace'].value == '' and kw['name'].id == 'PHOXI_NODE'
    assert consts['PHOXI_NODE'] == 'phoxi_camera'
    assert defaults['capture_service'] == '/phoxi_camera/trigger_frame'
    assert defaults['capture_type'] == 'phoxi_camera_msgs/srv/TriggerFrame'
    readme = (PKG / 'README.md').read_text()
    cell = readme[readme.index('## On the robot cell'):]
    assert '| `points_topic` | `/points` |' in cell
    assert '| `capture_service` | `/phoxi_camera/trigger_frame` |' in cell
    assert '/phoxi_camera/points' not in readme
    cycle_yaml = (PKG.parent / 'push_cell' / 'config' / 'cell_cycle.yaml').read_text()
    assert '/phoxi_camera/trigger_frame' in cycle_yaml
    assert 'phoxi_camera_msgs/srv/TriggerFrame' in cycle_yaml


def test_yumi_controllers_yaml_is_the_drivers_controller():
    import yaml
    from yumi_driver_sim.driver_params import default_controller_joints
    doc = yaml.safe_load((PKG / 'config' / 'yumi_controllers.yaml').read_text())
    jtc = doc['joint_trajectory_controller']['ros__parameters']
    assert tuple(jtc['joints']) == default_controller_joints()
    assert jtc['allow_partial_joints_goal'] is False
    managers = doc['controller_manager']['ros__parameters']
    assert managers['joint_trajectory_controller']['type'] == \
        'joint_trajectory_controller/JointTrajectoryController'
    text = (PKG / 'launch' / 'cell.launch.py').read_text()
    assert "'controllers_file': 'yumi_controllers.yaml'" in text
    assert "'runtime_config_package': 'yumi_driver_sim'" in text


#: The launch arguments of abb_ros2's launch files at the commit cell.repos pins (0705714),
#: and abb_control.launch.py's default for the controller it spawns.
ABB_CONTROL_ARGS = {'runtime_config_package', 'controllers_file', 'description_package',
                    'moveit_config_package', 'description_file', 'prefix',
                    'use_fake_hardware', 'rws_ip', 'rws_port', 'configure_via_rws',
                    'fake_sensor_commands', 'initial_joint_controller', 'launch_rviz'}
ABB_CONTROL_SPAWNS = 'joint_trajectory_controller'
ABB_RWS_CLIENT_ARGS = {'robot_ip', 'robot_port', 'robot_nickname', 'polling_rate',
                       'no_connection_timeout'}


def test_cell_launch_passes_abb_ros2_only_arguments_it_declares():
    import ast
    import yaml
    _, _, tree = _launch_defaults()
    included = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, 'id', '') == \
                'IncludeLaunchDescription':
            source = ast.unparse(node.args[0])
            kw = {k.arg: k.value for k in node.keywords}
            passed = kw['launch_arguments'].func.value   # {...}.items()
            included[source] = {k.value for k in passed.keys}
    control = [v for s, v in included.items() if 'abb_control.launch.py' in s]
    rws = [v for s, v in included.items() if 'abb_rws_client.launch.py' in s]
    assert len(control) == 1 == len(rws), included
    assert control[0] <= ABB_CONTROL_ARGS, control[0] - ABB_CONTROL_ARGS
    assert rws[0] <= ABB_RWS_CLIENT_ARGS, rws[0] - ABB_RWS_CLIENT_ARGS
    # abb_control spawns its initial_joint_controller, not set here: ours has that name.
    assert 'initial_joint_controller' not in control[0]
    doc = yaml.safe_load((PKG / 'config' / 'yumi_controllers.yaml').read_text())
    assert ABB_CONTROL_SPAWNS in doc
