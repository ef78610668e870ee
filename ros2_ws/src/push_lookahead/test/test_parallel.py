"""sim_lookahead over several processes (push_lookahead.parallel): the same scores and
the same push as in one process, bit for bit; helpers that die are replaced."""

from dataclasses import replace
import subprocess
import sys
import textwrap
import time

import numpy as np
from push_lookahead import parallel, policies
from push_planner.candidates import PlanContext
from push_planner.policies import plan_push, PushPlan
from push_planner.registry import prepare_policy
from push_planner.scene import BinGeometry, object_from_mesh, PlannerConfig, Scene
import pytest
import trimesh

CONFIG = PlannerConfig()
BIN = BinGeometry((0.40, 0.30, 0.10))


def placed(obj_id, mesh, x, y):
    """``mesh`` resting on the floor at (x, y)."""
    mesh.apply_translation([x, y, -mesh.bounds[0, 2]])
    return object_from_mesh(obj_id, mesh)


@pytest.fixture(scope='module', autouse=True)
def helpers():
    yield
    parallel.shutdown()


def scenes():
    """Three rolling cylinders on their sides, nearly touching (chaotic under a push), and
    two boxes with a ball; the meshes' footprints only (segmented) for the second."""
    def lying(obj_id, x, y):
        mesh = trimesh.creation.cylinder(radius=0.02, height=0.06, sections=24)
        mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
        return placed(obj_id, mesh, x, y)
    rolling = Scene((lying(0, 0.0, 0.0), lying(1, 0.041, 0.0), lying(2, 0.0, 0.062)), BIN)
    mixed = [placed(0, trimesh.creation.box(extents=(0.04, 0.03, 0.05)), -0.03, 0.0),
             placed(1, trimesh.creation.box(extents=(0.03, 0.05, 0.03)), 0.006, 0.0),
             placed(2, trimesh.creation.icosphere(subdivisions=2, radius=0.02), 0.0, 0.045)]
    flat = Scene(tuple(replace(o, mesh=None) for o in mixed), BIN)
    return [rolling, flat]


def test_balance_gives_every_job_once_with_near_equal_costs():
    assert parallel.balance([5, 1, 1, 1, 1, 1], 2) == [[0], [1, 2, 3, 4, 5]]
    assert parallel.balance([1, 1, 1, 1], 2) == [[0, 2], [1, 3]]
    assert parallel.balance([3, 3, 2, 2, 2], 3) == [[0, 4], [1], [2, 3]]
    assert parallel.balance([1], 2) == [[0], []]
    # A longer push costs more steps; the rebuild and grasp evaluation are a constant.
    short, long = parallel.job_costs([((0, 0, 0), (0.01, 0, 0), 0.6),
                                      ((0, 0, 0), (0, 0.1, 0), 0.6)])
    assert long - short == 240 - 24
    assert short == 24 + 96 + parallel.QUALITY_STEPS


@pytest.mark.slow_physics
def test_parallel_scores_and_choice_equal_one_process():
    for scene in scenes():
        pool = policies.sim_lookahead_candidates(PlanContext(scene, CONFIG),
                                                 np.random.default_rng(0))
        assert len(pool) >= 2
        alone = policies.sim_lookahead_scores(scene, CONFIG.pusher, pool)
        index = policies.best_index(alone)
        best = pool[index]                           # what sim_lookahead keeps alone
        for workers in (2, 3):
            split = policies.sim_lookahead_scores(scene, CONFIG.pusher, pool, workers=workers)
            assert split == alone                    # exact, not approximately
            many = plan_push(scene, 'sim_lookahead',
                             replace(CONFIG, lookahead_workers=workers),
                             np.random.default_rng(0))
            assert isinstance(many, PushPlan)
            np.testing.assert_array_equal(many.start, best.start)
            np.testing.assert_array_equal(many.end, best.end)
            assert (many.object_id, many.score) == (best.object_id, alone[index])


@pytest.mark.slow_physics
def test_a_dead_helper_is_replaced_and_a_bad_worker_count_is_refused():
    scene = scenes()[0]
    pool = policies.sim_lookahead_candidates(PlanContext(scene, CONFIG),
                                             np.random.default_rng(0))
    expected = policies.sim_lookahead_scores(scene, CONFIG.pusher, pool)
    parallel.warm_up(2)
    for process in list(parallel._pool(1)._processes.values()):
        process.kill()
        process.join()
    assert policies.sim_lookahead_scores(scene, CONFIG.pusher, pool, workers=2) == expected
    with pytest.raises(ValueError, match='expected integer lookahead_workers >= 1'):
        PlannerConfig(lookahead_workers=0)


def test_prepare_starts_the_helpers_that_planner_node_would_start_at_its_first_plan():
    parallel.shutdown()
    assert prepare_policy('sim_lookahead', PlannerConfig(lookahead_workers=1)) == \
        'no helper process (lookahead_workers 1)'
    assert parallel._POOL is None
    assert prepare_policy('sim_lookahead', PlannerConfig(lookahead_workers=3)) == \
        '2 helper processes started'
    pool = parallel._pool(2)
    assert len(pool._processes) == 2 and all(p.is_alive() for p in pool._processes.values())
    parallel.shutdown()


def test_a_helper_ends_when_its_planner_process_is_killed():
    # The pool's queue would keep a helper of a killed process waiting for ever.
    code = textwrap.dedent("""
        from push_lookahead import parallel
        parallel.warm_up(2)
        print(*parallel._pool(1)._processes, flush=True)
        input()
    """)
    proc = subprocess.Popen([sys.executable, '-c', code], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    helper = int(proc.stdout.readline())
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline and _alive(helper):
        time.sleep(0.2)
    assert not _alive(helper)


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie does not; an orphan is reaped by init)."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except FileNotFoundError:
        return False
