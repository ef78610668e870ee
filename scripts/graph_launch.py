"""Start installed node executables as separate processes, the way ``ros2 run`` does.

ROS 2 launch is not on PyPI, so on this machine the demo and the benchmarks start
the graph with this small helper; on the cell the same nodes start from
``ros2 launch yumi_driver_sim sim.launch.py``. Each graph gets a private
``ROS_DOMAIN_ID`` with localhost-only discovery, so it never answers another
graph's services, and every process is stopped when the graph closes.
"""

import os
import pathlib
import random
import signal
import subprocess
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
INSTALL = ROOT / 'ros2_ws' / 'install'
LARGE_CLOUDS_PROFILE = (INSTALL / 'push_perception' / 'share' / 'push_perception' / 'config'
                        / 'fastdds_large_clouds.xml')


def executable(pkg, exe):
    path = INSTALL / pkg / 'lib' / pkg / exe
    if not path.exists():
        raise FileNotFoundError(f'expected installed executable {path}; run make setup')
    return path


def param_text(value):
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ','.join(param_text(v) for v in value) + ']'
    if value == '':
        return "''"   # rcl reads the value as YAML: an empty text is no value at all
    return str(value)


def private_domain_id() -> int:
    """A random ROS_DOMAIN_ID in 1..100: Fast DDS's ports (7400 + 250 x id + offsets)
    stay below Linux's ephemeral range (32768 and up) there."""
    return random.SystemRandom().randint(1, 100)


class Graph:
    """A set of node processes in one private ROS domain."""

    def __init__(self, log_dir, domain_id=None, large_clouds=True):
        self.domain_id = domain_id or private_domain_id()
        self.log_dir = pathlib.Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = dict(os.environ)
        self.env.update({
            'ROS_DOMAIN_ID': str(self.domain_id),
            'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
            'PYTHONUNBUFFERED': '1',
        })
        self.env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
        if large_clouds and 'FASTRTPS_DEFAULT_PROFILES_FILE' not in os.environ:
            # Full-resolution clouds overflow Fast DDS's default shared-memory queue.
            self.env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(LARGE_CLOUDS_PROFILE)
        self.processes = []

    def use_in_this_process(self):
        """Make this process's own rclpy participants use the graph's DDS settings."""
        if 'FASTRTPS_DEFAULT_PROFILES_FILE' in self.env:
            os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = \
                self.env['FASTRTPS_DEFAULT_PROFILES_FILE']

    def start(self, pkg, exe, params=None, ros_args=()):
        args = [str(executable(pkg, exe))]
        extra = list(ros_args)
        for name, value in (params or {}).items():
            extra += ['-p', f'{name}:={param_text(value)}']
        if extra:
            args += ['--ros-args'] + extra
        log = open(self.log_dir / f'{exe}-{len(self.processes)}.log', 'w')
        proc = subprocess.Popen(args, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        proc.log_file = log
        self.processes.append(proc)
        return proc

    def check_alive(self):
        for proc in self.processes:
            if proc.poll() is not None:
                raise RuntimeError(
                    f'{proc.args[0]} exited with {proc.returncode}; see {proc.log_file.name}')

    def close(self):
        for proc in self.processes:
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + 5.0
        for proc in self.processes:
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait(timeout=5.0)
            proc.log_file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
