from setuptools import find_packages, setup

package_name = 'push_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Push policies maintainers',
    maintainer_email='maintainers@push-policies.org',
    description=(
        'The simulated world: pybullet bin world, heaps, objects, the simulated PhoXi '
        'camera, SimCell, grasp physics (jaws, suction seal) and scene recordings. No '
        'rclpy.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'record_sim_scenes = push_sim.record:main',
        ],
    },
)
