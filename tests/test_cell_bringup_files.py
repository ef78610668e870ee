"""The robot cell's bring-up files agree with the workspace (issue 27).

``cell.repos`` pins every third-party driver at a commit and supplies every message
package the tests only have as test-only copies (``tests/interfaces``); the Dockerfile
installs every ROS package and rosdep key the workspace's package.xml files name, and its
shared-memory note matches the Fast DDS profile the nodes load.
"""

import pathlib
import re
import xml.etree.ElementTree as ET

import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC = ROOT / 'ros2_ws' / 'src'
DOCKERFILE = (ROOT / 'docker' / 'Dockerfile').read_text()

#: Test-only interface package -> the cell.repos repository that ships it (read in the
#: pinned commits: phoxi_camera_msgs in PhoXi-ROS-API, abb_robot_msgs and
#: abb_rapid_sm_addin_msgs in gbartyzel/abb_ros2_msgs).
SHIPPED_BY = {'phoxi_camera_msgs': 'photoneo/PhoXi-ROS-API',
              'abb_robot_msgs': 'gbartyzel/abb_ros2_msgs',
              'abb_rapid_sm_addin_msgs': 'gbartyzel/abb_ros2_msgs'}
#: abb_ros2's own abb.repos (its build needs them), and the YuMi driver itself.
ABB_ROS2 = {'PickNikRobotics/abb_ros2', 'ros-industrial/abb_libegm',
            'ros-industrial/abb_librws', 'ros-industrial/abb_egm_rws_managers'}
#: In the image's base (ros:jazzy-ros-base, REP 2001 ros_core): not apt-installed again.
ROS_BASE = {'rclpy', 'std_msgs', 'builtin_interfaces', 'action_msgs', 'lifecycle_msgs',
            'rcl_interfaces', 'rosidl_default_runtime', 'launch', 'ament_index_python'}
#: rosdep pip keys -> the pip distribution (requirements-cell.txt installs them).
PIP_KEYS = {'python3-pybullet-pip': 'pybullet', 'python-fcl-pip': 'python-fcl',
            'python3-trimesh-pip': 'trimesh', 'python3-rosbags-pip': 'rosbags'}


def pinned_repositories() -> dict:
    """{owner/name: version} of cell.repos."""
    doc = yaml.safe_load((ROOT / 'cell.repos').read_text())
    found = {}
    for entry in doc['repositories'].values():
        assert entry['type'] == 'git', entry
        match = re.fullmatch(r'https://github\.com/([\w.-]+/[\w.-]+?)\.git', entry['url'])
        assert match, entry['url']
        found[match.group(1)] = str(entry['version'])
    return found


def workspace_dependencies() -> set:
    """Every depend / exec_depend of the workspace's package.xml files, but its own."""
    names, deps = set(), set()
    for path in SRC.glob('*/package.xml'):
        root = ET.fromstring(path.read_text())
        names.add(root.find('name').text.strip())
        deps |= {e.text.strip() for tag in ('depend', 'exec_depend') for e in root.iter(tag)}
    return deps - names


def apt_packages() -> set:
    """Packages of the Dockerfile's apt-get install."""
    block = DOCKERFILE[DOCKERFILE.index('apt-get install'):DOCKERFILE.index('rm -rf')]
    return set(re.findall(r'(?<![\w-])((?:ros-jazzy|python3|lib)[\w.+-]*)', block))


def test_cell_repos_pins_every_driver_at_a_commit():
    repos = pinned_repositories()
    for repo, version in repos.items():
        assert re.fullmatch(r'[0-9a-f]{40}', version), (repo, version)
    assert ABB_ROS2 | set(SHIPPED_BY.values()) <= set(repos)
    # Every message package the tests stand in for comes from a pinned repository.
    copies = {p.name for p in (ROOT / 'tests' / 'interfaces').iterdir()
              if (p / 'package.xml').exists()}
    assert copies and copies <= set(SHIPPED_BY), copies - set(SHIPPED_BY)


def test_dockerfile_installs_every_dependency_of_the_workspace():
    apt = apt_packages()
    requirements = {line.split('==')[0] for line in
                    (ROOT / 'requirements-cell.txt').read_text().splitlines()
                    if line and not line.startswith('#')}
    deps = workspace_dependencies()
    assert {'control_msgs', 'python3-rosbags-pip'} <= deps
    for dep in sorted(deps - ROS_BASE):
        if dep in PIP_KEYS:
            assert PIP_KEYS[dep] in requirements, dep
        elif dep.startswith('python'):
            assert dep in apt, dep
        else:
            assert 'ros-jazzy-' + dep.replace('_', '-') in apt, dep
    assert 'ros-jazzy-control-msgs' in apt


def test_dockerfile_shm_note_matches_the_fastdds_profile():
    profile = (SRC / 'push_perception' / 'config' / 'fastdds_large_clouds.xml').read_text()
    segment = int(re.search(r'<segment_size>(\d+)</segment_size>', profile).group(1))
    assert segment == 128 * 2**20
    assert f'{segment // 2**20} MB segment' in DOCKERFILE and '64 MB' in DOCKERFILE
    readme = (SRC / 'yumi_driver_sim' / 'README.md').read_text()
    sizes = {int(m) for text in (DOCKERFILE, readme)
             for m in re.findall(r'--shm-size=(\d+)m', text)}
    # One size everywhere, room for the two participants with the profile that hold a
    # full frame at once (the camera driver and segmentation_node).
    assert len(sizes) == 1 and sizes.pop() * 2**20 >= 2 * segment
