"""The study runs installed policies: push_planner's registry, whatever was imported."""

import subprocess
import sys

from push_experiment import cli
from push_experiment.config import registered_policies
from push_planner.registry import installed_policies
import pytest

REQUIRED = ['--heaps', '1', '--seed', '0', '--out', 'unused']
OURS = {'quasi_random', 'boundary_shear', 'free_space', 'max_clearance', 'cluster_diffusion',
        'finger_clearance', 'sim_lookahead', 'quality_lookahead'}


def test_registered_policies_are_the_installed_ones():
    assert registered_policies() == installed_policies()
    assert OURS <= set(registered_policies())


def test_the_command_line_accepts_every_installed_policy_and_names_the_unknown():
    parser = cli.build_parser()
    args = parser.parse_args(REQUIRED + ['--policies', 'sim_lookahead', 'finger_clearance'])
    assert cli.config_from_args(args).policies == ('sim_lookahead', 'finger_clearance')
    args = parser.parse_args(REQUIRED + ['--policies', 'boundary_shear', 'shove'])
    with pytest.raises(ValueError) as err:
        cli.config_from_args(args)
    assert str(err.value) == (f'expected policies among {installed_policies()}, '
                              "got unknown ['shove']")


def test_a_fresh_process_lists_sim_lookahead_without_importing_push_lookahead():
    # The old registry filled itself when push_experiment.policies was imported.
    code = ('import sys\n'
            'from push_experiment.config import registered_policies\n'
            'print("sim_lookahead" in registered_policies(), "push_lookahead" in sys.modules)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ['True', 'False']
