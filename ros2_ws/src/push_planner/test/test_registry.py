"""Tests of push_planner.registry: policies found by entry point, never by import.

A third-party policy is installed here the way pip or colcon installs one: a
distribution's ``*.dist-info`` folder with an ``entry_points.txt`` on ``sys.path``,
written into a temporary folder.
"""

import subprocess
import sys
import textwrap

from numpy.testing import assert_allclose
from push_planner import registry
from push_planner.policies import plan_push, PushPlan
from push_planner.registry import (check_policy_name, GROUP, installed_policies, load_policy,
                                   PolicyLoadError, prepare_policy)
from push_planner.scene import PlannerConfig, Scene
from push_planner.synthetic import box_object
import pytest

# The policies push_planner's setup.py declares.
OWN = {'quasi_random': 'push_planner.policies:quasi_random',
       'boundary_shear': 'push_planner.policies:boundary_shear',
       'free_space': 'push_planner.policies:free_space',
       'max_clearance': 'push_planner.policies:max_clearance',
       'cluster_diffusion': 'push_planner.policies:cluster_diffusion',
       'finger_clearance': 'push_planner.clearance:finger_clearance',
       **{f'{name}_paper': f'push_planner.paper_policies:{name}_paper'
          for name in ('quasi_random', 'boundary_shear', 'free_space', 'max_clearance',
                       'cluster_diffusion')}}

PLUGIN = textwrap.dedent("""
    import numpy as np
    from push_planner.candidates import (candidate_pushes, first_collision_free,
                                         plan_from_candidate, PlanFailure)

    def first_object_forward(context, rng):
        candidates = candidate_pushes(context, np.array([0]), np.array([[1.0, 0.0]]))
        found = first_collision_free(context, candidates, np.array([0]))
        if isinstance(found, str):
            return PlanFailure(found, 'test_forward')
        return plan_from_candidate(context, candidates, found, 'test_forward', 1.0)

    NOT_A_FUNCTION = 3

    PREPARED = []

    def _prepare(config):
        PREPARED.append(config.n_directions)
        return f'prepared for {config.n_directions} directions'

    first_object_forward.prepare = _prepare
""")


def _install(folder, name: str, entries: dict, module: str = '') -> None:
    """A distribution ``name`` declaring ``entries`` in GROUP, as pip would install it."""
    info = folder / f'{name}-0.1.dist-info'
    info.mkdir()
    (info / 'METADATA').write_text(f'Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n')
    lines = ''.join(f'{key} = {value}\n' for key, value in entries.items())
    (info / 'entry_points.txt').write_text(f'[{GROUP}]\n{lines}')
    if module:
        (folder / f'{name}.py').write_text(module)


@pytest.fixture
def site(tmp_path, monkeypatch):
    """A temporary site folder on sys.path; the registry forgets it afterwards."""
    monkeypatch.syspath_prepend(str(tmp_path))
    registry.refresh()
    yield tmp_path
    monkeypatch.undo()
    registry.refresh()


def _scene():
    return Scene((box_object(0, [0.0, 0.0], [0.02, 0.02], 0.04),
                  box_object(1, [0.0, 0.08], [0.02, 0.02], 0.04)))


def test_push_planner_declares_the_five_their_paper_versions_and_finger_clearance():
    entries = {e.name: e.value for e in registry.metadata.entry_points(group=GROUP)
               if e.dist.name.replace('-', '_') == 'push_planner'}
    assert entries == OWN
    assert set(OWN) <= set(installed_policies())
    assert installed_policies() == sorted(installed_policies())


def test_unknown_policy_message_lists_every_installed_policy():
    with pytest.raises(ValueError) as err:
        check_policy_name('shove')
    assert str(err.value) == f"expected policy one of {installed_policies()}, got 'shove'"
    with pytest.raises(ValueError, match='got None'):
        check_policy_name(None)
    assert check_policy_name('free_space') == 'free_space'


def test_an_installed_third_party_policy_is_served_by_name(site):
    assert 'test_forward' not in installed_policies()
    _install(site, 'third_party_policy', {'test_forward': 'third_party_policy:'
                                                          'first_object_forward'}, PLUGIN)
    registry.refresh()
    assert 'test_forward' in installed_policies()
    plan = plan_push(_scene(), 'test_forward', PlannerConfig())
    assert isinstance(plan, PushPlan) and plan.policy == 'test_forward'
    assert plan.object_id == 0 and plan.score == 1.0
    assert_allclose(plan.direction, [1.0, 0.0])
    assert load_policy('test_forward') is load_policy('test_forward')     # loaded once
    # Its one-off set-up, as planner_node runs it for its policy parameter.
    assert prepare_policy('test_forward', PlannerConfig(n_directions=8)) == \
        'prepared for 8 directions'
    assert sys.modules['third_party_policy'].PREPARED == [8]
    assert prepare_policy('boundary_shear', PlannerConfig()) == ''     # nothing to set up
    with pytest.raises(ValueError, match="got 'shove'"):
        prepare_policy('shove', PlannerConfig())


def test_a_broken_plugin_fails_naming_itself_and_the_others_still_plan(site):
    _install(site, 'broken_policies', {'missing': 'no_such_module_here:policy',
                                       'constant': 'third_party_policy:NOT_A_FUNCTION',
                                       'boundary_shear': 'third_party_policy:NOT_A_FUNCTION'})
    (site / 'third_party_policy.py').write_text(PLUGIN)
    registry.refresh()
    with pytest.raises(PolicyLoadError, match=r"policy 'missing' \(no_such_module_here:policy, "
                                              r'from broken_policies\) failed to load: '
                                              r'ModuleNotFoundError'):
        plan_push(_scene(), 'missing', PlannerConfig())
    with pytest.raises(PolicyLoadError, match="policy 'constant' .* is not callable, got int"):
        load_policy('constant')
    # Two distributions, one name, different targets: ambiguous, so neither is used.
    with pytest.raises(PolicyLoadError, match="'boundary_shear' is declared by more than one"):
        load_policy('boundary_shear')
    assert isinstance(plan_push(_scene(), 'free_space', PlannerConfig()), PushPlan)


def test_a_policy_is_found_without_importing_its_module_and_loaded_on_first_use():
    # A fresh interpreter: nothing imported but the registry and plan_push.
    code = textwrap.dedent("""
        import sys
        from push_planner.registry import check_policy_name
        check_policy_name('finger_clearance')
        print('push_planner.clearance' in sys.modules)
        from push_planner.policies import plan_push
        from push_planner.synthetic import random_box_scene
        import numpy as np
        plan = plan_push(random_box_scene(6, np.random.default_rng(1)), 'finger_clearance')
        print(plan.policy, 'push_planner.clearance' in sys.modules)
    """)
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ['False', 'finger_clearance', 'True']
