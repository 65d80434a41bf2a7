"""The live view's Foxglove WebSocket server, without a graph: either subprotocol name accepted
(the client's first choice), neither refused with the reason, every channel advertised once to
a client whatever the moment it connects, message frames as the protocol lays them out, an
unknown channel answered with a warning, a slow client losing its oldest messages only."""
import json
import struct
import threading
import time

import pytest
from websockets.exceptions import InvalidHandshake
from websockets.sync.client import connect

from trms_analysis.foxglove_ws import (Client, FoxgloveServer, message_frame,
                                       select_subprotocol, SUBPROTOCOLS)


def test_the_clients_first_supported_choice_is_taken_and_neither_is_refused():
    assert select_subprotocol(['x', 'foxglove.sdk.v1', 'foxglove.websocket.v1']) == \
        'foxglove.sdk.v1'
    assert select_subprotocol(['foxglove.websocket.v1']) == 'foxglove.websocket.v1'
    with pytest.raises(ValueError, match='expected subprotocol foxglove.websocket.v1 or '
                                         'foxglove.sdk.v1, the client offered x'):
        select_subprotocol(['x'])


def test_a_message_frame_is_opcode_subscription_time_payload():
    frame = message_frame(7, 123456789012, b'abc')
    assert frame[0] == 1
    assert struct.unpack('<IQ', frame[1:13]) == (7, 123456789012)
    assert frame[13:] == b'abc'


def texts(ws, n, timeout=5.0):
    """The next ``n`` JSON messages."""
    got = []
    end = time.monotonic() + timeout
    while len(got) < n:
        frame = ws.recv(timeout=max(0.01, end - time.monotonic()))
        if isinstance(frame, str):
            got.append(json.loads(frame))
    return got


@pytest.fixture
def server():
    s = FoxgloveServer('127.0.0.1', 0, name='test')
    yield s
    s.close()


@pytest.mark.parametrize('subprotocol', SUBPROTOCOLS)
def test_a_client_is_told_of_every_channel_once_and_gets_what_it_subscribed(server, subprotocol):
    a = server.add_channel('/a', 'cdr', 'std_msgs/msg/Bool', 'bool data', 'ros2msg')
    url = f'ws://127.0.0.1:{server.port}'
    with connect(url, subprotocols=[subprotocol]) as ws:
        assert ws.subprotocol == subprotocol
        info, adv = texts(ws, 2)
        assert info['op'] == 'serverInfo' and info['name'] == 'test'
        assert adv == {'op': 'advertise', 'channels': [
            {'id': a, 'topic': '/a', 'encoding': 'cdr', 'schemaName': 'std_msgs/msg/Bool',
             'schema': 'bool data', 'schemaEncoding': 'ros2msg'}]}
        b = server.add_channel('/b', 'cdr', 'std_msgs/msg/Bool', 'bool data', 'ros2msg')
        (adv_b,) = texts(ws, 1)
        assert [c['topic'] for c in adv_b['channels']] == ['/b']
        ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [{'id': 5, 'channelId': b},
                                                                 {'id': 6, 'channelId': 99}]}))
        (status,) = texts(ws, 1)
        assert status['level'] == 1 and status['message'] == 'Unknown channel ID: 99'
        end = time.monotonic() + 5
        while not server.clients or not server.clients[0].subscriptions:
            assert time.monotonic() < end
            time.sleep(0.01)
        assert server.log(a, b'not subscribed', 1) == 0
        assert server.log(b, b'\x00\x01', 42) == 1
        frame = ws.recv(timeout=5)
        assert frame == message_frame(5, 42, b'\x00\x01')


def test_a_client_offering_neither_name_is_refused_with_http_400(server):
    with pytest.raises(InvalidHandshake) as exc:
        connect(f'ws://127.0.0.1:{server.port}', subprotocols=['foxglove.websocket.v2'])
    assert '400' in str(exc.value)


def test_clients_connecting_while_channels_are_added_see_each_channel_exactly_once(server):
    """The start-up race: channels added on one thread while clients connect on others."""
    seen = []

    def client():
        with connect(f'ws://127.0.0.1:{server.port}', subprotocols=[SUBPROTOCOLS[0]]) as ws:
            ids = []
            end = time.monotonic() + 10
            while len(ids) < 40 and time.monotonic() < end:
                try:
                    msg = json.loads(ws.recv(timeout=0.5))
                except TimeoutError:
                    continue
                if msg['op'] == 'advertise':
                    ids += [c['id'] for c in msg['channels']]
            seen.append(ids)

    threads = [threading.Thread(target=client) for _ in range(6)]
    for i, t in enumerate(threads):
        t.start()
        for k in range(i * 40 // len(threads), (i + 1) * 40 // len(threads)):
            server.add_channel(f'/t{k}', 'cdr', 'std_msgs/msg/Bool', '', 'ros2msg')
    for t in threads:
        t.join(15)
    assert len(seen) == 6
    for ids in seen:
        assert sorted(ids) == list(range(1, 41))


class _Blocked:
    """A connection whose send never returns until released (a client that stopped reading)."""

    def __init__(self):
        self.release = threading.Event()
        self.sent = []

    def send(self, frame):
        self.release.wait(5)
        self.sent.append(frame)

    def close(self):
        self.release.set()


def test_a_client_that_falls_behind_loses_its_oldest_messages_never_control_ones():
    conn = _Blocked()
    c = Client(conn, backlog=3)
    c.thread.start()
    c.send('advertise', control=True)
    time.sleep(0.1)                  # the sender holds 'advertise', blocked in send()
    for k in range(6):
        c.send(bytes([k]))
    c.send('status', control=True)
    c.send(bytes([6]))               # the status stays; the oldest message goes
    assert c.dropped == 4            # 7 messages into a backlog of 3: 0..3 went
    conn.release.set()
    end = time.monotonic() + 5
    while len(conn.sent) < 5 and time.monotonic() < end:
        time.sleep(0.01)
    assert conn.sent == ['advertise', bytes([4]), bytes([5]), 'status', bytes([6])]
    c.close()


def test_the_server_in_a_process_of_its_own_forwards_and_ends_with_its_pipe():
    from trms_analysis.live_server import ServerProcess
    proc = ServerProcess('127.0.0.1', 0, 'child')
    try:
        a = proc.add_channel('/a', 'cdr', 'std_msgs/msg/Bool', 'bool data', 'ros2msg')
        with connect(f'ws://127.0.0.1:{proc.port}', subprotocols=[SUBPROTOCOLS[1]]) as ws:
            info, adv = texts(ws, 2)
            assert info['name'] == 'child' and adv['channels'][0]['id'] == a
            ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [{'id': 3, 'channelId': a}]}))
            end = time.monotonic() + 5
            while True:         # the subscription reaches the child some time after it is sent
                proc.log(a, b'\x00\x01', 7)
                try:
                    frame = ws.recv(timeout=0.05)
                    break
                except TimeoutError:
                    assert time.monotonic() < end
            assert frame == message_frame(3, 7, b'\x00\x01')
    finally:
        proc.close()
    assert proc.proc.returncode == 0


def test_a_taken_port_is_a_clear_error_from_the_child(server):
    from trms_analysis.live_server import ServerProcess
    with pytest.raises(RuntimeError, match=f'did not start: live view: cannot listen on '
                                           f'127.0.0.1:{server.port}'):
        ServerProcess('127.0.0.1', server.port)
