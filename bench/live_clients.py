"""The live view against Foxglove's own client library, many clients, repeated runs.

Usage: .venv/bin/python bench/live_clients.py [--runs 10] [--wait 6] [--mid 2] [--duration 8]
On each of the protocol's two subprotocol names, ``--wait`` clients retrying before the server
is up (as Foxglove's app does) and ``--mid`` clients joining once those have had messages for
a second, all in one Node process (test/foxglove_client/clients.js; ``tools/foxglove_client.sh``
installs the library from its lockfile), against a realtime ``trms run --live`` of case 4.3.
Per run: statuses received ("unknown channel" and any other), clients missing a topic that
publishes (a waiting client: any topic of the bag; a joining one: any topic still publishing in
the run's last half second), and the messages per second each got of the 1 kHz topics. Prints
JSON.
"""
import argparse
import json
import os
import socket
import subprocess
import tempfile
from pathlib import Path

from trms_analysis.bag import read_bag
from trms_bringup.graph_launch import run_scenario_graph
from trms_bringup.scenario import load_scenario
from trms_common.lifetime import die_with_parent

ROOT = Path(__file__).resolve().parents[1]
SUBPROTOCOLS = ('foxglove.websocket.v1', 'foxglove.sdk.v1')


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def one_run(wait: int, mid: int, duration: float) -> dict:
    port = free_port()
    specs = [{'subprotocol': sp, 'join': j} for sp in SUBPROTOCOLS
             for j in ('wait',) * wait + ('mid',) * mid]
    parent = os.getpid()
    node = subprocess.Popen(['node', str(ROOT / 'test' / 'foxglove_client' / 'clients.js'),
                             str(port), json.dumps(specs)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: die_with_parent(parent))
    with tempfile.TemporaryDirectory() as tmp:
        scn = load_scenario('case43_step', duration=duration)
        _, codes, wall = run_scenario_graph(scn, Path(tmp), mode='realtime', live=port)
        out, err = node.communicate(timeout=60)
        bag = read_bag(Path(tmp) / 'bag')
    results = [json.loads(line) for line in out.splitlines()]
    published = {t for t in bag.messages if bag.count(t)}
    end = max(bag.messages[t][-1][0] for t in published)
    lasting = {t for t in published if bag.messages[t][-1][0] > end - 500_000_000}
    statuses, missing, rates = [], [], {'wait': [], 'mid': []}
    for r in results:
        statuses += r['statuses']
        want = published if r['join'] == 'wait' else lasting
        gone = sorted(t for t in want if not r['counts'].get(t))
        if gone or r['subprotocol'] != r['subprotocol_offered'] or 'error' in r:
            missing.append({'offered': r['subprotocol_offered'], 'join': r['join'],
                            'chosen': r['subprotocol'], 'missing': gone,
                            'error': r.get('error')})
        rates[r['join']].append(r['counts'].get('/trms/measurement', 0) / wall)
    return {'exit_codes': sorted(set(codes.values())), 'node_exit': node.returncode,
            'clients': len(results), 'statuses': statuses,
            'unknown_channel': sum('Unknown channel' in s for s in statuses),
            'clients_missing_a_topic': missing, 'topics_published': len(published),
            'measurement_per_s_min': {k: round(min(v), 1) for k, v in rates.items() if v},
            'wall_s': round(wall, 2)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=10)
    ap.add_argument('--wait', type=int, default=6)
    ap.add_argument('--mid', type=int, default=2)
    ap.add_argument('--duration', type=float, default=8.0)
    a = ap.parse_args()
    runs = [one_run(a.wait, a.mid, a.duration) for _ in range(a.runs)]
    print(json.dumps({'runs': runs, 'summary': {
        'runs': len(runs), 'clients_per_run': runs[0]['clients'] if runs else 0,
        'unknown_channel': sum(r['unknown_channel'] for r in runs),
        'statuses': sum(len(r['statuses']) for r in runs),
        'clients_missing_a_topic': sum(len(r['clients_missing_a_topic']) for r in runs),
        'failed_runs': sum(r['exit_codes'] != [0] or r['node_exit'] != 0 for r in runs)}},
        indent=1))


if __name__ == '__main__':
    main()
