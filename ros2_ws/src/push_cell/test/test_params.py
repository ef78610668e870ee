"""push_cell.params: cell_cycle_node's parameters validated as a whole."""

from push_cell.params import CycleParams, params_from_values
import pytest


def test_defaults_are_valid_and_known_values_apply():
    p = params_from_values({'max_actions': 7, 'unknown': 1})
    assert p.max_actions == 7
    assert p == CycleParams(max_actions=7)
    assert params_from_values({'decision': 'value', 'policy': 'sim_lookahead'}).decision == 'value'


@pytest.mark.parametrize('values, message', [
    ({'decision': 'coin'}, 'expected decision in'),
    ({'decision': 'value'}, 'decision value needs a policy that predicts'),
    ({'quality_threshold': 1.2}, r'expected quality_threshold in \[0, 1\]'),
    ({'max_actions': 0}, 'expected max_actions >= 1'),
    ({'max_consecutive_failures': 0}, 'expected max_consecutive_failures >= 1'),
    ({'retries': -1}, 'expected retries >= 0'),
    ({'scene_timeout': 0.0}, 'expected scene_timeout > 0'),
    ({'motion_timeout': float('nan')}, 'expected motion_timeout > 0'),
    ({'capture_retry': -1.0}, 'expected capture_retry >= 0'),
    ({'policy': ''}, 'expected a non-empty policy'),
    ({'min_contact_points': -1}, 'expected min_contact_points >= 0'),
    ({'pusher_size': (0.02, 0.02)}, r'expected pusher_size \[depth, width, height\]'),
    ({'pusher_size': (0.02, -0.02, 0.05)}, 'expected pusher_size'),
])
def test_out_of_range_values_are_refused(values, message):
    with pytest.raises(ValueError, match=message):
        params_from_values(values)
