"""push_cell.params: cell_cycle_node's parameters validated as a whole."""

import array
import pathlib

from push_cell.decision import PUSH_CALIBRATION
from push_cell.params import CycleParams, params_from_values
import pytest
import yaml


def test_defaults_are_valid_and_known_values_apply():
    p = params_from_values({'max_actions': 7, 'unknown': 1})
    assert p.max_actions == 7
    assert p == CycleParams(max_actions=7)
    assert params_from_values({'decision': 'value', 'policy': 'sim_lookahead'}).decision == 'value'
    # Issue 26's one stop rule: two failed actions in a row (VGN's), for the node too.
    assert CycleParams().max_consecutive_failures == 2


@pytest.mark.parametrize('values, message', [
    ({'decision': 'coin'}, 'expected decision in'),
    ({'decision': 'value'}, 'decision value needs a policy that predicts'),
    ({'quality_threshold': 1.2}, r'expected quality_threshold in \[0, 1\]'),
    ({'max_actions': 0}, 'expected max_actions >= 1'),
    ({'max_consecutive_failures': 0}, 'expected max_consecutive_failures >= 1'),
    ({'retries': -1}, 'expected retries >= 0'),
    ({'scene_timeout': 0.0}, 'expected scene_timeout > 0'),
    ({'motion_timeout': float('nan')}, 'expected motion_timeout > 0'),
    ({'capture_retry': -1.0}, r'expected capture_retry 0 \(never\) or >= 0.5 s'),
    ({'capture_retry': 1e-6}, r'expected capture_retry 0 \(never\) or >= 0.5 s, got 1e-06'),
    ({'grasps_per_object': 10**12}, 'expected grasps_per_object <= 4294967295'),
    ({'retries': 11}, 'expected retries <= 10, got 11'),
    ({'policy': ''}, 'expected a non-empty policy'),
    ({'min_contact_points': -1}, 'expected min_contact_points >= 0'),
    ({'pusher_size': (0.02, 0.02)}, r'expected pusher_size \[depth, width, height\]'),
    ({'pusher_size': (0.02, -0.02, 0.05)}, 'expected pusher_size'),
    ({'push_calibration_predicted': (0.5, 0.9)}, 'expected push_calibration_predicted'),
    ({'push_calibration_predicted': (0.9, 0.5), 'push_calibration_picked': (0.1, 0.2)},
     'strictly increasing'),
    ({'push_calibration_picked': (1.5,)}, r'knots in \[0, 1\]'),
])
def test_out_of_range_values_are_refused(values, message):
    with pytest.raises(ValueError, match=message):
        params_from_values(values)


def test_the_push_calibration_defaults_to_the_fitted_map_and_takes_rclpy_arrays():
    assert CycleParams().push_calibration == PUSH_CALIBRATION
    p = params_from_values({'push_calibration_predicted': array.array('d', [0.2, 0.8]),
                            'push_calibration_picked': [0.1, 0.3]})
    assert p.push_calibration == ((0.2, 0.8), (0.1, 0.3))


def test_the_yaml_holds_the_dataclass_defaults():
    path = pathlib.Path(__file__).parents[1] / 'config' / 'cell_cycle.yaml'
    values = yaml.safe_load(path.read_text())['cell_cycle_node']['ros__parameters']
    defaults = CycleParams()
    for name, value in values.items():
        default = getattr(defaults, name)
        if isinstance(default, tuple):
            assert tuple(value) == pytest.approx(default), name
        elif isinstance(default, (str, bool)):
            assert value == default, name
        else:
            assert value == pytest.approx(default), name
    assert {'push_calibration_predicted', 'push_calibration_picked'} <= set(values)
