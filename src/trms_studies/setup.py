"""Package set-up for trms_studies (ament_python: colcon and pip share this file)."""
from setuptools import setup

from glob import glob
import os

package_name = 'trms_studies'
here = os.path.dirname(os.path.abspath(__file__))


def shared(pattern):
    """Files of the repository's config/ folder, relative to this package, if present."""
    return sorted(os.path.relpath(f, here) for f in glob(os.path.join(here, pattern)))


data_files = [
    ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
    ('share/' + package_name, ['package.xml']),
]
paper = shared(os.path.join('..', '..', 'config', 'paper', '*.yaml'))
if paper:
    data_files.append(('share/' + package_name + '/config/paper', paper))
data_files.append(('share/' + package_name + '/config',
                   shared(os.path.join('..', '..', 'config', 'tuning.yaml'))
                   + shared(os.path.join('..', '..', 'config', 'identification.yaml'))))

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name],
    data_files=data_files,
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='TRMS stack maintainers',
    maintainer_email='trms-stack@users.noreply.invalid',
    description='The studies of the TRMS on the engines: Monte Carlo, gain tuning, the '
                'reproduction of the paper and the identification of a rig.',
    license='Apache-2.0',
)
