from glob import glob

from setuptools import find_packages, setup

package_name = 'push_cell'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Push policies maintainers',
    maintainer_email='maintainers@push-policies.org',
    description=(
        "The cell cycle: grasp when a grasp is good, push when it pays (the paper's "
        'threshold rule or its two-step value), until the bin is clear.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'cell_cycle_node = push_cell.cell_cycle_node:main',
        ],
    },
)
