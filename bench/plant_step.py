"""Benchmark the plant core: microseconds per step and real-time factor, printed as JSON.

Usage: .venv/bin/python bench/plant_step.py [--seconds S] [--repeat N]
Each configuration steps the core S simulated seconds at 1 kHz N times; the best repeat is
reported (the least disturbed by other processes on the machine), with the median beside it.
``TRMS_PURE_PYTHON=1``: the plant's RK4 step in Python instead of its compiled twin.
"""
import argparse
import json
import platform
import statistics
import time

import numpy as np

from trms_plant.model import TrmsPlant, compiled_kernels_available
from trms_plant.params import PlantConfig

CASES = {
    'seed': {'fidelity': 'seed'},
    'full': {'fidelity': 'full'},
    'full+noise+gust': {'fidelity': 'full', 'noise_std': 1e-3, 'disturbances': [
        {'channel': 'd2a', 'kind': 'gust', 'amplitude': 0.2, 'frequency': 2.0},
        {'channel': 'd3b', 'kind': 'step', 'amplitude': 0.1, 't0': 1.0}]},
}


def time_case(cfg, steps, dt):
    plant = TrmsPlant(PlantConfig.from_mapping(cfg), np.random.default_rng(0))
    t0 = time.perf_counter()
    for k in range(steps):
        plant.measure()
        plant.step(k * dt, dt, 1.0, 0.3)
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=10.0)
    ap.add_argument('--repeat', type=int, default=5)
    args = ap.parse_args()
    dt = 1e-3
    steps = int(args.seconds / dt)
    out = {'bench': 'plant_step', 'python': platform.python_version(), 'steps': steps,
           'dt_s': dt, 'compiled_rk4': compiled_kernels_available(), 'cases': {}}
    for name, cfg in CASES.items():
        times = [time_case(cfg, steps, dt) for _ in range(args.repeat)]
        best, med = min(times), statistics.median(times)
        out['cases'][name] = {
            'us_per_step_best': round(best / steps * 1e6, 3),
            'us_per_step_median': round(med / steps * 1e6, 3),
            'real_time_factor_best': round(args.seconds / best, 1),
            'real_time_factor_median': round(args.seconds / med, 1),
        }
    print(json.dumps(out, indent=2))


if __name__ == '__main__':
    main()
