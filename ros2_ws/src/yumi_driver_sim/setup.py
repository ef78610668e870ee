from glob import glob

from setuptools import find_packages, setup

package_name = 'yumi_driver_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Push policies maintainers',
    maintainer_email='maintainers@push-policies.org',
    description=(
        "The YuMi driver node: sim (on push_sim's world) or real against abb_ros2 with "
        'success only on arrival; trajectories, tracking, the sim and real executors.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'driver_node = yumi_driver_sim.driver_node:main',
        ],
    },
)
