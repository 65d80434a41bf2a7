"""The live view: a Foxglove WebSocket client (the websockets package) subscribes to
/trms/measurement during a run and decodes JointState messages that are the bag's own; in the
same run Foxglove's own client library (``@foxglove/ws-protocol``, installed from
test/foxglove_client/package-lock.json), on each of the protocol's two subprotocol names, with
clients that wait for the server and clients that join mid-run, gets every topic that
publishes and no "unknown channel" status."""
import json
import os
import shutil
import socket
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from trms_analysis.bag import read_bag
from trms_analysis.bagwriter import typestore
from trms_bringup.graph_launch import run_scenario_graph
from trms_bringup.scenario import load_scenario

pytestmark = pytest.mark.graph
JS = 'sensor_msgs/msg/JointState'
CLIENTS = Path(__file__).resolve().parent / 'foxglove_client'
SUBPROTOCOLS = ('foxglove.websocket.v1', 'foxglove.sdk.v1')
# CI sets it: there, no Node or no installed client library is a failure, not a skip.
REQUIRE_NODE = os.environ.get('TRMS_REQUIRE_NODE') == '1'


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class Client(threading.Thread):
    """Subscribes to ``topic`` as soon as it is advertised; keeps every message it gets."""

    def __init__(self, port: int, topic: str, subprotocol: str):
        super().__init__(daemon=True)
        self.port, self.topic, self.offered = port, topic, subprotocol
        self.channel, self.got, self.stop, self.error = None, [], threading.Event(), None
        self.subprotocol = None

    def run(self):
        try:
            deadline = time.monotonic() + 60
            while True:         # the server comes up with the recorder
                try:
                    ws = connect(f'ws://127.0.0.1:{self.port}',
                                 subprotocols=[self.offered], open_timeout=2)
                    break
                except OSError:
                    if time.monotonic() > deadline:
                        raise
                    time.sleep(0.05)
            with ws:
                self.subprotocol = ws.subprotocol
                while not self.stop.is_set():
                    try:
                        frame = ws.recv(timeout=0.2)
                    except TimeoutError:
                        continue
                    except ConnectionClosed:    # the server ends with the run
                        return
                    if isinstance(frame, str):
                        msg = json.loads(frame)
                        if msg.get('op') == 'advertise':
                            for ch in msg['channels']:
                                if ch['topic'] == self.topic and self.channel is None:
                                    self.channel = ch
                                    ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                                        {'id': 1, 'channelId': ch['id']}]}))
                    elif frame[0] == 0x01:          # message data
                        sub = int.from_bytes(frame[1:5], 'little')
                        stamp = int.from_bytes(frame[5:13], 'little')
                        self.got.append((sub, stamp, bytes(frame[13:])))
        except Exception as exc:            # reported by the test
            self.error = exc


def foxglove_clients(port: int, specs: list):
    """Foxglove's own clients (test/foxglove_client/clients.js), started now, one Node process;
    None where Node or the library is missing (outside CI)."""
    node = shutil.which('node')
    if node is None or not (CLIENTS / 'node_modules' / '@foxglove' / 'ws-protocol').is_dir():
        if REQUIRE_NODE:
            pytest.fail('Node or test/foxglove_client/node_modules missing (./run-tests installs '
                        'it with npm ci)')
        return None
    from trms_common.lifetime import die_with_parent
    parent = os.getpid()
    return subprocess.Popen([node, str(CLIENTS / 'clients.js'), str(port), json.dumps(specs)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: die_with_parent(parent))


def test_foxglove_clients_see_the_runs_messages_as_the_bag_has_them(tmp_path):
    port = free_port()
    client = Client(port, '/trms/measurement', 'foxglove.websocket.v1')
    client.start()
    # Foxglove's own: on each subprotocol 3 clients retrying before the server is up, 1 joining
    # once those have had messages for a second
    specs = [{'subprotocol': sp, 'join': join} for sp in SUBPROTOCOLS
             for join in ('wait',) * 3 + ('mid',)]
    node = foxglove_clients(port, specs)
    # realtime: the run takes its 5 s whatever the machine's load, and the waiting clients
    # are in well before sample 0 (the recorder, which serves the view, starts first)
    scn = load_scenario('case43_step', duration=5.0)
    try:
        _, codes, wall = run_scenario_graph(scn, tmp_path, mode='realtime', live=port)
    finally:
        client.stop.set()
        if node is not None:
            try:
                out, err = node.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                node.kill()
                out, err = node.communicate()
    client.join(10)
    assert client.error is None, client.error
    assert set(codes.values()) == {0}
    assert client.subprotocol == 'foxglove.websocket.v1'
    ch = client.channel
    assert (ch['encoding'], ch['schemaName'], ch['schemaEncoding']) == ('cdr', JS, 'ros2msg')
    got = client.got
    assert got and {sub for sub, _, _ in got} == {1}
    # decimated for display: at most 30 a second (of the run's wall time) and topic
    assert len(got) <= 30 * wall + 5
    # every message is the bag's own, byte for byte, and decodes to the bag's values
    bag = read_bag(tmp_path / 'bag')
    recorded = {raw: k for k, (_, raw) in enumerate(bag.messages['/trms/measurement'])}
    ts = typestore()
    stamps, angles = bag.table('/trms/measurement', lambda m: (m.position[0], m.position[1]))
    for _, _, raw in got:
        assert raw in recorded
        msg = ts.deserialize_cdr(raw, JS)
        k = recorded[raw]
        assert list(msg.name) == ['pitch', 'yaw']
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamps[k]
        assert np.array_equal(msg.position[:2], angles[k])
    # they span the run, not only its start
    ks = sorted(recorded[raw] for _, _, raw in got)
    assert ks[-1] - ks[0] > 0.5 * bag.count('/trms/measurement')
    if node is None:
        pytest.skip('Node or @foxglove/ws-protocol missing: Foxglove\'s own clients not run')
    check_foxglove_clients(node.returncode, out, err, specs, bag)


def check_foxglove_clients(code, out, err, specs, bag):
    """Every client connected on the subprotocol it offered, was sent no status, and got
    messages of every topic that publishes: a waiting client every topic of the bag, a client
    that joined mid-run every topic that still publishes in the run's last half second."""
    assert code == 0, err
    results = [json.loads(line) for line in out.splitlines()]
    assert len(results) == len(specs)
    published = {t for t in bag.messages if bag.count(t)}
    end = max(bag.messages[t][-1][0] for t in published)
    lasting = {t for t in published if bag.messages[t][-1][0] > end - 500_000_000}
    assert '/trms/measurement' in lasting and '/trms/controller/state' in lasting
    for r in results:
        assert 'error' not in r, r
        assert r['subprotocol'] == r['subprotocol_offered'], r
        assert r['statuses'] == [], r
        assert set(r['advertised']) >= published, r
        got = {t for t, n in r['counts'].items() if n > 0}
        want = published if r['join'] == 'wait' else lasting
        assert sorted(want - got) == [], r


def layout_paths(node):
    if isinstance(node, dict):
        if 'value' in node and isinstance(node['value'], str):
            yield node['value']
        for v in node.values():
            yield from layout_paths(v)
    elif isinstance(node, list):
        for v in node:
            yield from layout_paths(v)


def resolve(msg, path: str):
    """The value a Foxglove message path (fields and indices) names in ``msg``."""
    import re
    for name, index in re.findall(r'\.(\w+)|\[(\d+)\]', path):
        msg = getattr(msg, name) if name else msg[int(index)]
    return msg


def test_the_shipped_foxglove_layout_is_generated_and_names_real_fields(tmp_path):
    import importlib.util
    from pathlib import Path
    from trms_common.ros_messages import TOPICS
    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location('layout', root / 'tools' / 'foxglove_layout.py')
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    shipped = (root / 'config' / 'foxglove' / 'trms.json').read_text()
    assert shipped == gen.text(), 'config/foxglove/trms.json: run tools/foxglove_layout.py'
    # every plotted path resolves to a number on a recorded run's messages
    scn = load_scenario('case43_step', duration=0.3)
    scn.controller['source'] = 'observer'       # so that /trms/state/estimate is published
    run_scenario_graph(scn, tmp_path)
    bag = read_bag(tmp_path / 'bag')
    paths = list(layout_paths(json.loads(shipped)))
    assert len(paths) == 14
    for path in paths:
        topic = max((t for t in TOPICS if path.startswith(t + '.')), key=len)
        msg = bag.decoded(topic)[-1]
        assert np.isfinite(float(resolve(msg, path[len(topic):]))), path
    # the controller's state: the layout's labels are the data's own (MultiArray dim labels)
    state = bag.decoded('/trms/controller/state')[-1]
    labels = [d.label for d in state.layout.dim]
    for series in json.loads(shipped)['content']['items'][1]['content']['items'][1][
            'content']['config']['paths']:
        i = int(series['value'].split('[')[1].rstrip(']'))
        assert labels[i] == series['label'].replace(' ', '_')
