from setuptools import find_packages, setup

package_name = 'yumi_motion'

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
        'The YuMi model both the simulated and the real arm execute: kinematics (pybullet'
        ' IK on the generated URDF), the cell layout, grasp requests, push and grasp '
        'motion plans. No rclpy.'
    ),
    license='Apache-2.0',
)
