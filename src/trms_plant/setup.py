"""Package set-up for trms_plant (ament_python: colcon and pip share this file)."""
from setuptools import Extension, setup

from glob import glob
import os

package_name = 'trms_plant'
here = os.path.dirname(os.path.abspath(__file__))


def shared(pattern):
    """Files of the repository's config/ folder, relative to this package, if present."""
    return sorted(os.path.relpath(f, here) for f in glob(os.path.join(here, pattern)))


data_files = [
    ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
    ('share/' + package_name, ['package.xml']),
]
# The plant parameter sets, the documented parameters file (config/plant.yaml) and the graph's
# Fast DDS profile (config/fastdds.xml).
for folder, pattern in [('config/plant', '*.yaml'), ('config', 'plant.yaml'), ('config', '*.xml')]:
    files = shared(os.path.join('..', '..', folder, pattern))
    if files:
        data_files.append(('share/' + package_name + '/' + folder, files))

# The model's kernels compiled (trms_plant/_kernels.c: one run's RK4 step and the outputs'
# derivatives the laws and the observer invert, their terms generated from dynamics.py into
# _dynamics.h): optional, both run in Python when they cannot be
# built. IEEE arithmetic as CPython's: no fused multiply-adds, no fast-math, the C library's sin,
# cos and tanh called as math's are (never replaced by sincos or a builtin).
kernels = Extension(
    'trms_plant._kernels', sources=['trms_plant/_kernels.c'], optional=True,
    depends=['trms_plant/_dynamics.h'],     # generated from dynamics.py (trms_plant.codegen)
    extra_compile_args=['-O2', '-ffp-contract=off', '-fno-fast-math', '-fno-builtin-sin',
                        '-fno-builtin-cos', '-fno-builtin-tanh'])

# A batch of runs over vector lanes (trms_plant/_batch.c with the generated _lanes.h), for
# identification: IEEE arithmetic without fused multiply-adds as above, but sin, cos and tanh the
# C library's vector forms (libmvec), which may differ from the scalar ones in the last bits.
batch = Extension(
    'trms_plant._batch', sources=['trms_plant/_batch.c'], optional=True,
    depends=['trms_plant/_lanes.h'],        # generated from dynamics.py (trms_plant.codegen)
    extra_compile_args=['-O3', '-ffp-contract=off', '-fno-fast-math', '-fno-math-errno'],
    libraries=['mvec', 'm'])

setup(
    name=package_name,
    version='0.1.0',
    packages=[package_name],
    ext_modules=[kernels, batch],
    data_files=data_files,
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='TRMS stack maintainers',
    maintainer_email='trms-stack@users.noreply.invalid',
    description=(
        'TRMS plant model (corrected seed model), safety supervisor and plant simulator node.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'plant_node = trms_plant.plant_node:main'
        ],
    },
)
