"""Start, watch and stop node processes (no rclpy here).

Each node runs as ``python -m <module> --ros-args --params-file <file>``, the same arguments
``ros2 run`` passes. Stopping sends SIGINT (the Jazzy ``main()`` pattern shuts down cleanly on it),
then SIGTERM, then SIGKILL, so that no process is ever left behind; and each process started
here ends by itself when this one dies, however it dies (``trms_common.lifetime``).
"""
from __future__ import annotations

import fcntl
import os
import random
import signal
import tempfile
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from trms_common.lifetime import PARENT_PID_VAR
from trms_common.config import config_dir

DOMAIN_RANGE = range(1, 102)      # the domain IDs safe on Linux
DDS_PROFILE_VAR = 'FASTRTPS_DEFAULT_PROFILES_FILE'
# A graph is found on this machine only, unless the environment says otherwise: no process
# elsewhere on the lab network discovers it (and may not command the rig). --peer ADDR opens
# it to that one host (ROS_STATIC_PEERS); docs/hardware.md, "Who can reach the rig".
DISCOVERY_VAR, DISCOVERY_DEFAULT = 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST'


def dds_profile() -> Path:
    """The project's Fast DDS profile, ``config/fastdds.xml`` (its comment says why)."""
    return config_dir('trms_plant') / 'fastdds.xml'


def use_dds_profile(env) -> None:
    """Point ``env`` (a dict or ``os.environ``) at the project's Fast DDS profile, unless it
    names a profile already."""
    profile = dds_profile()
    if profile.is_file():
        env.setdefault(DDS_PROFILE_VAR, str(profile))


class DomainLease:
    """An exclusive claim on a ROS domain ID among this machine's TRMS runs and tests.

    Each ID has a lock file under the temp folder, held with ``flock`` for the lease's life, so
    two runs started at once (two test sessions, a test and a ``trms run``) never share a domain
    and hear each other. IDs are tried in random order; the lock goes with the process.
    """

    def __init__(self, domain_id: int | None = None):
        folder = Path(tempfile.gettempdir()) / 'trms-ros-domains'
        folder.mkdir(exist_ok=True)
        ids = [domain_id] if domain_id is not None else random.sample(list(DOMAIN_RANGE),
                                                                      len(DOMAIN_RANGE))
        self.fh = None
        for i in ids:
            fh = open(folder / f'{i}.lock', 'w')
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.close()
                continue
            self.domain_id, self.fh = i, fh
            return
        raise RuntimeError('no free ROS domain ID (all 101 leased by other TRMS runs)')

    def release(self) -> None:
        """Give the domain back (its lock file closed)."""
        if self.fh is not None:
            self.fh.close()
            self.fh = None

    def __enter__(self) -> 'DomainLease':
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def write_params(path: Path, node_fqn: str, params: dict) -> Path:
    """Write a ``--params-file`` YAML: ``{node_fqn: {ros__parameters: params}}``."""
    return write_params_file(path, {node_fqn: {'ros__parameters': params}})


def write_params_file(path: Path, sections: dict) -> Path:
    """Write a ``--params-file`` YAML of several nodes: ``{fqn: {ros__parameters: ...}}``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open('w', encoding='utf-8') as fh:
        yaml.safe_dump(sections, fh, sort_keys=False)
    return path


def ros_env(domain_id: int | None = None, log_dir: str | os.PathLike | None = None,
            base: dict | None = None) -> dict:
    """Environment for node processes: own domain, own log folder, Fast DDS with the project's
    profile, discovery on this machine only (unless the environment chose a range)."""
    env = dict(os.environ if base is None else base)
    use_dds_profile(env)
    env.setdefault(DISCOVERY_VAR, DISCOVERY_DEFAULT)
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    if log_dir is not None:
        env['ROS_LOG_DIR'] = str(log_dir)
    elif 'ROS_LOG_DIR' not in env and 'HOME' not in env:
        env['ROS_LOG_DIR'] = str(Path.cwd() / '.ros' / 'log')
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    env['PYTHONUNBUFFERED'] = '1'
    return env


@dataclass
class NodeProcess:
    """One node in its own process, with its output captured to a log file."""

    name: str
    module: str
    params_file: Path | None
    log_path: Path
    env: dict
    extra_args: list = field(default_factory=list)
    proc: subprocess.Popen | None = None

    def start(self) -> 'NodeProcess':
        """Start the process in a session of its own, its output into its log, told to end with
        this process; itself."""
        cmd = [sys.executable, '-m', self.module] + list(self.extra_args)
        if self.params_file is not None:
            cmd += ['--ros-args', '--params-file', str(self.params_file)]
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self._log = self.log_path.open('wb')
        # The node asks the kernel for SIGTERM when this process dies (its die_with_parent);
        # the kernel sends it when the thread that started it ends, so start nodes from a
        # thread that lives as long as the run (the main thread, here).
        env = dict(self.env, **{PARENT_PID_VAR: str(os.getpid())})
        self.proc = subprocess.Popen(cmd, env=env, stdout=self._log,
                                     stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     start_new_session=True)
        return self

    @property
    def pid(self) -> int:
        """The process's id."""
        return self.proc.pid

    def poll(self) -> int | None:
        """Its exit code, None while it runs (or before it started)."""
        return self.proc.poll() if self.proc is not None else None

    def wait(self, timeout: float) -> int | None:
        """Its exit code within ``timeout`` seconds, None if it still runs."""
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def handles_stop(self) -> bool:
        """True once the process has its own SIGTERM handler (``StopRequest``): from then on
        a stop takes the node's orderly path. Before that (the interpreter still importing),
        a signal would end it with the signal's default action."""
        return catches_signal(self.pid, signal.SIGTERM)

    def stop(self, grace: float = 5.0) -> int:
        """SIGINT, then SIGTERM, then SIGKILL; returns the exit code. A process still starting
        up is given up to ``grace`` seconds to take over its signals first."""
        if self.proc is None:
            return 0
        end = time.monotonic() + grace
        while self.proc.poll() is None and not self.handles_stop() and time.monotonic() < end:
            time.sleep(0.02)
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            if self.proc.poll() is not None:
                break
            try:
                if sig == signal.SIGKILL and catches_signal(self.proc.pid, signal.SIGUSR1):
                    os.kill(self.proc.pid, signal.SIGUSR1)  # its stacks into its log, first
                    time.sleep(0.3)
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(timeout=wait)
            except subprocess.TimeoutExpired:
                continue
        code = self.proc.wait()
        self._log.close()
        return code

    def last_error(self) -> str:
        """The last line that looks like an error in the node's output, or its last line."""
        try:
            text = self.log_path.read_text(errors='replace').strip().splitlines()
        except OSError:
            return ''
        for line in reversed(text):
            if 'error' in line.lower():
                return line.strip()
        return text[-1].strip() if text else ''


def catches_signal(pid: int, sig: int) -> bool:
    """Whether process ``pid`` has a handler installed for ``sig`` (Linux: ``SigCgt`` in
    ``/proc/<pid>/status``); False when that cannot be read."""
    try:
        with open(f'/proc/{pid}/status') as fh:
            for line in fh:
                if line.startswith('SigCgt:'):
                    return bool(int(line.split()[1], 16) >> (int(sig) - 1) & 1)
    except (OSError, ValueError):
        pass
    return False


def stop_all(procs, grace: float = 5.0) -> dict:
    """Stop every process (in reverse start order); returns name -> exit code."""
    codes = {}
    for p in reversed(list(procs)):
        codes[p.name] = p.stop(grace)
    return codes
