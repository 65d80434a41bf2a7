"""Project layout: cores free of ROS, packages that colcon builds into the ROS layout."""
import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ('trms_common', 'trms_plant', 'trms_control', 'trms_estimation', 'trms_interface',
            'trms_bridge', 'trms_analysis', 'trms_engines', 'trms_studies', 'trms_bringup')
# The layers, bottom up: a module imports modules of its own layer or below, never above.
# trms_plant holds two: the model (layer 1) and the simulator node (layer 3), which stands on
# the hardware-interface layer as the bridge does.
LAYERS = {'trms_common': 0, 'trms_plant': 1, 'trms_control': 2, 'trms_estimation': 2,
          'trms_analysis': 2, 'trms_interface': 2, 'trms_bridge': 3, 'trms_engines': 4,
          'trms_studies': 5, 'trms_bringup': 6}
MODULE_LAYERS = {'trms_plant.plant_node': 3}
# Modules that talk to ROS by design: nodes and their bases, and the glue around rclpy, each
# named ros_* (the node runtime: entry point, executor, spinner, parameter services, the wait
# for readers, diagnostics, QoS, the messages' writers), the nodes' in-process bus, launchers.
ROS_FACING = ('_node', 'ros_', 'node_bus', 'graph_launch', 'launch', 'container')


def core_modules():
    for pkg in PACKAGES:
        for f in sorted((ROOT / 'src' / pkg / pkg).rglob('*.py')):
            mod = '.'.join(f.relative_to(ROOT / 'src' / pkg).with_suffix('').parts)
            if not any(tag in f.stem for tag in ROS_FACING):
                yield mod


@pytest.mark.parametrize('module', list(core_modules()))
def test_core_imports_without_rclpy_or_messages(module):
    blocked = ['rclpy', 'sensor_msgs', 'std_msgs', 'trajectory_msgs', 'diagnostic_msgs',
               'rosgraph_msgs', 'builtin_interfaces', 'std_srvs', 'rcl_interfaces']
    code = (
        'import sys, importlib\n'
        f'for name in {blocked!r}:\n'
        '    sys.modules[name] = None\n'
        f'importlib.import_module({module!r})\n'
        f'leaked = [m for m in sys.modules if m.split(".")[0] in {blocked!r} '
        'and sys.modules[m] is not None]\n'
        'assert not leaked, leaked\n')
    p = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr.strip().splitlines()[-1:]


def trms_imports(path: Path) -> set:
    """The ``trms_*`` modules that the module at ``path`` imports (absolute imports)."""
    import ast
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            # ``from pkg import module``: the names that are modules of the project
            top = node.module.split('.')[0]
            base = ROOT / 'src' / top / Path(*node.module.split('.'))
            found.update(f'{node.module}.{a.name}' for a in node.names
                         if (base / f'{a.name}.py').exists())
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
    return {m for m in found if m.startswith('trms_')}


def layer(module: str) -> int:
    """The layer of a ``trms_*`` module (:data:`MODULE_LAYERS`, else its package's)."""
    for name, rank in MODULE_LAYERS.items():
        if module == name or module.startswith(name + '.'):
            return rank
    return LAYERS[module.split('.')[0]]


def test_the_packages_import_each_other_in_layers():
    """Every import goes down the layers or stays in one (common -> model -> control,
    estimation, analysis, hardware interface -> simulator node, bridge -> engines -> studies
    -> bringup: nothing below bringup reads its scenario module); no module imports a
    ``*_node`` module of another package (what nodes share lives below them); the bridge
    takes the model only for its device emulator, never the simulator node."""
    for pkg in PACKAGES:
        for f in sorted((ROOT / 'src' / pkg / pkg).rglob('*.py')):
            here = '.'.join(f.relative_to(ROOT / 'src' / pkg).with_suffix('').parts)
            for mod in trms_imports(f):
                other = mod.split('.')[0]
                assert layer(mod) <= layer(here), (here, mod)
                if other != pkg:
                    assert not any(part.endswith('_node') for part in mod.split('.')[1:]), (f, mod)
                if pkg == 'trms_bridge' and other == 'trms_plant':
                    assert f.stem == 'emulator', (here, mod)


def test_the_layers_cover_every_package():
    assert set(LAYERS) == {p.name for p in (ROOT / 'src').iterdir()
                           if (p / 'package.xml').exists()}


def test_there_are_core_modules_to_check():
    mods = list(core_modules())
    assert 'trms_plant.model' in mods and 'trms_interface.safety' in mods


COLCON = shutil.which('colcon', path=str(Path(sys.executable).parent))
needs_colcon = pytest.mark.skipif(COLCON is None, reason='colcon not installed here')


@pytest.fixture(scope='module')
def install(tmp_path_factory):
    """``colcon build`` of every package into a folder of its own: the install base."""
    tmp = tmp_path_factory.mktemp('colcon')
    p = subprocess.run([COLCON, '--log-base', str(tmp / 'log'), 'build', '--base-paths',
                        str(ROOT / 'src'), '--build-base', str(tmp / 'build'),
                        '--install-base', str(tmp / 'install')],
                       capture_output=True, text=True, timeout=300, cwd=tmp)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    return tmp / 'install'


def installed_env(inst: Path, home: Path) -> dict:
    """What ``source install/setup.bash`` sets for these packages (the packages' site folders,
    AMENT_PREFIX_PATH), with the interpreter's own libraries but not the source tree."""
    sites = [str(next((inst / pkg / 'lib').glob('python3*/site-packages'))) for pkg in PACKAGES]
    return {'PYTHONPATH': os.pathsep.join(sites + [p for p in sys.path if 'site-packages' in p
                                                   and 'trms' not in p]),
            'AMENT_PREFIX_PATH': os.pathsep.join(str(inst / pkg) for pkg in PACKAGES),
            'PATH': '/usr/bin:/bin', 'HOME': str(home), 'ROS_LOG_DIR': str(home / 'ros')}


@needs_colcon
def test_colcon_build_produces_the_ros_layout(install, tmp_path):
    inst = install
    for pkg in PACKAGES:
        index = inst / pkg / 'share' / 'ament_index' / 'resource_index' / 'packages'
        assert (index / pkg).exists()
        assert (inst / pkg / 'share' / pkg / 'package.xml').exists()
    exe = inst / 'trms_plant' / 'lib' / 'trms_plant' / 'plant_node'
    assert exe.exists() and exe.stat().st_mode & 0o111
    if shutil.which('cc') or shutil.which('gcc'):   # the compiled kernels, built by colcon
        for pkg in ('trms_plant', 'trms_control'):
            site = next((inst / pkg / 'lib').glob('python3*/site-packages'))
            assert list((site / pkg).glob('_kernels*.so')), pkg
    share = inst / 'trms_plant' / 'share' / 'trms_plant'
    assert (share / 'config' / 'plant' / 'seed.yaml').exists()
    assert (inst / 'trms_bringup' / 'share' / 'trms_bringup' / 'launch'
            / 'trms.launch.py').exists()
    for pkg, exe in (('trms_control', 'controller_node'), ('trms_control', 'reference_node'),
                     ('trms_estimation', 'estimator_node')):
        assert (inst / pkg / 'lib' / pkg / exe).exists()
    # Away from the source tree, with what `source install/setup.bash` sets (the packages'
    # site folders and AMENT_PREFIX_PATH), each package finds its own installed files.
    env = installed_env(inst, tmp_path)
    code = (
        'import trms_plant.params as p, trms_control.params as c, trms_estimation.estimator as e\n'
        'from trms_bringup.scenario import load_scenario\n'
        'from trms_bringup.processes import dds_profile\n'
        'print(p.load_parameter_set("feedback_33_949").Mg)\n'
        'print(load_scenario("case43_step").path)\n'
        'print(c.gain_files()[0])\n'
        'print(p.config_dir("trms_estimation") / "estimation.yaml"); e.load_estimation_yaml()\n'
        'print(dds_profile())\n')
    q = subprocess.run([sys.executable, '-S', '-c', code], capture_output=True, text=True,
                       env=env, cwd=tmp_path, timeout=60)
    assert q.returncode == 0, q.stderr
    mg, scenario, gains, estimation, profile = q.stdout.split()
    assert float(mg) == 0.32
    share = lambda pkg: str(inst / pkg / 'share' / pkg / 'config')    # noqa: E731
    assert scenario.startswith(share('trms_bringup'))
    assert gains.startswith(share('trms_control'))
    assert estimation.startswith(share('trms_estimation'))
    assert profile.startswith(share('trms_plant')) and Path(profile).is_file()


@needs_colcon
@pytest.mark.graph
def test_installed_nodes_start_with_their_installed_defaults_and_stop_on_sigint(
        install, tmp_path, domain_id):
    """Each node's console script from ``install/``, away from the source tree, with its
    installed defaults (the recorder and the container told only what they must be told):
    it reaches its first log line, and SIGINT ends it with exit code 0."""
    import signal
    import time
    env = dict(installed_env(install, tmp_path), ROS_DOMAIN_ID=str(domain_id))
    lib = lambda pkg, exe: str(install / pkg / 'lib' / pkg / exe)    # noqa: E731
    runs = {
        'plant_node': [lib('trms_plant', 'plant_node')],
        'bridge_node': [lib('trms_bridge', 'bridge_node'), '--ros-args', '-p',
                        f'port:={tmp_path / "no_port"}'],
        'reference_node': [lib('trms_control', 'reference_node')],
        'controller_node': [lib('trms_control', 'controller_node')],
        'estimator_node': [lib('trms_estimation', 'estimator_node')],
        'recorder_node': [lib('trms_analysis', 'recorder_node'), '--ros-args', '-p',
                          f'bag:={tmp_path / "bag"}'],
        'trms_container': [lib('trms_bringup', 'trms_container'), 'plant', 'controller'],
    }
    logs = {name: tmp_path / f'{name}.log' for name in runs}
    procs = {}
    try:
        for name, cmd in runs.items():
            with logs[name].open('w') as out:
                procs[name] = subprocess.Popen(cmd, env=env, cwd=tmp_path, stdout=out,
                                               stderr=subprocess.STDOUT,
                                               stdin=subprocess.DEVNULL, start_new_session=True)
        # A node's first log line says it runs: "[INFO] [...] [trms.<node>]: ..."
        deadline = time.monotonic() + 30.0
        waiting = set(runs)
        while waiting and time.monotonic() < deadline:
            for name in list(waiting):
                assert procs[name].poll() is None, (name, logs[name].read_text()[-500:])
                if '[INFO]' in logs[name].read_text():
                    waiting.discard(name)
            time.sleep(0.1)
        assert not waiting, {n: logs[n].read_text()[-300:] for n in waiting}
        for p in procs.values():
            p.send_signal(signal.SIGINT)
        codes = {}
        for name, p in procs.items():
            try:
                codes[name] = p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.send_signal(signal.SIGUSR1)       # its threads' stacks, into its log
                time.sleep(1.0)
                pytest.fail(f'{name} still running 10 s after SIGINT:\n'
                            f'{logs[name].read_text()[-3000:]}')
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
    assert codes == {name: 0 for name in runs}, codes
    assert 'trms.recorder' in logs['recorder_node'].read_text()
    import yaml
    meta = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    assert meta['rosbag2_bagfile_information']['custom_data']['trms_finalized'] == 'true'


def test_readme_opens_with_the_two_commands():
    text = (ROOT / 'README.md').read_text()
    lang, *commands = text.split('```')[1].strip().splitlines()
    assert lang == 'bash'
    assert commands == ['./trms run', './run-tests']
    ci = (ROOT / '.ci' / 'run').read_text()
    assert './run-tests' in ci


def test_every_shipped_scenario_loads_and_closed_loop_ones_run():
    from trms_bringup.scenario import run_scenario
    from trms_bringup.scenario import load_scenario
    names = sorted(p.stem for p in (ROOT / 'config' / 'scenarios').glob('*.yaml'))
    assert 'case41_step_disturbance' in names and 'plant_open_loop' in names
    for name in names:
        scn = load_scenario(name)
        if scn.closed_loop:
            r = run_scenario(scn, steps=500)
            assert np.all(np.isfinite(r.truth)) and np.max(np.abs(r.applied)) <= 2.5


MAX_FILE_LINES = 450            # a hand-written source file
MAX_FUNCTION_LINES = 80


def test_no_source_file_over_450_lines_and_no_function_over_80():
    """Modules of one concern: every hand-written file of the packages (Python and C; the
    headers the model's code generator writes aside) within 450 lines, every Python function
    within 80."""
    from trms_plant.codegen import GENERATED
    generated = {Path(header).resolve() for header, _ in GENERATED}
    files = [f for pkg in PACKAGES for ext in ('py', 'c', 'h')
             for f in sorted((ROOT / 'src' / pkg).rglob(f'*.{ext}'))
             if f.resolve() not in generated and '.egg-info' not in str(f)]
    assert len(files) > 100
    over = [(str(f.relative_to(ROOT)), n) for f in files
            if (n := len(f.read_text().splitlines())) > MAX_FILE_LINES]
    assert over == []
    long = []
    for f in (f for f in files if f.suffix == '.py'):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long.append((str(f.relative_to(ROOT)), node.name, n))
    assert long == []
