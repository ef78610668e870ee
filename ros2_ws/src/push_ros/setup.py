from setuptools import find_packages, setup

package_name = 'push_ros'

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
        'The rclpy side every node shares: stamps and diagnostics messages, the steady '
        'multi-threaded executor (rclpy#1452), one node runner, the scene service shell.'
    ),
    license='Apache-2.0',
)
