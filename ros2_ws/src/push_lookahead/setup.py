from setuptools import find_packages, setup

package_name = 'push_lookahead'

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
        'Push policies that predict a push before choosing it: a pybullet forward model of '
        'a linear push and the sim_lookahead and quality_lookahead policies, served by '
        'planner_node as plugins.'
    ),
    license='Apache-2.0',
    entry_points={
        # Plugins of push_planner's policy registry (push_planner.registry).
        'push_planner.policies': [
            'sim_lookahead = push_lookahead.policies:sim_lookahead',
            'quality_lookahead = push_lookahead.policies:quality_lookahead',
        ],
    },
)
