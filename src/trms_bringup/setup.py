"""Package set-up for trms_bringup (ament_python: colcon and pip share this file)."""
from setuptools import setup

from glob import glob
import os

package_name = 'trms_bringup'
here = os.path.dirname(os.path.abspath(__file__))


def shared(pattern):
    """Files of the repository's config/ folder, relative to this package, if present."""
    return sorted(os.path.relpath(f, here) for f in glob(os.path.join(here, pattern)))


data_files = [
    ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
    ('share/' + package_name, ['package.xml']),
    ('share/' + package_name + '/launch', ['launch/trms.launch.py']),
]
for folder in ['config/scenarios']:
    files = shared(os.path.join('..', '..', folder, '*.yaml'))
    if files:
        data_files.append(('share/' + package_name + '/' + folder, files))

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name, package_name + '.verbs'],
    data_files=data_files,
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='TRMS stack maintainers',
    maintainer_email='trms-stack@users.noreply.invalid',
    description='The trms command line, scenario loading, the graph launcher and the ROS '
                'launch file.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'trms = trms_bringup.cli:main',
            'trms_container = trms_bringup.container:main',
        ],
    },
)
