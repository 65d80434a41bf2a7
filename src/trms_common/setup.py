"""Package set-up for trms_common (ament_python: colcon and pip share this file)."""
from setuptools import setup

package_name = 'trms_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='TRMS stack maintainers',
    maintainer_email='trms-stack@users.noreply.invalid',
    description='What every TRMS node shares: configuration, QoS, node runtime, layouts.',
    license='Apache-2.0',
)
