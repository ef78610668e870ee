"""Fixtures for whole-graph tests: real node executables over real DDS.

Every test that uses ``ros_env`` gets its own ``ROS_DOMAIN_ID`` (the repository's
conftest.py hands them out, a block per pytest-xdist worker) and localhost-only
discovery, so parallel workers and concurrent runs never answer each other. Nodes
are started from the installed executables, the path ``ros2 run`` uses, and are
always stopped at teardown, whether the test passed or not. Every test here that
uses them is marked ``ros_graph`` (the repository's conftest.py fails one that is not).
"""

import contextlib
import os
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT / 'tests' / 'data'

# Whole-graph tests import their helpers with `from graph_utils import ...`; the node
# processes are started by the same launcher as `make demo` (scripts/graph_launch.py).
for _path in (ROOT / 'tests', ROOT / 'scripts'):
    if str(_path) not in sys.path:
        sys.path.insert(0, str(_path))

from graph_launch import executable, Graph, INSTALL  # noqa: E402, F401, I100


class RosEnv(Graph):
    """The private ROS graph of one test: the demo's launcher, with test conveniences."""

    def __init__(self, domain_id, log_dir):
        # Tests run on Fast DDS's default transport settings, as a user's first run does.
        super().__init__(log_dir, domain_id=domain_id, large_clouds=False)

    def start(self, pkg, exe, *ros_args, params=None):
        """Start an installed node executable; returns the Popen.

        ``ros_args`` are passed after ``--ros-args``; ``params`` (dict) become
        ``-p name:=value`` pairs.
        """
        proc = super().start(pkg, exe, params=params, ros_args=ros_args)
        proc.log_path = proc.log_file.name
        return proc

    def log_text(self, proc):
        if not proc.log_file.closed:
            proc.log_file.flush()
        return pathlib.Path(proc.log_path).read_text(errors='replace')

    def stop_all(self):
        self.close()


@pytest.fixture
def ros_env(tmp_path, request, ros_domain_id):
    """A private ROS domain; node processes started through it are always stopped."""
    env = RosEnv(ros_domain_id, tmp_path)
    yield env
    env.stop_all()
    failed = getattr(request.node, 'rep_call', None)
    if failed is not None and failed.failed:
        for proc in env.processes:
            print(f'----- {proc.args[0]} (exit {proc.returncode}) -----')
            print(env.log_text(proc)[-4000:])


@pytest.fixture
def start_node(ros_env):
    """``start_node(pkg, exe, *ros_args, params=None)`` -> Popen, stopped at teardown."""
    return ros_env.start


@contextlib.contextmanager
def _client_node(domain_id):
    import rclpy
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = rclpy.create_node(f'test_client_{os.getpid()}', context=context)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


@pytest.fixture
def rclpy_node(ros_env):
    """An rclpy node in the test's private domain (own context, shut down after)."""
    with _client_node(ros_env.domain_id) as node:
        yield node


@pytest.fixture(scope='module')
def module_ros_env(tmp_path_factory, next_ros_domain_id):
    """A private ROS domain of one test module, for a graph its tests only read.

    Starting nodes once per module saves their start-up (seconds each); use it only
    where no test changes what another one reads (parameters, latched state).
    """
    env = RosEnv(next_ros_domain_id(), tmp_path_factory.mktemp('module_graph'))
    yield env
    env.stop_all()


@pytest.fixture(scope='module')
def module_rclpy_node(module_ros_env):
    """An rclpy node in the module's shared domain."""
    with _client_node(module_ros_env.domain_id) as node:
        yield node


@pytest.hookimpl(tryfirst=True, hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    setattr(item, 'rep_' + rep.when, rep)
