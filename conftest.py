"""Shared test fixtures: every test that starts ROS nodes gets its own domain and log folder."""
import os
import random

import pytest


@pytest.fixture
def domain_id():
    """A ROS domain of its own (other ROS processes may share the machine)."""
    return random.SystemRandom().randint(1, 101)


@pytest.fixture(autouse=True, scope='session')
def _ros_log_dir(tmp_path_factory):
    os.environ.setdefault('ROS_LOG_DIR', str(tmp_path_factory.mktemp('ros_log')))
