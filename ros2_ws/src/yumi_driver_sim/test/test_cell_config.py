"""The driver's shipped cell config is the layout's defaults (one source of the numbers)."""

import pathlib

from yumi_motion.cell_layout import CellLayout, check_layout, load_cell_layout

CONFIG = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'cell.yaml'


def test_cell_yaml_is_the_default_layout():
    assert load_cell_layout(str(CONFIG)) == check_layout(CellLayout())


def test_cell_yaml_place_pose_is_the_driver_default():
    import yaml
    from yumi_driver_sim.driver_params import DriverParams
    params = yaml.safe_load(CONFIG.read_text())['driver_node']['ros__parameters']
    assert tuple(params['place_pose']) == DriverParams().place_pose


def test_grasp_quality_reads_the_drivers_workspace_from_cell_yaml():
    # One source of the numbers on the cell: both launch files pass cell.yaml's
    # workspace rule to grasp_quality_node; its own yaml and defaults hold the same.
    import pytest
    import yaml
    from grasp_quality.grasp_quality_node import GraspQualityNodeParams
    from yumi_driver_sim.cell_config import reach_params, REACH_PARAMS
    values = reach_params(str(CONFIG))
    assert set(values) == set(REACH_PARAMS)
    node_yaml = CONFIG.parents[2] / 'grasp_quality' / 'config' / 'grasp_quality.yaml'
    mine = yaml.safe_load(node_yaml.read_text())['grasp_quality_node']['ros__parameters']
    for name, value in values.items():
        assert mine[name] == value, name
        assert getattr(GraspQualityNodeParams(), name) == pytest.approx(value), name
    for launch in ('cell.launch.py', 'sim.launch.py'):
        text = (CONFIG.parents[1] / 'launch' / launch).read_text()
        grasp = text[text.index("executable='grasp_quality_node'"):]
        assert "'grasp_quality.yaml') + cell_reach()" in grasp[:300], launch


def test_the_launch_files_lookups_read_the_installed_cell_yaml():
    from yumi_driver_sim.cell_config import cell_reach, config, reach_params
    [path] = config('yumi_driver_sim', 'cell.yaml')
    assert path.endswith('share/yumi_driver_sim/config/cell.yaml')
    assert cell_reach() == [reach_params(path)]
    assert config('yumi_driver_sim', 'no_such_file.yaml') == []


def test_a_parameter_file_without_the_workspace_is_refused(tmp_path):
    import pytest
    from yumi_driver_sim.cell_config import reach_params
    path = tmp_path / 'cell.yaml'
    path.write_text('driver_node:\n  ros__parameters:\n    approach_height: 0.15\n')
    with pytest.raises(ValueError, match='expected workspace_min, workspace_max, '
                                         'min_push_height under driver_node'):
        reach_params(str(path))
