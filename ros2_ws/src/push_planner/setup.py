from glob import glob

from setuptools import find_packages, setup

package_name = 'push_planner'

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
        'The five linear push policies of Danielczuk et al. (CASE 2018), collision-free '
        'push checking, and the planner node serving /plan_push.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'planner_node = push_planner.planner_node:main',
        ],
        # The policy registry (push_planner.registry): name = policy name. Other
        # packages add policies with entries of this group in their own setup.py.
        'push_planner.policies': [
            'quasi_random = push_planner.policies:quasi_random',
            'boundary_shear = push_planner.policies:boundary_shear',
            'free_space = push_planner.policies:free_space',
            'max_clearance = push_planner.policies:max_clearance',
            'cluster_diffusion = push_planner.policies:cluster_diffusion',
            'finger_clearance = push_planner.clearance:finger_clearance',
            # Section V as the paper's text states it (push_planner.paper_policies).
            'quasi_random_paper = push_planner.paper_policies:quasi_random_paper',
            'boundary_shear_paper = push_planner.paper_policies:boundary_shear_paper',
            'free_space_paper = push_planner.paper_policies:free_space_paper',
            'max_clearance_paper = push_planner.paper_policies:max_clearance_paper',
            'cluster_diffusion_paper = push_planner.paper_policies:cluster_diffusion_paper',
        ],
    },
)
