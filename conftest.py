"""Shared test fixtures: every test that starts ROS nodes gets its own domain and log folder."""
import os
import signal
import sys
import time
from pathlib import Path

import pytest

from trms_bringup.processes import DomainLease

# test/'s helpers (hosts.py: two network namespaces) import by name; the importlib import mode
# puts no test folder on the path itself
sys.path.insert(0, str(Path(__file__).resolve().parent / 'test'))


@pytest.fixture
def domain_id():
    """A ROS domain of its own for the test's life: leased, so that no other TRMS run or test
    session on the machine uses it meanwhile."""
    with DomainLease() as lease:
        yield lease.domain_id


@pytest.fixture(autouse=True, scope='session')
def _ros_log_dir(tmp_path_factory):
    os.environ.setdefault('ROS_LOG_DIR', str(tmp_path_factory.mktemp('ros_log')))


def _live_processes(marker: str) -> list:
    """PIDs of live processes whose command line holds ``marker``."""
    out = []
    for pid in os.listdir('/proc'):
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            with open(f'/proc/{pid}/cmdline', 'rb') as fh:
                cmd = fh.read().replace(b'\0', b' ').decode(errors='replace')
            with open(f'/proc/{pid}/stat') as fh:
                state = fh.read().rsplit(')', 1)[1].split()[0]
        except OSError:
            continue
        if marker in cmd and state != 'Z':
            out.append((int(pid), cmd[:160]))
    return out


def _left_behind(marker: str, within: float = 3.0) -> list:
    """The processes holding ``marker`` still alive ``within`` seconds from now; they are
    killed before this returns, so that a failing test leaves nothing either."""
    deadline = time.monotonic() + within
    while _live_processes(marker) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = _live_processes(marker)
    for pid, _ in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return left


@pytest.fixture
def run_processes():
    """``f(marker)``: the live processes (pid, command line) whose command line holds
    ``marker``, for tests that check a run left nothing behind."""
    return _live_processes


@pytest.fixture
def left_behind():
    """``f(marker, within=3.0)``: what of a run is still alive after ``within`` seconds
    (killed, and returned for the test to assert on)."""
    return _left_behind
