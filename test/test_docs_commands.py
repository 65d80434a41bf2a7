"""Every ``bash`` block of README.md and docs/*.md runs as written (``test/docs_blocks.py`` says
how a block is marked otherwise).

Each document's blocks run in order, in a temporary folder that looks like the repository (its
top-level entries linked, ``runs/`` empty), on a ROS domain of their own, as a new user would
type them: bash, ``set -e``, the environment without the test session's Fast DDS profile. A
later block may use what an earlier one of the same document wrote (a bag). Every process a
block starts is stopped with it.
"""
import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from trms_bringup.processes import DDS_PROFILE_VAR, DomainLease, catches_signal

pytestmark = pytest.mark.graph


def _load_block_parser():
    spec = importlib.util.spec_from_file_location('docs_blocks',
                                                  Path(__file__).with_name('docs_blocks.py'))
    mod = importlib.util.module_from_spec(spec)
    sys.modules['docs_blocks'] = mod
    spec.loader.exec_module(mod)
    return mod


_parser = _load_block_parser()
ROOT, blocks = _parser.ROOT, _parser.blocks

BLOCK_TIMEOUT_S = 600
LONG_RUN_S = 6.0
LINKED = ('README.md', 'config', 'bench', 'docs', 'firmware', 'src', 'test', 'tools', 'trms',
          'run-tests', '.venv', 'requirements.txt', 'constraints.txt', 'pytest.ini', 'conftest.py',
          '.flake8')


def workdir(tmp: Path) -> Path:
    """The folder the blocks run in; its ``.venv`` is the suite's own environment (the lowest
    supported stack's, under ``TRMS_STACK=lowest``), so a block's ``.venv/bin/python`` is it."""
    tmp.mkdir()
    venv = Path(os.environ.get('TRMS_VENV', ROOT / '.venv'))
    for name in LINKED:
        target = venv if name == '.venv' else ROOT / name
        if target.exists():
            (tmp / name).symlink_to(target)
    return tmp


def block_env(tmp: Path, domain_id: int) -> dict:
    env = dict(os.environ)
    for var in (DDS_PROFILE_VAR, 'TRMS_PARENT_PID', 'PYTEST_CURRENT_TEST'):
        env.pop(var, None)
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_LOG_DIR=str(tmp / '.ros' / 'log'))
    return env


def kill_group(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()


def run_block(b, cwd: Path, env: dict, log: Path) -> None:
    with log.open('wb') as out:
        proc = subprocess.Popen(['bash', '-e', '-o', 'pipefail', '-c', b.script()], cwd=cwd,
                                env=env, stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True)
        try:
            code = proc.wait(BLOCK_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            code = 'timeout'
        finally:
            kill_group(proc)            # whatever the block left running
    text = log.read_text(errors='replace')
    assert code == 0, f'{b.id} exited {code}:\n{b.script()}\n--- output ---\n{text[-4000:]}'
    assert 'Traceback' not in text, f'{b.id}:\n{text[-4000:]}'


def run_long_block(b, cwd: Path, env: dict, log_dir: Path) -> None:
    """Start every line, let them run, check they are up, stop them: exit 0 each."""
    procs = []
    try:
        for i, cmd in enumerate(b.commands()):
            out = (log_dir / f'{b.line}-{i}.log').open('wb')
            procs.append((cmd, out, subprocess.Popen(
                ['bash', '-c', f'exec {cmd}'], cwd=cwd, env=env, stdout=out,
                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True)))
            time.sleep(0.5)
        time.sleep(LONG_RUN_S)
        for cmd, out, p in procs:
            code = p.poll()
            text = Path(out.name).read_text(errors='replace')
            assert code in (None, 0), f'{b.id}: `{cmd}` exited {code}:\n{text[-3000:]}'
        for cmd, out, p in reversed(procs):
            if p.poll() is None:
                end = time.monotonic() + 10
                while not catches_signal(p.pid, signal.SIGTERM) and time.monotonic() < end:
                    time.sleep(0.05)
                p.send_signal(signal.SIGTERM)
            try:
                code = p.wait(10)
            except subprocess.TimeoutExpired:
                code = 'no exit within 10 s of SIGTERM'
            text = Path(out.name).read_text(errors='replace')
            assert code == 0, f'{b.id}: `{cmd}` stopped with {code}:\n{text[-3000:]}'
            assert 'Traceback' not in text, f'{b.id}: `{cmd}`:\n{text[-3000:]}'
    finally:
        for _, out, p in procs:
            kill_group(p)
            out.close()


# What a document's blocks must have produced beyond exiting 0.
def check_graph_by_hand(cwd: Path) -> None:
    for run in ('by-hand', 'by-hand-rt', 'by-hand-container'):
        m = json.loads((cwd / 'runs' / run / 'metrics.json').read_text())
        assert m['bag']['samples'] == 6000 and m['bag']['finalized'], (run, m['bag'])
        if run == 'by-hand-rt':
            continue            # realtime: how well it tracks depends on the machine's load
        pitch = m['pitch']
        # the lockstep graphs by hand track the 0.2 rad pitch step: settled (2 % band)
        # within 5 s of the 6 s run, overshoot below 5 %
        assert pitch['settling_time'] < 5.0, (run, pitch)
        assert pitch['overshoot_pct'] < 5.0, (run, pitch)


CHECKS = {'docs/running.md': check_graph_by_hand}


RUNNABLE = sorted({b.doc for b in blocks() if b.mode != 'skip'})


@pytest.mark.parametrize('doc', RUNNABLE)
def test_the_documents_commands_run_as_written(doc, tmp_path):
    runnable = [b for b in blocks([ROOT / doc]) if b.mode != 'skip']
    cwd = workdir(tmp_path / 'repo')
    (tmp_path / 'logs').mkdir()
    for b in runnable:
        with DomainLease() as lease:
            env = block_env(tmp_path, lease.domain_id)
            if b.mode == 'long-running':
                run_long_block(b, cwd, env, tmp_path / 'logs')
            else:
                run_block(b, cwd, env, tmp_path / 'logs' / f'{b.line}.log')
    if doc in CHECKS:
        CHECKS[doc](cwd)


def test_every_skipped_block_says_why_and_the_list_is_short(capsys):
    skipped = [b for b in blocks() if b.mode == 'skip']
    with capsys.disabled():
        print(f'\nbash blocks not run here ({len(skipped)}):')
        for b in skipped:
            print(f'  {b.id}: {b.reason}')
    assert all(b.reason for b in skipped)
    assert len(skipped) <= len(blocks()) // 2
