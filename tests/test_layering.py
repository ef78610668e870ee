"""The layers of the workspace, checked on what a fresh interpreter actually imports.

- The real-arm side of the driver (real_node and what it runs) imports nothing of the
  simulated world (push_sim) and no pybullet world of its own beyond the YuMi model.
- The planner plugins and the study take the world from push_sim, not from the driver.
- The core packages import no rclpy.
"""

import json
import subprocess
import sys

import pytest


def _imported(modules, prefixes):
    code = ('import importlib, json, sys\n'
            f'for m in {list(modules)!r}:\n'
            '    importlib.import_module(m)\n'
            f'print(json.dumps(sorted({{m.split(".")[0] for m in sys.modules '
            f'if m.split(".")[0] in {list(prefixes)!r}}})))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


REAL_SIDE = ['yumi_driver_sim.real_node', 'yumi_driver_sim.real_executor',
             'yumi_driver_sim.driver_params', 'yumi_driver_sim.trajectory',
             'yumi_driver_sim.tracking', 'yumi_driver_sim.smart_gripper',
             'yumi_driver_sim.node_base']


def test_the_real_driver_imports_nothing_of_the_world():
    assert _imported(REAL_SIDE, ['push_sim']) == []


@pytest.mark.parametrize('modules', [
    ['push_lookahead.policies', 'push_lookahead.forward_model', 'push_lookahead.parallel'],
    ['push_experiment.cli', 'push_experiment.cell_cycle_study', 'push_experiment.make_study',
     'push_experiment.clutter_removal', 'push_experiment.grasp_calibration',
     'push_experiment.heldout_world'],
], ids=['push_lookahead', 'push_experiment'])
def test_the_plugins_and_the_study_take_the_world_from_push_sim(modules):
    assert _imported(modules, ['push_sim', 'yumi_driver_sim']) == ['push_sim']


def test_the_core_packages_import_no_rclpy():
    core = ['push_core.frames', 'push_core.gripper', 'push_core.scene_check',
            'push_core.health', 'yumi_motion.yumi', 'yumi_motion.push_motion',
            'yumi_motion.grasp_motion', 'push_sim.sim_cell', 'push_sim.grasp_execution',
            'grasp_quality.evaluate', 'push_planner.policies', 'push_perception.pipeline']
    assert _imported(core, ['rclpy']) == []
