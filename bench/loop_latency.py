"""Realtime graph at 1 kHz with the recorder on: loop latency, on-time share, CPU per node.

Usage: .venv/bin/python bench/loop_latency.py [--duration 30] [--scenario NAME]
                                              [--layouts container,isolated]
                                              [--executor events|single]
One run per layout, back to back (``container+recorder-apart``: the recorder in a process of
its own; ``+live``: with the live view, ``trms run --live``, and a Foxglove WebSocket client
here subscribed to every topic, which reports what it received); ``--scenario
rig_emulated_step`` measures the rig path (bridge and device emulator; ``--device firmware``:
the emulator runs the reference firmware's C core). ``--hosts 2``: the
graph split across two hosts, the plant (or bridge) in one network namespace and the rest in
another, joined by a veth pair, DDS over UDP (``trms run --part rig|control``; needs root); the
CPU is then both hosts' together.
Latency = arrival of the command at the plant (or bridge) minus the stamp of the sample it
answers, measured by the plant itself (its diagnostics); on time = before the next sample.
``answer_us`` (the simulated plant): from the plant's wake-up for a sample to the command's
arrival, what the graph adds to the wake-up's own delay (1-us bins).
``recorder_view`` gives the same from the recorder's reception times (what ``trms analyze``
can see in a bag; the recorder runs at normal priority, so it sees later). Deadline misses:
plant wake-ups more than a period late. CPU per node from /proc (user + system time over the
run, in cores), and ``cpu_stolen_cores``, what the hypervisor took from this machine meanwhile.
On the rig path ``emulator`` gives the device stand-in's own counters: ``sent_late_half``
samples left it more than half a period after their instant (a device's would not), so that
many late commands are its lateness, not the graph's. Prints JSON.
"""
import argparse
import ast
import json
import os
import socket
import tempfile
import threading
import time
from pathlib import Path

from trms_analysis.bag import read_bag, timing
from trms_bringup import graph_launch
from trms_bringup.graph_spec import set_device
from trms_bringup.scenario import load_scenario
from trms_common.config import ConfigError

from cpu import NodeCpu


def num(value, digits=1):
    return round(float(value), digits) if value is not None else None


def rate(bag) -> float | None:
    """Samples per second of wall time, from the recorder's reception times."""
    log = bag.log_ns('/trms/measurement')
    return round((log.size - 1) / ((log[-1] - log[0]) * 1e-9), 1) if log.size > 1 else None


class Viewer(threading.Thread):
    """A Foxglove WebSocket client that subscribes to every advertised channel."""

    def __init__(self, port: int):
        super().__init__(daemon=True)
        self.port, self.count, self.stop = port, {}, threading.Event()

    def run(self):
        from websockets.exceptions import ConnectionClosed
        from websockets.sync.client import connect
        for _ in range(600):
            try:
                ws = connect(f'ws://127.0.0.1:{self.port}', subprotocols=['foxglove.sdk.v1'])
                break
            except OSError:
                time.sleep(0.05)
        else:
            return
        topics, sub = {}, 0
        with ws:
            while not self.stop.is_set():
                try:
                    frame = ws.recv(timeout=0.2)
                except TimeoutError:
                    continue
                except ConnectionClosed:
                    return
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg.get('op') == 'advertise':
                        subs = []
                        for ch in msg['channels']:
                            sub += 1
                            topics[sub] = ch['topic']
                            subs.append({'id': sub, 'channelId': ch['id']})
                        ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))
                elif frame[0] == 0x01:
                    t = topics.get(int.from_bytes(frame[1:5], 'little'))
                    self.count[t] = self.count.get(t, 0) + 1


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=30.0)
    ap.add_argument('--scenario', default='case42_sine')
    ap.add_argument('--layouts', default='container,isolated',
                    help='comma-separated: container, container+recorder-apart, isolated, '
                         'and any of them +live')
    ap.add_argument('--executor', choices=['events', 'single'], default='events')
    ap.add_argument('--hosts', type=int, choices=[1, 2], default=1,
                    help='2: the plant on one host, the rest on the other (network namespaces)')
    ap.add_argument('--device', choices=['python', 'firmware'], default=None,
                    help="an emulated rig's device logic (the rig path): the emulator's own or "
                         "the reference firmware's C core")
    args = ap.parse_args()
    os.environ['TRMS_EXECUTOR'] = args.executor
    scn = load_scenario(args.scenario, duration=args.duration)
    if args.device is not None:
        try:
            set_device(scn, args.device)
        except ConfigError as exc:
            ap.error(f'--{exc}')
    out = {'bench': 'loop_latency', 'executor': args.executor, 'scenario': scn.name,
           'duration_s': args.duration, 'hosts': args.hosts, 'layouts': {}}
    if args.device is not None:
        out['device'] = args.device
    for layout in args.layouts.split(','):
        key, n = layout, 1
        while key in out['layouts']:        # a layout given twice: runs alternate
            n += 1
            key = f'{layout} #{n}'
        out['layouts'][key] = run(scn, layout) if args.hosts == 1 else run_split(scn, layout)
    print(json.dumps(out, indent=2))


def run(scn, layout: str) -> dict:
    parts = layout.split('+')
    live = free_port() if 'live' in parts else 0
    viewer = Viewer(live) if live else None
    if viewer:
        viewer.start()
    cpu_meter = NodeCpu()
    with tempfile.TemporaryDirectory() as tmp:
        data, codes, wall = graph_launch.run_scenario_graph(
            scn, Path(tmp), mode='realtime', domain_id=None, layout=parts[0],
            recorder_in_container='recorder-apart' not in parts, live=live)
        cpu = cpu_meter.stop()
        device = emulator_counters(Path(tmp) / 'logs' / 'emulator.log')
        if viewer:
            viewer.stop.set()
            viewer.join(5)
        bag = read_bag(Path(tmp) / 'bag')
        t = timing(bag)
    diag = data.info.get('plant_diagnostics', {})
    return {'samples': len(data),
            'achieved_rate_hz': rate(bag),
            'scheduling': diag.get('scheduling'),
            # measured where the command arrives (the plant: sample stamp -> command)
            'latency_p50_us': num(diag.get('loop_latency_p50_us')),
            'latency_p99_us': num(diag.get('loop_latency_p99_us')),
            'latency_max_us': num(diag.get('loop_latency_max_us')),
            'on_time_fraction': num(diag.get('loop_on_time_fraction'), 4),
            'commands_answered': int(float(diag.get('loop_answered', 0))),
            # the simulated plant's answer: from its wake-up for a sample to the command
            'answer_us': {q: num(diag.get(f'loop_answer_{q}_us'))
                          for q in ('p50', 'p90', 'p99')},
            # the same from the recorder's reception times (what trms analyze reports)
            'recorder_view': {'latency_p50_us': round(t['latency_p50_us'], 1),
                              'latency_p99_us': round(t['latency_p99_us'], 1),
                              'latency_max_us': round(t['latency_max_us'], 1),
                              'on_time_fraction': round(t['on_time_fraction'], 4)},
            'deadline_misses': int(diag.get('deadline_misses', -1)),
            'late_commands': int(diag.get('late_commands', -1)),
            'gaps': t['gaps'], 'cpu_cores_total': cpu.pop('total'),
            'cpu_cores_per_process': cpu, 'cpu_stolen_cores': cpu_meter.stolen_cores(),
            **({'emulator': device} if device else {}), 'exit_codes': codes,
            **({'live_view_received': dict(sorted(viewer.count.items()))} if viewer else {})}


def emulator_counters(log: Path) -> dict:
    """The device emulator's counters, from the line it logs when it stops (none: {})."""
    try:
        lines = log.read_text(errors='replace').splitlines()
    except OSError:
        return {}
    for line in reversed(lines):
        if line.startswith('emulator: stopped: '):
            try:
                return ast.literal_eval(line.split(': ', 2)[2])
            except (ValueError, SyntaxError):
                return {}
    return {}


def run_split(scn, layout: str) -> dict:
    """The graph across two hosts: both sides as trms run processes, one per namespace."""
    import resource
    import subprocess
    import sys
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test'))   # test/hosts.py
    from hosts import link_bytes, two_hosts
    from trms_bringup.processes import DomainLease
    lease = DomainLease()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    with tempfile.TemporaryDirectory() as tmp, two_hosts() as (rig, control):
        def side(host, part, peer):
            cmd = host.command([sys.executable, '-m', 'trms_bringup.cli', 'run', scn.path and
                                str(scn.path) or scn.name, '--duration', str(scn.duration),
                                '--mode', 'realtime', '--layout', layout, '--part', part,
                                '--peer', peer.addr, '--domain-id', str(lease.domain_id),
                                '--out', str(Path(tmp) / part), '--quiet'])
            return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        t0 = time.monotonic()
        procs = [side(rig, 'rig', control), side(control, 'control', rig)]
        codes = {name: p.wait(timeout=120 + 3 * scn.duration)
                 for name, p in zip(('rig', 'control'), procs)}
        wall = time.monotonic() - t0
        crossed = link_bytes(control)
        bag = read_bag(Path(tmp) / 'control' / 'bag')
        t = timing(bag)
        plant = {}
        for d in bag.decoded('/diagnostics'):
            for st in d.status:
                if st.name == 'trms/plant':
                    plant = {kv.key: kv.value for kv in st.values}
    lease.release()
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime) / wall
    return {'samples': bag.count('/trms/measurement'),
            'achieved_rate_hz': rate(bag),
            'latency_p50_us': num(plant.get('loop_latency_p50_us')),
            'latency_p99_us': num(plant.get('loop_latency_p99_us')),
            'latency_max_us': num(plant.get('loop_latency_max_us')),
            'on_time_fraction': num(plant.get('loop_on_time_fraction'), 4),
            'recorder_view': {'latency_p50_us': round(t['latency_p50_us'], 1),
                              'latency_p99_us': round(t['latency_p99_us'], 1),
                              'on_time_fraction': round(t['on_time_fraction'], 4)},
            'deadline_misses': int(plant.get('deadline_misses', -1)),
            'gaps': t['gaps'], 'link_mbytes': round(crossed / 1e6, 1),
            'cpu_cores_both_hosts': round(cpu, 3), 'exit_codes': codes}


if __name__ == '__main__':
    main()
