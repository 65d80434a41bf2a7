"""Package set-up for trms_engines (ament_python: colcon and pip share this file)."""
from setuptools import setup

package_name = 'trms_engines'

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
    description='The TRMS in process, no ROS: the in-process engine and the batch engine, '
                'from a validated run configuration.',
    license='Apache-2.0',
)
