"""Package set-up for trms_analysis (ament_python: colcon and pip share this file)."""
from setuptools import setup

from glob import glob
import os

package_name = 'trms_analysis'
here = os.path.dirname(os.path.abspath(__file__))


def shared(pattern):
    """Files of the repository's config/ folder, relative to this package, if present."""
    return sorted(os.path.relpath(f, here) for f in glob(os.path.join(here, pattern)))


data_files = [
    ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
    ('share/' + package_name, ['package.xml']),
]
for folder in []:
    files = shared(os.path.join('..', '..', folder, '*.yaml'))
    if files:
        data_files.append(('share/' + package_name + '/' + folder, files))

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name],
    data_files=data_files,
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='TRMS stack maintainers',
    maintainer_email='trms-stack@users.noreply.invalid',
    description='MCAP recording, bag replay, metrics, reports and plots for TRMS runs.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder_node = trms_analysis.recorder_node:main',
            'replay_node = trms_analysis.replay_node:main',
            'live_node = trms_analysis.live_node:main',
        ],
    },
)
