"""The fault matrix through the real graph: the rig path (the bridge against the device
emulator, realtime, ``trms run``) with one fault at a time, on the emulator's own device logic
and on the reference firmware's (the host port).

Usage: .venv/bin/python bench/faults.py [--devices python,firmware] [--only NAME,...]
       [--out DIR]

Each case runs ``config/scenarios/rig_emulated_step.yaml`` (a 0.2 rad pitch step, ISMC from
the observer) with a ``faults:`` block, or with the fault done to the host from here: the
host process (the container: bridge, controller, estimator, recorder) killed with SIGKILL, its
bag's file-size limit set to what it holds (the disk full), or the host starved for 100 ms by
a busy process at a higher real-time priority on the host's core (the emulator kept on the
other: a device keeps its own clock). Prints JSON, one entry per case and device:

- ``time_to_0v_ms``: from the fault to the first period at 0 V on both rotors, as the device
  reported it (its SENSOR frames, before the link); None if the outputs never went to 0 V;
  ``after_last_command_ms``: the same from the last of the host's bytes that reached the
  device (its watchdog's own bound: the watchdog plus a period);
- ``corrupted_applied``: periods the device drove with a voltage the host had not sent
  (the emulator's audit of the host's frames against the device's);
- ``device_frames_dropped`` / ``host_frames_dropped``: frames each side threw away (CRC,
  header); ``samples_missed``: the device's samples the host never saw (the run's samples are
  those it did: a run of bit errors takes longer);
- ``samples_lost``: samples of the run the bag has not (against its duration);
- ``recovered``: the outputs drove again after the fault (None: not applicable);
- ``latched``: the faults the bridge reported at the end;
- ``bag_kept_s`` and ``bounds``: the bag's span; for the bit errors, the step's control
  bounds on the measured pitch.
"""
import argparse
import ast
import json
import os
import re
import resource
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import yaml

from cpu import children, comm

ROOT = Path(__file__).resolve().parents[1]
T0 = 4.0                # the faults' start, s of device time (the run's sample 0 comes ~1-2 s in)
DURATION = 9.0          # the run (s of samples)
WATCHDOG_MS = 50


def cases() -> list:
    """(name, faults block, what is done from here)."""
    out = [(f'bit_errors_{ber:g}', [{'kind': 'bit_errors', 't0': 0.0, 'ber': ber}], None)
           for ber in (1e-5, 1e-4, 1e-3)]
    out += [(f'stall_{d}_{ms}ms', [{'kind': 'stall', 't0': T0, 'duration': ms / 1000,
                                    'direction': d}], None)
            for d in ('to_device', 'to_host') for ms in (20, 60, 200)]
    out += [('device_reset', [{'kind': 'reset', 't0': T0}], None),
            ('encoder_glitch', [{'kind': 'encoder_glitch', 't0': T0, 'axis': 'pitch',
                                 'counts': 300}], None),
            # stuck from before the step: the controller chases the step it cannot see
            ('encoder_stuck', [{'kind': 'encoder_stuck', 't0': 1.5, 'axis': 'pitch'}], None),
            ('host_sigkill', [], 'kill'), ('disk_full', [], 'disk'),
            ('host_starved_100ms', [], 'starve')]
    return out


def scenario(name: str, faults: list, device: str, duration: float) -> dict:
    d = yaml.safe_load((ROOT / 'config/scenarios/rig_emulated_step.yaml').read_text())
    d['name'] = name
    d['duration'] = duration
    d['bridge']['emulator'] = dict(d['bridge']['emulator'], device=device, audit=True)
    if faults:
        d['faults'] = faults
    return d


def child(proc: subprocess.Popen, module: str) -> int | None:
    """The launcher's child process that runs ``module`` (``container``, ``emulator``)."""
    return next((pid for pid in children(proc.pid) if comm(pid) == module), None)


def threads(pid: int) -> list:
    try:
        return [int(t) for t in os.listdir(f'/proc/{pid}/task')]
    except OSError:
        return []


def pin(pid: int, cpus: set) -> None:
    for tid in threads(pid):
        try:
            os.sched_setaffinity(tid, cpus)
        except OSError:
            pass


HOG = '''
import os, sys, time
os.sched_setaffinity(0, {int(sys.argv[2])})
os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(sys.argv[3])))
t0 = time.monotonic_ns()
end = t0 + int(float(sys.argv[1]) * 1e9)
while time.monotonic_ns() < end:
    pass
print(t0, time.monotonic_ns())
'''


def act(kind: str, proc: subprocess.Popen, run_dir: Path) -> dict:
    """Do ``kind`` to the running graph about T0 after the emulator started; what was done,
    with its instant on the monotonic clock (the emulator's counters place it on its time)."""
    while child(proc, 'emulator') is None or child(proc, 'container') is None:
        if proc.poll() is not None:
            return {'error': 'the run ended before the fault'}
        time.sleep(0.02)
    epid, host = child(proc, 'emulator'), child(proc, 'container')
    time.sleep(T0)
    if kind == 'kill':
        # the launcher held meanwhile: it would stop the emulator at once, and a device is not
        # stopped by its host's death
        os.kill(proc.pid, signal.SIGSTOP)
        t = time.monotonic_ns()
        os.kill(host, signal.SIGKILL)
        wall = time.time_ns()
        time.sleep(0.5)
        os.kill(proc.pid, signal.SIGCONT)
        return {'at_ns': t, 'wall_ns': wall}
    if kind == 'disk':
        size = sum(f.stat().st_size for f in (run_dir / 'bag').glob('*.mcap'))
        t = time.monotonic_ns()
        resource.prlimit(host, resource.RLIMIT_FSIZE, (size + 1, size + 1))
        return {'at_ns': t, 'limit_bytes': size + 1}
    if kind == 'starve':
        ncpu = os.cpu_count() or 1
        pin(epid, {ncpu - 1})               # the device's core: the last
        pin(host, {0})                      # the host's: the first
        out = subprocess.run([sys.executable, '-c', HOG, '0.1', '0', '50'],
                             capture_output=True, text=True, timeout=10)
        pin(host, set(range(ncpu)))
        pin(epid, set(range(ncpu)))
        if out.returncode != 0:
            return {'error': out.stderr.strip().splitlines()[-1]}
        a, b = (int(x) for x in out.stdout.split())
        return {'at_ns': a, 'until_ns': b}
    raise ValueError(kind)


def emulator_counters(log: Path) -> dict:
    m = re.search(r'emulator: stopped: (\{.*\})', log.read_text() if log.is_file() else '')
    return ast.literal_eval(m.group(1)) if m else {}


def run_case(name, faults, kind, device, out: Path) -> dict:
    from trms_analysis.bag import read_bag, run_data
    from trms_studies.reproduce import bound_checks, describe, violations
    run_dir = out / f'{name}_{device}'
    duration = 30.0 if kind == 'kill' else DURATION   # a kill ends the run early
    path = out / f'{name}_{device}.yaml'
    path.write_text(yaml.safe_dump(scenario(name, faults, device, duration), sort_keys=False))
    cmd = [str(ROOT / 'trms'), 'run', str(path), '--out', str(run_dir), '--quiet']
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    did = act(kind, proc, run_dir) if kind is not None else {}
    try:
        _, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    c = emulator_counters(run_dir / 'logs' / 'emulator.log')
    entry = {'fault': name, 'device': device, 'exit_code': proc.returncode}
    if did.get('error'):
        entry['error'] = did['error']
    start = c.get('start_monotonic_ns')
    t0_us = None
    if faults and faults[0].get('t0', 0.0) > 0:
        t0_us = int(faults[0]['t0'] * 1e6)
    elif did.get('at_ns') and start is not None:
        t0_us = (did['at_ns'] - start) // 1000
    # the faults that are about the outputs (a full disk is not), within 2 s of the fault
    # (the run ends with 0 V)
    outputs = kind != 'disk'
    window = 2_000_000 + int(max([f.get('duration', 0.0) for f in faults] + [0.0]) * 1e6)
    if name == 'encoder_stuck':     # 0 V once the controller has held the rotor at u_max 1 s
        window = 10_000_000
    offs = [t for t in c.get('outputs_off_us', []) if outputs and t0_us is not None
            and t0_us <= t <= t0_us + window]
    period_us = 1000
    # a frame says what the period before it applied: 0 V from a period before the frame
    entry['time_to_0v_ms'] = (max(0.0, round((offs[0] - period_us - t0_us) / 1000, 2))
                              if offs and t0_us is not None else None)
    # the same from the last bytes of the host that reached the device (the device's
    # watchdog counts from its last command, which may come after the fault's instant: the
    # answer to a sample sent before it)
    after = dict(zip(c.get('outputs_off_us', []), c.get('outputs_off_after_rx_us', [])))
    rx = after.get(offs[0]) if offs else None
    entry['after_last_command_ms'] = round((rx - period_us) / 1000, 2) if rx is not None \
        else None
    ons = [t for t in c.get('outputs_on_us', []) if offs and offs[0] < t <= t0_us + window]
    # the intervals (ms after the fault) in which the rotors were driven again
    entry['driven_after_0v_ms'] = [
        [round((a - period_us - t0_us) / 1000, 1),
         round((min([o for o in offs if o > a] or [None]) or 0) / 1000 - t0_us / 1000 - 1, 1)
         if [o for o in offs if o > a] else None] for a in ons]
    entry['corrupted_applied'] = c.get('corrupted_applied')
    entry['applied_checked'] = c.get('applied_checked')
    entry['device_frames_dropped'] = (c.get('crc_errors', 0) + c.get('bad_headers', 0)) if c \
        else None
    # recovered: driving at the end of the run (the last change after the fault an on)
    entry['recovered'] = (bool(ons) and max(ons) > max(offs)) if offs else None
    summary = run_dir / 'summary.json'
    diag = json.loads(summary.read_text()).get('plant_diagnostics', {}) if summary.is_file() \
        else {}
    entry['latched'] = [k for k in ('watchdog', 'envelope', 'estop', 'writers', 'implausible',
                                    'device_restarted') if diag.get(k) == 'True']
    if diag.get('implausible') == 'True':
        entry['implausible_why'] = diag.get('implausible_why')
    entry['device_flags'] = diag.get('device_flags')
    if 'link_crc_errors' in diag:
        entry['host_frames_dropped'] = int(diag['link_crc_errors']) + int(diag['link_bad_headers'])
        # the device's samples the host never saw (gaps in their sequence numbers)
        entry['samples_missed'] = int(diag['link_seq_gaps'])
    try:
        bag = read_bag(run_dir / 'bag')
        n = bag.count('/trms/measurement')
        entry['samples_lost'] = int(round(duration * 1000)) - n if kind is None else None
        entry['bag_samples'] = n
        entry['bag_kept_s'] = round(bag.duration_s, 3)
        entry['bag_finalized'] = bag.finalized
        if did.get('wall_ns'):          # a kill: how much before it the bag ends
            entry['bag_ends_before_kill_s'] = round(
                (did['wall_ns'] - int(bag.publish_ns('/trms/measurement').max())) * 1e-9, 3)
        if name.startswith('bit_errors'):
            data = run_data(bag)
            truth = np.zeros((len(data), 7))
            truth[:, 0], truth[:, 2] = data.measurement[:, 0], data.measurement[:, 1]
            checks = bound_checks(SimpleNamespace(t=data.t, truth=truth, command=data.command),
                                  1.0, (0.2, 1.0))
            entry['bounds'] = {'pitch': {k: round(float(v), 4) for k, v in
                                         checks['pitch'].items()},
                               'pitch_failures': describe(violations(
                                   {'pitch': checks['pitch']}))}
    except Exception as exc:            # a bag that cannot be read is a finding, not a crash
        entry['bag_error'] = f'{type(exc).__name__}: {exc}'
    if proc.returncode and kind is None:
        entry['stderr'] = err.strip().splitlines()[-3:]
    if kind == 'disk':
        log = run_dir / 'logs' / 'container.log'
        said = [ln for ln in log.read_text().splitlines() if 'recording stopped' in ln] \
            if log.is_file() else []
        entry['recorder_said'] = said[:1]
        entry['on_time_fraction'] = diag.get('loop_on_time_fraction')
    if kind == 'starve':
        entry['on_time_fraction'] = diag.get('loop_on_time_fraction')
        if did.get('until_ns'):
            entry['starved_ms'] = round((did['until_ns'] - did['at_ns']) * 1e-6, 1)
        entry['host_watchdog_trips'] = diag.get('watchdog_trips')
    return entry


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--devices', default='python,firmware')
    ap.add_argument('--only', default='', help='case names, separated by commas')
    ap.add_argument('--out', default='')
    args = ap.parse_args()
    out = Path(args.out or tempfile.mkdtemp(prefix='trms_faults_'))
    out.mkdir(parents=True, exist_ok=True)
    only = set(filter(None, args.only.split(',')))
    entries = []
    for device in args.devices.split(','):
        for name, faults, kind in cases():
            if only and name not in only:
                continue
            e = run_case(name, faults, kind, device, out)
            print(json.dumps(e), file=sys.stderr, flush=True)
            entries.append(e)
    over = [e for e in entries if e['fault'].startswith(('stall', 'device_reset', 'host_sigkill'))
            and not (e['fault'].startswith('stall') and e['fault'].endswith(('_20ms',)))]
    summary = {
        'corrupted_applied_total': sum(e.get('corrupted_applied') or 0 for e in entries),
        # the device's bound: 0 V within its watchdog plus a period of its last command
        'zero_volts_within_watchdog_plus_a_period': all(
            e['time_to_0v_ms'] is not None and (e['fault'] == 'device_reset' or (
                e['after_last_command_ms'] is not None
                and e['after_last_command_ms'] <= WATCHDOG_MS + 1.0)) for e in over),
        'time_to_0v_ms_max': max((e['time_to_0v_ms'] for e in over
                                  if e['time_to_0v_ms'] is not None), default=None),
    }
    print(json.dumps({'summary': summary, 'cases': entries, 'out': str(out)}, indent=1))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
