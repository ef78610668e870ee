"""Every package's package.xml declares what its Python code imports (rosdep on the cell).

`rosdep install --from-paths ros2_ws/src` on the cell installs exactly what package.xml
declares, so an import that package.xml does not name fails there, not here (this
machine's venv has everything). The scan reads each package's modules with ``ast``:
workspace packages and ROS packages must be ``exec_depend`` (or ``depend``); third-party
modules must be declared by their rosdep key, or, for what has no rosdep key, named in a
``<!-- pip: DIST ... -->`` comment and listed in requirements-cell.txt (docker/Dockerfile
pip-installs it); test-only imports may be ``test_depend``.
"""

import ast
import pathlib
import re
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC = ROOT / 'ros2_ws' / 'src'

#: Module -> rosdep key (ros/rosdistro rosdep/python.yaml).
ROSDEP = {
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'cv2': 'python3-opencv',
    'yaml': 'python3-yaml', 'pandas': 'python3-pandas', 'matplotlib': 'python3-matplotlib',
    'shapely': 'python3-shapely', 'pytest': 'python3-pytest',
    # pip keys of rosdep/python.yaml (rosdep installs them with pip)
    'trimesh': 'python3-trimesh-pip', 'pybullet': 'python3-pybullet-pip',
    'pybullet_data': 'python3-pybullet-pip', 'fcl': 'python-fcl-pip',
    'rosbags': 'python3-rosbags-pip',
}
#: Module -> pip distribution, for modules with no rosdep key at all.
PIP = {'statsmodels': 'statsmodels', 'ray': 'ray', 'open3d': 'open3d'}
#: Modules that ship with a ROS package of another name.
ROS_ALIASES = {'launch_ros': 'launch_ros', 'launch': 'launch',
               'ament_index_python': 'ament_index_python'}
#: Not dependencies: the build tool.
IGNORED = {'setuptools'}


def packages():
    return sorted(p.parent for p in SRC.glob('*/package.xml')
                  if (p.parent / 'setup.py').exists())


def imports(files) -> set:
    found = set()
    for path in files:
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                found.update(a.name.split('.')[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split('.')[0])
    return {m for m in found if m not in sys.stdlib_module_names and m not in IGNORED}


def declared(pkg: pathlib.Path) -> tuple[set, set, str]:
    text = (pkg / 'package.xml').read_text()
    root = ET.fromstring(text)
    run = {e.text.strip() for tag in ('depend', 'exec_depend') for e in root.iter(tag)}
    test = {e.text.strip() for e in root.iter('test_depend')}
    return run, test, text


def requirement(module: str, workspace: set) -> str:
    if module in workspace or module in ROS_ALIASES:
        return ROS_ALIASES.get(module, module)
    if module in ROSDEP:
        return ROSDEP[module]
    if module in PIP:
        return 'pip:' + PIP[module]
    return module  # a ROS message or library package: its own name


def missing_for(pkg: pathlib.Path) -> list:
    workspace = {p.name for p in SRC.glob('*') if (p / 'package.xml').exists()}
    run, test, text = declared(pkg)
    pip_listed = set(re.findall(r'pip: *([A-Za-z0-9_.-]+)', text))
    cell = (ROOT / 'requirements-cell.txt').read_text()
    code = [f for f in pkg.rglob('*.py') if 'test' not in f.relative_to(pkg).parts[:1]
            and f.name != 'setup.py']
    tests = [f for f in (pkg / 'test').rglob('*.py')] if (pkg / 'test').exists() else []
    problems = []
    for kind, files, allowed in (('exec', code, run), ('test', tests, run | test)):
        for module in sorted(imports(files) - {pkg.name}):
            need = requirement(module, workspace)
            if need.startswith('pip:'):
                dist = need[4:]
                if dist not in pip_listed:
                    problems.append(f'{module} ({kind}): no <!-- pip: {dist} --> comment')
                elif not re.search(rf'^{re.escape(dist)}\b', cell, re.M) and \
                        f'optional pip: {dist}' not in text:
                    problems.append(f'{module}: pip {dist} not in requirements-cell.txt')
            elif need not in allowed:
                problems.append(f'{module} ({kind}): package.xml lacks {need}')
    return problems


@pytest.mark.parametrize('pkg', packages(), ids=lambda p: p.name)
def test_package_xml_declares_every_import(pkg):
    assert missing_for(pkg) == []


def test_the_scan_sees_a_missing_dependency(tmp_path):
    pkg = tmp_path / 'demo_pkg'
    (pkg / 'demo_pkg').mkdir(parents=True)
    (pkg / 'setup.py').write_text('from setuptools import setup\n')
    (pkg / 'package.xml').write_text(
        '<package format="3"><name>demo_pkg</name>'
        '<exec_depend>python3-numpy</exec_depend><!-- pip: statsmodels --></package>')
    (pkg / 'demo_pkg' / 'core.py').write_text(
        'import numpy\nimport statsmodels\nimport cv2\nfrom rclpy.node import Node\n')
    assert missing_for(pkg) == ['cv2 (exec): package.xml lacks python3-opencv',
                                'rclpy (exec): package.xml lacks rclpy']


def test_planner_bound_is_the_drivers_workspace():
    """One wall margin: every push point push_planner plans (the pusher's centre, for an
    axis-aligned push) lies inside the driver's default workspace (yumi_motion's
    CellLayout), and no point of the workspace is one the planner would never plan to
    (issue 12: the planner planned to 10 mm from a wall, the driver refused beyond 15 mm)."""
    import numpy as np
    from push_planner.collision import pusher_bounds
    from push_planner.scene import BinGeometry, PlannerConfig
    from push_sim.bin_world import BinParams
    from yumi_motion.cell_layout import CellLayout
    bounds = pusher_bounds(BinGeometry(tuple(BinParams().size)),
                           np.array([[1.0, 0.0], [0.0, 1.0]]), PlannerConfig())
    reach = np.array([bounds[0, 0], bounds[1, 1]])
    np.testing.assert_allclose(CellLayout().workspace_max[:2], reach, atol=1e-12)
    np.testing.assert_allclose(CellLayout().workspace_min[:2], -reach, atol=1e-12)
