from glob import glob

from setuptools import find_packages, setup

package_name = 'grasp_quality'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['jaw_rerank.json']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    tests_require=['pytest'],
    zip_safe=True,
    maintainer='Push policies maintainers',
    maintainer_email='maintainers@push-policies.org',
    description=(
        'Robust analytic parallel-jaw (Dex-Net 2.0 style) and suction (Dex-Net 3.0 style) '
        'grasp quality, the push metrics, and the grasp quality node.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'grasp_quality_node = grasp_quality.grasp_quality_node:main',
        ],
    },
)
