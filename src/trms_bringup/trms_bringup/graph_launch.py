"""Start the plant node as its own process and drive it from this process.

This is the graph run of open-loop plant scenarios, and the harness the graph tests use. The
plant runs exactly as ``ros2 run trms_plant plant_node --ros-args --params-file ...`` would; the
command source is a :class:`~trms_bringup.driver_node.LockstepDriver` in this process.
"""
from __future__ import annotations

import random
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import rclpy
from rclpy.context import Context

from trms_plant.node_runtime import make_executor

from .processes import NodeProcess, ros_env, write_params


class GraphError(RuntimeError):
    """A node failed to start or died; the message names it and says why."""


def pick_domain_id() -> int:
    """A ROS domain for an isolated run (1..101, the range safe on Linux)."""
    return random.SystemRandom().randint(1, 101)


@dataclass
class LockstepResult:
    driver: object
    exit_codes: dict
    wall_s: float
    run_dir: Path
    logs: dict = field(default_factory=dict)


def run_plant_with_driver(plant_params: dict, policy: Callable, samples: int, run_dir: Path, *,
                          domain_id: int | None = None, timeout: float = 120.0,
                          progress: Callable | None = None) -> LockstepResult:
    """Run the plant node (own process) against a driver in this process.

    Parameters
    ----------
    plant_params : dict
        The plant node's ``ros__parameters`` (``mode`` defaults to lockstep).
    policy : callable
        ``policy(k, t, y) -> (u1, u2)``.
    samples : int
        Measurements to answer; the plant's ``duration`` is set to match.
    run_dir : Path
        Receives ``params/plant.yaml`` and ``logs/plant.log``.
    """
    from .driver_node import LockstepDriver

    domain_id = pick_domain_id() if domain_id is None else domain_id
    run_dir = Path(run_dir)
    params = dict(plant_params)
    params.setdefault('mode', 'lockstep')
    params['duration'] = samples / float(params.get('rate_hz', 1000.0))
    pfile = write_params(run_dir / 'params' / 'plant.yaml', '/trms/plant', params)
    env = ros_env(domain_id, log_dir=run_dir / 'logs' / 'ros')
    plant = NodeProcess('plant', 'trms_plant.plant_node', pfile, run_dir / 'logs' / 'plant.log',
                        env).start()
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id, args=[sys.argv[0]])
    driver = None
    t_start = time.monotonic()
    try:
        driver = LockstepDriver(policy, samples, context=ctx)
        executor = make_executor(context=ctx)
        executor.add_node(driver)
        deadline = t_start + timeout
        last_report = t_start
        while not driver.done:
            executor.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            if plant.poll() is not None:
                raise GraphError(f'plant exited with code {plant.poll()} after '
                                 f'{len(driver.measurements)} samples: {plant.last_error()}')
            if now > deadline:
                raise GraphError(f'timed out after {timeout:.0f} s with '
                                 f'{len(driver.measurements)} of {samples} samples')
            if progress is not None and now - last_report >= 1.0:
                progress(len(driver.measurements), samples)
                last_report = now
        # The plant publishes its last applied command and diagnostics after the last sample.
        end = time.monotonic() + 5.0
        while plant.poll() is None and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
        for _ in range(10):
            executor.spin_once(timeout_sec=0.01)
        wall = time.monotonic() - t_start
    finally:
        code = plant.stop()
        if driver is not None:
            driver.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return LockstepResult(driver=driver, exit_codes={'plant': code}, wall_s=wall,
                          run_dir=run_dir, logs={'plant': plant.log_path})
