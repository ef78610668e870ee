"""Fixtures every test of the repository sees: ROS domain ids, the markers' rule, shared worlds.

pytest loads this file for every test under the repository root (tests/ and each
package's test/), so what more than one package's tests need is defined here once:

- ``ros_domain_id`` / ``next_ros_domain_id``: the ROS domain of a test that talks over
  DDS, from one allocator. Each pytest-xdist worker draws from its own block of ids, so
  parallel workers never share a domain; within a worker consecutive graphs get
  different ids.
- the rule of the ``ros_graph`` marker (pytest.ini): a test that is given a ROS domain
  (``ros_domain_id``, ``ros_env``, ``rclpy_node``, a module's shared graph) must carry
  it, so that ``make test-fast`` (``-m "not ros_graph and not slow_physics"``) never
  starts a graph.
- ``kin``, ``cell``, ``recordings``: the pybullet YuMi, a simulated cell and the
  synthetic recordings that several packages' tests use.

The sim fixtures import their packages when first used, not at the top: every test
session loads this file, also one that runs a package that does not depend on the sim.
"""

import itertools
import os

import pytest

#: ROS domain ids the tests use. Fast DDS's ports are 7400 + 250 * id + offsets; up to
#: id 101 they stay below Linux's ephemeral range (32768-60999), where an id such as
#: 150 (port 44900) can collide with a port the kernel has handed to another socket.
#: Id 0, the default, is left to a developer's own graph.
DOMAIN_IDS = range(1, 101)

# In-process rclpy contexts discover on localhost only, as the graphs' node processes do
# (scripts/graph_launch.py): a test never answers, or is answered by, another machine.
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


def worker_domain_ids(worker: str, workers: int) -> range:
    """The block of DOMAIN_IDS of pytest-xdist worker ``worker`` ('gw3') of ``workers``.

    Without xdist (``worker`` '') the whole range. Blocks of equal size, in worker
    order, so that no two workers of one run share an id.
    """
    index = int(worker[2:]) if worker else 0
    size = len(DOMAIN_IDS) // workers
    if size == 0 or not 0 <= index < workers:
        raise ValueError(f'expected worker gw0..gw{workers - 1} of at most '
                         f'{len(DOMAIN_IDS)} workers, got {worker!r} of {workers}')
    return DOMAIN_IDS[index * size:(index + 1) * size]


@pytest.fixture(scope='session')
def ros_domain_block() -> range:
    """This pytest process's domain ids (its xdist worker's block)."""
    return worker_domain_ids(os.environ.get('PYTEST_XDIST_WORKER', ''),
                             int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1')))


@pytest.fixture(scope='session')
def next_ros_domain_id(ros_domain_block):
    """``next_ros_domain_id()`` -> a domain id of this worker's block, the next in turn.

    For fixtures of module scope that start a graph; a test takes ``ros_domain_id``.
    """
    # Start at a pid-dependent place of the block: two runs on one machine (two
    # worktrees) rarely walk the same ids at the same time.
    turn = itertools.count(os.getpid() * 7)
    return lambda: ros_domain_block[next(turn) % len(ros_domain_block)]


@pytest.fixture
def ros_domain_id(next_ros_domain_id) -> int:
    """A ROS domain id of this test alone (``rclpy.init(domain_id=...)``)."""
    return next_ros_domain_id()


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    """Fail a test that gets a ROS domain without the ``ros_graph`` marker."""
    if 'next_ros_domain_id' in item.fixturenames and \
            item.get_closest_marker('ros_graph') is None:
        pytest.fail('expected @pytest.mark.ros_graph on a test that talks over DDS (it '
                    'uses a ROS domain fixture); make test-fast deselects by that marker',
                    pytrace=False)


@pytest.fixture(scope='module')
def kin(tmp_path_factory):
    """The YuMi in a pybullet DIRECT client, its base at the origin, the cell's bin.

    Module scope, one URDF load per test module.
    """
    import pybullet
    from yumi_motion.cell_layout import CellLayout
    from yumi_motion.yumi import YumiKinematics
    client = pybullet.connect(pybullet.DIRECT)
    yield YumiKinematics(client, (0, 0, 0, 0, 0, 0, 1), str(tmp_path_factory.mktemp('urdf')),
                         world_T_bin=CellLayout().base_T_bin())
    pybullet.disconnect(client)


@pytest.fixture(scope='module')
def cell(request):
    """A SimCell of the module's ``SIM_CONFIG`` (default: no robot), closed after it.

    Module scope: every test that uses it first loads or restores the heap it needs.
    """
    from push_sim.sim_cell import SimCell, SimConfig
    config = getattr(request.module, 'SIM_CONFIG', None) or SimConfig(with_robot=False)
    with SimCell(config) as sim:
        yield sim


@pytest.fixture(scope='session')
def recordings(tmp_path_factory):
    """Folder with the three synthetic recordings of ``record_synthetic_scenes``.

    ``separated_3``, ``touching_pair``, ``clutter_6`` (rosbag2 MCAP + ground-truth JSON),
    written by push_perception's own recorder with its defaults: the same content as the
    repository's committed tests/data recordings, which the whole-graph tests replay.
    """
    from push_perception import record_synthetic
    out = tmp_path_factory.mktemp('recordings')
    assert record_synthetic.main(['--out', str(out)]) == 0
    return out
