"""Recording: exact counts, two independent readers agree, a killed recorder, bad bags."""
import copy
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from trms_analysis.bag import BagError, read_bag, run_data
from trms_analysis.bagwriter import typestore
from trms_bringup.driver_node import Observer
from trms_bringup.scenario import run_scenario
from trms_bringup.graph_launch import Graph, run_scenario_graph
from trms_bringup.graph_spec import graph_nodes
from trms_bringup.scenario import load_scenario, scenario_from_mapping
from trms_common.config import load_yaml

pytestmark = pytest.mark.graph


def scenario(duration):
    d = copy.deepcopy(load_yaml(load_scenario('case41_step_disturbance').path))
    d['duration'] = duration
    d['controller']['source'] = 'observer'
    return scenario_from_mapping(d)


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('rec')
    scn = scenario(3.0)
    data, codes, _ = run_scenario_graph(scn, tmp, domain_id=None)
    assert set(codes.values()) == {0}
    return scn, tmp / 'bag', data


def test_every_published_message_is_in_the_bag(recorded):
    scn, bag_path, data = recorded
    n = scn.steps
    bag = read_bag(bag_path)
    assert bag.finalized and not bag.truncated
    for topic in ('/trms/measurement', '/trms/applied_command', '/trms/state/truth',
                  '/trms/state/estimate', '/trms/command', '/trms/controller/state', '/clock'):
        assert bag.count(topic) == n, topic
    # the reference node runs one period ahead of /clock (lead 1): one reference past the end
    assert bag.count('/trms/reference') == n + 1
    # Diagnostics: the plant, estimator and controller, once per second of plant time.
    assert bag.count('/diagnostics') == 3 * int(scn.duration)
    rd = run_data(bag)
    sim = run_scenario(scn).run_data(1_000_000)
    for field in ('measurement', 'reference', 'command', 'applied', 'truth', 'estimate'):
        assert np.array_equal(getattr(rd, field), getattr(sim, field)), field


def test_rosbags_and_mcap_read_the_same_messages(recorded):
    _, bag_path, _ = recorded
    ts = typestore()
    with AnyReader([bag_path], default_typestore=ts) as reader:
        by_rosbags = {}
        for conn, t, raw in reader.messages():
            by_rosbags.setdefault(conn.topic, []).append((t, bytes(raw)))
        assert reader.duration > 0
        js = [c for c in reader.connections if c.topic == '/trms/measurement'][0]
        first = next(reader.messages(connections=[js]))
        msg = reader.deserialize(first[2], js.msgtype)
        assert list(msg.name) == ['pitch', 'yaw']
        rosbags_offers = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    by_mcap = {}
    with open(next(bag_path.glob('*.mcap')), 'rb') as fh:
        r = make_reader(fh)
        for schema, channel, message in r.iter_messages():
            assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
            by_mcap.setdefault(channel.topic, []).append((message.log_time, message.data))
        assert r.get_header().profile == 'ros2'
        summary = r.get_summary()
        rosbag2 = [m for m in r.iter_metadata() if m.name == 'rosbag2']
    assert len(rosbag2) == 1 and rosbag2[0].metadata['ROS_DISTRO'] == 'jazzy'
    # each channel as rosbag2 writes it: the QoS its publishers offered, one profile each,
    # and its type's hash, the same that rosbags reads from metadata.yaml
    offers = {}
    for ch in summary.channels.values():
        schema = summary.schemas[ch.schema_id].name
        assert ch.metadata['topic_type_hash'] == ts.hash_rihs01(schema)
        offers[ch.topic] = yaml.safe_load(ch.metadata['offered_qos_profiles']) or []
    assert {t: len(o) for t, o in offers.items()} == {
        t: len(o) for t, o in rosbags_offers.items()}
    # /diagnostics: the plant, estimator and controller; the 1 kHz topics, their one
    # publisher. What discovery carries is the publisher's own (reliable, volatile, no
    # deadline); history and depth it does not carry, and rosbag2 writes them as here.
    assert len(offers['/diagnostics']) == 3 and len(offers['/trms/measurement']) == 1
    for o in offers['/diagnostics'] + offers['/trms/measurement'] + offers['/trms/command']:
        assert (o['reliability'], o['durability'], o['liveliness']) == (
            'reliable', 'volatile', 'automatic')
        assert o['deadline'] == o['lifespan'] == {'sec': 9223372036, 'nsec': 854775807}
        assert (o['history'], o['depth']) == ('unknown', 0)
    assert [o.reliability.name for o in rosbags_offers['/trms/measurement']] == ['RELIABLE']
    assert {k: len(v) for k, v in by_rosbags.items()} == {k: len(v) for k, v in by_mcap.items()}
    for topic in by_mcap:
        assert sorted(by_rosbags[topic]) == sorted(by_mcap[topic]), topic


def test_a_lockstep_bags_timeline_is_its_clock_and_publish_times_the_senders(recorded):
    # Lockstep (as ros2 bag record --use-sim-time): the log time of a message is the
    # simulated time of the last /clock received before it, so /clock's own messages are
    # logged at their value; the publish time is the sender's source timestamp (system
    # clock), and the file is written in order of reception although the recorder takes in
    # batches.
    scn, bag_path, _ = recorded
    rows = []
    with open(next(bag_path.glob('*.mcap')), 'rb') as fh:
        for _, channel, m in make_reader(fh).iter_messages(log_time_order=False):
            rows.append((channel.topic, m.log_time, m.publish_time, m.data))
    log = np.array([r[1] for r in rows], dtype=np.int64)
    pub = np.array([r[2] for r in rows], dtype=np.int64)
    clock = [(r[1], r[3]) for r in rows if r[0] == '/clock']
    values = [int.from_bytes(d[4:8], 'little', signed=True) * 10**9
              + int.from_bytes(d[8:12], 'little') for _, d in clock]
    assert [t for t, _ in clock] == values
    assert values == [k * 1_000_000 for k in range(scn.steps)]
    assert set(log.tolist()) <= set(values) | {0}
    assert np.all(np.diff(log) >= 0)            # reception order is simulated-time order
    # the bag spans the run's 3 s, not the machine's time for it
    assert log.max() - log.min() == (scn.steps - 1) * 1_000_000
    now = time.time_ns()
    assert np.all((pub > now - 600 * 10**9) & (pub < now))
    # Per topic with one publisher, reception order is publication order (/diagnostics has
    # three, whose messages may cross on the way).
    for topic in {r[0] for r in rows} - {'/diagnostics'}:
        sel = np.array([r[0] == topic for r in rows])
        assert np.all(np.diff(pub[sel]) >= 0), topic
    # a measurement is logged at its own sample's clock or the one before (the plant sends
    # /clock first; the recorder may receive the measurement first). As with rosbag2, the
    # reception decides: a message the middleware had to resend is logged when it came.
    meas = read_bag(bag_path)
    stamps = meas.table('/trms/measurement', lambda m: ())[0]
    lag = stamps - meas.log_ns('/trms/measurement')
    assert np.mean((lag == 0) | (lag == 1_000_000)) > 0.99


def test_a_realtime_recorder_logs_the_reception_times(tmp_path, domain_id):
    """Realtime: log time = reception (system clock), publish time = the sender's stamp."""
    scn = scenario(1.0)
    data, codes, _ = run_scenario_graph(scn, tmp_path, mode='realtime', domain_id=domain_id)
    assert set(codes.values()) == {0}
    rows = []
    with open(next((tmp_path / 'bag').glob('*.mcap')), 'rb') as fh:
        for _, channel, m in make_reader(fh).iter_messages(log_time_order=False):
            rows.append((channel.topic, m.log_time, m.publish_time))
    log = np.array([r[1] for r in rows], dtype=np.int64)
    pub = np.array([r[2] for r in rows], dtype=np.int64)
    now = time.time_ns()
    assert np.all((log > now - 600 * 10**9) & (log < now))
    delay = log - pub
    assert np.all(delay >= 0) and np.all(delay < 10**9)
    assert np.any(delay > 0)          # publish time is not a copy of the log time
    # Across topics, a take writes in reception order; takes follow each other, so only a
    # message taken late can step back, and never by more than a few take periods.
    back = np.maximum.accumulate(log) - log
    assert back.max() < 50_000_000


def test_killed_recorder_leaves_a_bag_recoverable_but_for_the_last_second(tmp_path, domain_id):
    scn = scenario(120.0)               # still running at the kill, however slow the machine
    nodes = graph_nodes(scn, 'lockstep', bag=tmp_path / 'bag')
    next(s for s in nodes if s.name == 'plant').params['start_peers'] += 1
    with Graph(tmp_path, domain_id) as g:
        procs = {s.name: g.add(s.name, s.module, s.fqn, s.params) for s in nodes}
        obs = g.node(Observer, scn.steps)
        g.spin_until(lambda: len(obs.measurements) > 3000, 60.0)
        g.spin_for(2.0)
        # The bag's log times are the recorder's reception times on the system clock: the
        # kill's instant on that clock bounds them (an observer's count would not: on a busy
        # machine it lags the recorder by seconds).
        killed_ns = time.time_ns()
        os.kill(procs['recorder'].pid, signal.SIGKILL)
        g.spin_for(0.5)
    bag = read_bag(tmp_path / 'bag')
    assert bag.truncated and not bag.finalized
    sent = bag.publish_ns('/trms/measurement')
    stamps, _ = bag.table('/trms/measurement', lambda m: ())
    assert sent.size > 3000
    # Nothing after the kill, at most the last second lost, and no hole before that.
    assert killed_ns - 1_000_000_000 <= sent.max() <= killed_ns
    assert np.array_equal(stamps, np.arange(stamps.size) * int(round(1e9 / scn.rate_hz)))
    out = subprocess.run([sys.executable, '-m', 'trms_bringup.cli', 'analyze',
                          str(tmp_path / 'bag')], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0
    assert 'recovered a truncated bag' in out.stderr
    assert 'IAE' in out.stdout


def test_a_full_disk_stops_the_recording_and_not_the_run(tmp_path, domain_id):
    """The recorder's file stops growing mid-run (a file-size limit set on the running
    recorder: the kernel's EFBIG, as a full disk's ENOSPC): the run goes on to its end, the
    recorder says why it stopped on its console and in /diagnostics (ERROR), and the bag holds
    every sample up to its last complete chunk, readable by rosbags."""
    import resource
    scn = scenario(6.0)
    nodes = graph_nodes(scn, 'lockstep', bag=tmp_path / 'bag')
    next(s for s in nodes if s.name == 'plant').params['start_peers'] += 1
    with Graph(tmp_path, domain_id) as g:
        procs = {s.name: g.add(s.name, s.module, s.fqn, s.params) for s in nodes}
        obs = g.node(Observer, scn.steps, topics=('measurement',))
        g.spin_until(lambda: len(obs.measurements) > 1500, 60.0)
        size = sum(f.stat().st_size for f in (tmp_path / 'bag').glob('*.mcap'))
        limit = size + 64 * 1024
        resource.prlimit(procs['recorder'].pid, resource.RLIMIT_FSIZE, (limit, limit))
        assert g.wait_exit('plant', 120.0) == 0
        g.spin_for(1.5)                 # the recorder's diagnostics, once a second
        codes = g.stop()
    assert set(codes.values()) == {0}
    assert len(obs.measurements) == scn.steps       # the run went to its end
    log = (tmp_path / 'logs' / 'recorder.log').read_text()
    assert 'recording stopped: File too large (EFBIG)' in log
    said = [st for name, sts in obs.diagnostics.items() if name.endswith('recorder')
            for st in sts]
    assert said and all(st.level == b'\x02' and 'File too large' in st.message for st in said)
    bag = read_bag(tmp_path / 'bag')
    meta = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    assert meta['rosbag2_bagfile_information']['custom_data']['trms_stopped'].startswith(
        'File too large')
    stamps, _ = bag.table('/trms/measurement', lambda m: ())
    assert 1000 < stamps.size < scn.steps
    assert np.array_equal(stamps, np.arange(stamps.size) * int(round(1e9 / scn.rate_hz)))
    with AnyReader([tmp_path / 'bag'], default_typestore=typestore()) as reader:
        n = sum(1 for c, *_ in reader.messages() if c.topic == '/trms/measurement')
    assert n == stamps.size


@pytest.mark.parametrize('make', ['missing', 'garbage', 'empty_dir', 'bad_metadata'])
def test_corrupt_or_missing_bag_is_a_one_line_error(tmp_path, make):
    bag = tmp_path / 'bag'
    if make == 'garbage':
        bag.mkdir()
        (bag / 'bag_0.mcap').write_bytes(os.urandom(4096))
    elif make == 'empty_dir':
        bag.mkdir()
    elif make == 'bad_metadata':
        bag.mkdir()
        (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: [1, 2\n')
    with pytest.raises(BagError):
        read_bag(bag)
    out = subprocess.run([sys.executable, '-m', 'trms_bringup.cli', 'analyze', str(bag)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 1
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith('trms analyze: error:'), out.stderr


def test_compare_puts_two_recorded_laws_side_by_side(tmp_path):
    import json
    for law in ('smc', 'ismc'):
        scn = load_scenario('case43_step', law=law, duration=2.0)
        run_scenario_graph(scn, tmp_path / law, domain_id=None)
        summary = {'law': law, 'scenario': scn.name}
        (tmp_path / law / 'summary.json').write_text(json.dumps(summary))
    out = subprocess.run([sys.executable, '-m', 'trms_bringup.cli', 'compare',
                          str(tmp_path / 'smc' / 'bag'), str(tmp_path / 'ismc' / 'bag'),
                          '--json', str(tmp_path / 'c.json'), '--plots', str(tmp_path / 'p')],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    rows = [ln for ln in out.stdout.splitlines() if ln.startswith('| smc') or
            ln.startswith('| ismc')]
    assert len(rows) == 4
    data = json.loads((tmp_path / 'c.json').read_text())
    smc, ismc = data['smc (case43_step)'], data['ismc (case43_step)']
    assert smc['pitch']['chattering_tv'] > 5 * ismc['pitch']['chattering_tv']
    pngs = {p.name for p in (tmp_path / 'p').glob('*.png')}
    assert pngs == {'compare_angles.png', 'compare_input.png', 'compare_metrics.png'}
    # the bar chart draws the compared metrics, run by run and axis by axis
    from trms_analysis.analyze import BAR_METRICS, compare, metric_bars
    rows = compare([tmp_path / 'smc' / 'bag', tmp_path / 'ismc' / 'bag'])
    bars = metric_bars(rows)
    for r, m in enumerate((smc, ismc)):
        for a, axis in enumerate(('pitch', 'yaw')):
            want = [m[axis][k] if m[axis][k] is not None else np.nan for k in BAR_METRICS]
            np.testing.assert_allclose(bars[r, a], np.array(want, dtype=float), rtol=1e-12)
