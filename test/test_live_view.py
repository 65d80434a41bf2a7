"""The live view: a Foxglove WebSocket client (the websockets package, the Foxglove
subprotocol) subscribes to /trms/measurement during a run and decodes JointState messages that
are the bag's own."""
import json
import socket
import threading
import time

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


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class Client(threading.Thread):
    """Subscribes to ``topic`` as soon as it is advertised; keeps every message it gets."""

    def __init__(self, port: int, topic: str):
        super().__init__(daemon=True)
        self.port, self.topic = port, topic
        self.channel, self.got, self.stop, self.error = None, [], threading.Event(), None
        self.subprotocol = None

    def run(self):
        try:
            deadline = time.monotonic() + 60
            while True:         # the server comes up with the recorder
                try:
                    ws = connect(f'ws://127.0.0.1:{self.port}',
                                 subprotocols=['foxglove.sdk.v1'], open_timeout=2)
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


def test_a_foxglove_client_sees_the_runs_measurements_as_the_bag_has_them(tmp_path):
    port = free_port()
    client = Client(port, '/trms/measurement')
    client.start()
    # realtime: the run takes its 4 s whatever the machine's load, and the client is in well
    # before sample 0 (the recorder, which serves the view, starts first)
    scn = load_scenario('case43_step', duration=4.0)
    _, codes, wall = run_scenario_graph(scn, tmp_path, mode='realtime', live=port)
    client.stop.set()
    client.join(10)
    assert client.error is None, client.error
    assert set(codes.values()) == {0}
    assert client.subprotocol == 'foxglove.sdk.v1'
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
