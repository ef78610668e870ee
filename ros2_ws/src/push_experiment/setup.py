from setuptools import find_packages, setup

package_name = 'push_experiment'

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
        'The simulation study of Danielczuk et al. (CASE 2018), reproduced and extended: '
        'Algorithm 1 heaps, rollouts of every policy, statistics, figures, closed-loop '
        'clearing and policy comparisons.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'push_experiment = push_experiment.cli:main',
        ],
    },
)
