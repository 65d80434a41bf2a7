"""Shared test fixtures: every test that starts ROS nodes gets its own domain and log folder."""
import os

import pytest

from trms_bringup.processes import DomainLease


@pytest.fixture
def domain_id():
    """A ROS domain of its own for the test's life: leased, so that no other TRMS run or test
    session on the machine uses it meanwhile."""
    with DomainLease() as lease:
        yield lease.domain_id


@pytest.fixture(autouse=True, scope='session')
def _ros_log_dir(tmp_path_factory):
    os.environ.setdefault('ROS_LOG_DIR', str(tmp_path_factory.mktemp('ros_log')))
