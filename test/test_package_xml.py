"""Each package.xml declares what its code imports, and nothing else (so that ``rosdep install
--from-paths src`` leaves no import error on a ROS install); every pip-only rosdep key the
packages use is defined in rosdep/trms.yaml and pinned in requirements.txt."""
import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = sorted(p.parent.name for p in (ROOT / 'src').glob('*/package.xml'))

# A Python module that is not a ROS package, and its rosdep key. The keys ending in -pip are the
# project's own (rosdep/trms.yaml); the others are rosdistro's.
PYTHON_KEYS = {
    'numpy': 'python3-numpy',
    'yaml': 'python3-yaml',
    'scipy': 'python3-scipy',
    'serial': 'python3-serial',
    'matplotlib': 'python3-matplotlib',
    'argcomplete': 'python3-argcomplete',
    'pytest': 'python3-pytest',
    'mcap': 'python3-mcap-pip',
    'rosbags': 'python3-rosbags-pip',
    'distributed': 'python3-distributed-pip',
    'zstandard': 'python3-zstandard-pip',
    'lz4': 'python3-lz4-pip',
    'hypothesis': 'python3-hypothesis-pip',
    'sympy': 'python3-sympy-pip',
    # apt's python3-websockets (10.4 on Ubuntu 24.04) predates the threaded server
    'websockets': 'python3-websockets-pip',
}
# ROS packages imported under their own name besides the interface packages (*_msgs, *_srvs,
# *_interfaces) and this workspace's packages.
ROS_PYTHON = {'rclpy', 'launch', 'launch_ros', 'ament_index_python'}
# Imported only by setup.py, which colcon and pip run with their own setuptools.
BUILD_ONLY = {'setuptools'}


def imports_of(files) -> set:
    names = set()
    for f in files:
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            if isinstance(node, ast.Import):
                names.update(a.name.split('.')[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names.add(node.module.split('.')[0])
    return names - set(sys.stdlib_module_names)


def key_of(module: str) -> str:
    if module in PACKAGES or module in ROS_PYTHON or re.search(r'_(msgs|srvs|interfaces)$',
                                                               module):
        return module
    if module not in PYTHON_KEYS:
        raise AssertionError(f'{module}: no rosdep key known; add it to PYTHON_KEYS (and, if '
                             'it comes from PyPI, to rosdep/trms.yaml)')
    return PYTHON_KEYS[module]


def code_files(pkg: str) -> tuple:
    """(the package's installed code: its modules and launch files; its tests)."""
    base = ROOT / 'src' / pkg
    code = sorted((base / pkg).rglob('*.py')) + sorted((base / 'launch').glob('*.py'))
    tests = sorted((base / 'test').rglob('*.py'))
    return code, tests


def declared(pkg: str) -> tuple:
    """(exec dependencies, test dependencies) of ``pkg``'s package.xml."""
    root = ET.parse(ROOT / 'src' / pkg / 'package.xml').getroot()
    run = {e.text.strip() for tag in ('depend', 'exec_depend') for e in root.iter(tag)}
    test = {e.text.strip() for e in root.iter('test_depend')}
    return run, test


@pytest.mark.parametrize('pkg', PACKAGES)
def test_package_xml_declares_what_the_package_imports_and_nothing_else(pkg):
    code, tests = code_files(pkg)
    need_run = {key_of(m) for m in imports_of(code) - BUILD_ONLY} - {pkg}
    local = {t.stem for t in tests}             # the tests' own helpers, beside them
    need_test = {key_of(m) for m in imports_of(tests) - local} - need_run - {pkg}
    run, test = declared(pkg)
    assert sorted(need_run - run) == [], f'{pkg}: imported, not declared as exec_depend'
    assert sorted(run - need_run) == [], f'{pkg}: declared as exec_depend, never imported'
    assert sorted(need_test - test - run) == [], f'{pkg}: its tests import, not declared'
    assert sorted(test - need_test) == [], f'{pkg}: declared as test_depend, never imported ' \
        'by its tests (or already an exec_depend)'


def requirement_names() -> set:
    names = set()
    for line in (ROOT / 'requirements.txt').read_text().splitlines():
        line = line.split('#')[0].strip()
        if line:
            names.add(re.split(r'[\[<>=!~ ]', line)[0].lower())
    return names


def test_every_pip_key_is_defined_by_the_project_and_pinned():
    rosdep = yaml.safe_load((ROOT / 'rosdep' / 'trms.yaml').read_text())
    used = {k for k in PYTHON_KEYS.values() if k.endswith('-pip')}
    assert sorted(used - set(rosdep)) == [], 'keys missing from rosdep/trms.yaml'
    assert sorted(set(rosdep) - used) == [], 'rosdep/trms.yaml defines keys nothing uses'
    pinned = requirement_names()
    for key, rules in rosdep.items():
        for os_name in ('debian', 'ubuntu'):
            for package in rules[os_name]['pip']['packages']:
                assert package.lower() in pinned, f'{key}: {package} is not in requirements.txt'


def test_every_requirement_is_used():
    """A pin nothing imports or runs is dead weight on a fresh machine."""
    modules = set()
    for pkg in PACKAGES:
        code, tests = code_files(pkg)
        modules |= imports_of(code + tests)
    modules |= imports_of(sorted((ROOT / 'test').glob('*.py')) + sorted(
        (ROOT / 'bench').glob('*.py')) + sorted((ROOT / 'tools').glob('*.py')))
    # distribution -> what uses it when it is not imported under its own name
    used_otherwise = {'ros-jazzy-rclpy': 'rclpy', 'ros-jazzy-common-interfaces': 'sensor_msgs',
                      'pyyaml': 'yaml', 'pyserial': 'serial', 'foxglove-sdk': 'foxglove',
                      'flake8': '.ci/run', 'colcon-common-extensions': 'test_layout',
                      'setuptools': 'test_layout'}   # colcon builds with the venv's
    for name in sorted(requirement_names()):
        how = used_otherwise.get(name, name)
        if how == '.ci/run':
            assert 'flake8' in (ROOT / '.ci' / 'run').read_text()
        elif how == 'test_layout':
            assert 'colcon build' in (ROOT / 'test' / 'test_layout.py').read_text()
        else:
            assert how.replace('-', '_') in modules, f'requirements.txt pins {name}; ' \
                'nothing imports it'
