"""Time to analyse a recorded bag: read, decode, metrics, then figures and JSON. Prints JSON.

Usage: .venv/bin/python bench/analysis.py [BAG]   (default: records a 60 s case 4.1 bag first)
"""
import json
import sys
import tempfile
import time
from pathlib import Path

from trms_analysis.analyze import analyze, plot, write_json
from trms_analysis.bag import read_bag


def main():
    tmp = None
    if len(sys.argv) > 1:
        bag = Path(sys.argv[1])
    else:
        from trms_bringup.graph_launch import run_scenario_graph
        from trms_bringup.scenario import load_scenario
        tmp = tempfile.TemporaryDirectory()
        scn = load_scenario('case41_step_disturbance', duration=60.0)
        run_scenario_graph(scn, Path(tmp.name), domain_id=None)
        bag = Path(tmp.name) / 'bag'
    t0 = time.perf_counter()
    b = read_bag(bag)
    t_read = time.perf_counter() - t0
    n = sum(len(v) for v in b.messages.values())
    t0 = time.perf_counter()
    metrics, data, b = analyze(bag)
    t_all = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as figs:
        t0 = time.perf_counter()
        plot(data, b, figs)
        write_json(metrics, Path(figs) / 'metrics.json')
        t_out = time.perf_counter() - t0
    size = sum(f.stat().st_size for f in bag.glob('*.mcap'))
    print(json.dumps({'bench': 'analysis', 'bag': str(bag), 'messages': n,
                      'mcap_bytes': size, 'read_s': round(t_read, 3),
                      'read_messages_per_s': round(n / t_read),
                      'analyze_total_s': round(t_all, 3),
                      'plots_and_json_s': round(t_out, 3),
                      'target_s': 3.0, 'met': t_all + t_out < 3.0}, indent=2))
    if tmp:
        tmp.cleanup()


if __name__ == '__main__':
    main()
