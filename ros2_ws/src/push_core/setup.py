from setuptools import find_packages, setup

package_name = 'push_core'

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
        'What every package of the workspace shares: poses and frame transforms, check_* '
        'validators, frozen-dataclass node parameters, the default bin and sensor.'
    ),
    license='Apache-2.0',
)
