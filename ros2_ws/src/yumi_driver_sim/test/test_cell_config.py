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
