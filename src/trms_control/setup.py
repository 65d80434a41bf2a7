"""Package set-up for trms_control (ament_python: colcon and pip share this file)."""
from setuptools import Extension, setup

from glob import glob
import os

package_name = 'trms_control'
here = os.path.dirname(os.path.abspath(__file__))


def shared(pattern):
    """Files of the repository's config/ folder, relative to this package, if present."""
    return sorted(os.path.relpath(f, here) for f in glob(os.path.join(here, pattern)))


data_files = [
    ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
    ('share/' + package_name, ['package.xml']),
]
for folder in ['config/controllers', 'config/controllers/tuned']:
    files = shared(os.path.join('..', '..', folder, '*.yaml'))
    if files:
        data_files.append(('share/' + package_name + '/' + folder, files))

# The controller's period compiled (trms_control/_kernels.c): optional, the laws run in Python
# when it cannot be built. IEEE arithmetic as CPython's: no fused multiply-adds, no fast-math,
# the C library's exp, pow and sqrt called as Python's are (never replaced by a builtin).
kernels = Extension(
    'trms_control._kernels', sources=['trms_control/_kernels.c'], optional=True,
    depends=['trms_control/_pyfloat.h'],
    extra_compile_args=['-O2', '-ffp-contract=off', '-fno-fast-math', '-fno-builtin-exp',
                        '-fno-builtin-pow', '-fno-builtin-sqrt'])

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name],
    ext_modules=[kernels],
    data_files=data_files,
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='TRMS stack maintainers',
    maintainer_email='trms-stack@users.noreply.invalid',
    description=(
        'Reference generators and sliding-mode control laws (SMC, ISMC, TSMC) for the TRMS.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'reference_node = trms_control.reference_node:main',
            'controller_node = trms_control.controller_node:main',
        ],
    },
)
