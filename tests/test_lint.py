"""One lint configuration for the whole repository (.flake8, as ament_flake8 enforces)."""

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_flake8_clean():
    targets = ['conftest.py', 'ros2_ws/src', 'tests', 'benchmarks', 'scripts']
    result = subprocess.run(
        [sys.executable, '-m', 'flake8', *targets], cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout[-6000:] + result.stderr[-2000:]
