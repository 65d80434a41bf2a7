"""A Foxglove WebSocket server of the project's own: the protocol's data plane, both names.

Foxglove's WebSocket protocol (version 1) goes by two subprotocol names: ``foxglove.websocket.v1``
(the name of its specification, the default of Foxglove's ``@foxglove/ws-protocol`` client, what
Lichtblick and older Foxglove builds offer) and ``foxglove.sdk.v1`` (what the Foxglove SDK's
servers and current Foxglove builds speak). The messages are the same under both; this server
accepts whichever the client offers first, and refuses a client that offers neither (HTTP 400,
saying which it expects).

What it serves: ``serverInfo`` then one ``advertise`` of every channel on connecting, an
``advertise`` to every client when a channel is added, ``subscribe`` / ``unsubscribe``, and
message data (opcode 1: subscription id, log time, payload). No capability beyond that (no
client publishing, parameters, services or time).

No start-up race: the channel table and the set of clients change under one lock, and a client
enters the set and is sent the table in the same step, so every client is told of every
channel exactly once, before any message of it, whenever it connects. A subscription to a
channel that was never advertised (a client's error) is answered with a warning status.

Each client has a sender thread and a bounded queue: :meth:`FoxgloveServer.log`, called on the
forwarding thread (the recorder's), only appends to the queues of the clients subscribed and
never waits on a socket; a client that falls a queue's length behind loses its oldest
messages, counted in :attr:`Client.dropped`. Uses the ``websockets`` package (its threaded
server); no ROS import.
"""
from __future__ import annotations

import json
import struct
import threading
import time
from collections import deque

SUBPROTOCOLS = ('foxglove.websocket.v1', 'foxglove.sdk.v1')
OP_MESSAGE_DATA = 0x01
_HEADER = struct.Struct('<BIQ')       # opcode, subscription id, log time (ns)
LEVEL_INFO, LEVEL_WARNING, LEVEL_ERROR = 0, 1, 2


def select_subprotocol(offered, supported=SUBPROTOCOLS):
    """The first of the client's ``offered`` subprotocols that is ``supported``.

    Raises
    ------
    ValueError
        If the client offers none of them (the handshake is refused).
    """
    for name in offered:
        if name in supported:
            return name
    raise ValueError('Foxglove WebSocket: expected subprotocol ' + ' or '.join(supported) +
                     (f', the client offered {", ".join(offered)}' if offered else
                      ', the client offered none'))


def message_frame(subscription: int, time_ns: int, data: bytes) -> bytes:
    """A message data frame: opcode 1, ``subscription`` (uint32), ``time_ns`` (uint64), payload."""
    return _HEADER.pack(OP_MESSAGE_DATA, subscription, time_ns) + data


def server_info(name: str, session_id: str) -> str:
    """The ``serverInfo`` message: no optional capability."""
    return json.dumps({'op': 'serverInfo', 'name': name, 'capabilities': [],
                       'supportedEncodings': [], 'metadata': {}, 'sessionId': session_id})


def advertise(channels) -> str:
    """An ``advertise`` message of ``channels`` (dicts of id, topic, encoding, schemaName, schema,
    schemaEncoding)."""
    return json.dumps({'op': 'advertise', 'channels': list(channels)})


def status(level: int, message: str) -> str:
    """A ``status`` message (level 0 info, 1 warning, 2 error)."""
    return json.dumps({'op': 'status', 'level': level, 'message': message})


class Client:
    """One connection: its subscriptions (channel id -> subscription id) and its send queue.

    Parameters
    ----------
    connection : websockets.sync.server.ServerConnection
        The open connection.
    backlog : int
        Queued frames beyond which the oldest message frame is dropped.
    """

    def __init__(self, connection, backlog: int):
        self.connection = connection
        self.subscriptions = {}         # channel id -> subscription id
        self.dropped = 0
        self._queue = deque()
        self._data = 0                  # message frames in the queue
        self._backlog = backlog
        self._ready = threading.Condition(threading.Lock())
        self._closed = False
        self.thread = threading.Thread(target=self._send_loop, daemon=True,
                                       name='foxglove-client')

    def send(self, frame, control: bool = False) -> None:
        """Queue ``frame``: a control message (text, ``control``) is never dropped; of message
        data (bytes), beyond the backlog, the oldest queued is."""
        with self._ready:
            if not control:
                if self._data >= self._backlog:
                    for i, queued in enumerate(self._queue):
                        if isinstance(queued, bytes):
                            del self._queue[i]
                            break
                    self.dropped += 1
                    self._data -= 1
                self._data += 1
            self._queue.append(frame)
            self._ready.notify()

    def close(self) -> None:
        """Stop the sender (queued frames are not sent) and close the connection."""
        with self._ready:
            self._closed = True
            self._ready.notify()
        self.connection.close()

    def _send_loop(self) -> None:
        from websockets.exceptions import ConnectionClosed
        while True:
            with self._ready:
                while not self._queue and not self._closed:
                    self._ready.wait()
                if self._closed:
                    return
                frame = self._queue.popleft()
                if isinstance(frame, bytes):
                    self._data -= 1
            try:
                self.connection.send(frame)
            except ConnectionClosed:
                return


class FoxgloveServer:
    """A Foxglove WebSocket server on ``host:port`` (0: any free port, :attr:`port` says which).

    Parameters
    ----------
    host, port : str, int
        Where to listen.
    name : str
        The server's name in ``serverInfo``.
    backlog : int
        Message frames queued per client before the oldest is dropped.
    """

    def __init__(self, host: str = '127.0.0.1', port: int = 8765, name: str = 'trms',
                 backlog: int = 1024):
        from websockets.exceptions import NegotiationError
        from websockets.sync.server import serve

        def negotiate(connection, offered):
            try:
                return select_subprotocol(offered)
            except ValueError as exc:
                raise NegotiationError(str(exc)) from None

        self.name = name
        self.session_id = str(time.time_ns())
        self.backlog = backlog
        self._lock = threading.Lock()
        self._channels = {}             # id -> advertised dict
        self._clients = ()              # replaced, never changed in place (read without lock)
        self._server = serve(self._handle, host, port, select_subprotocol=negotiate,
                             compression=None)
        self.port = self._server.socket.getsockname()[1]
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True,
                                        name='foxglove-server')
        self._thread.start()

    @property
    def clients(self) -> tuple:
        """The connected clients."""
        return self._clients

    def add_channel(self, topic: str, encoding: str, schema_name: str, schema: str,
                    schema_encoding: str, cid: int | None = None) -> int:
        """Advertise a channel to every client, now and on connecting; its id (``cid``, or
        the next free one)."""
        with self._lock:
            if cid is None:
                cid = max(self._channels, default=0) + 1
            elif cid in self._channels:
                raise ValueError(f'channel id {cid} is taken')
            channel = {'id': cid, 'topic': topic, 'encoding': encoding,
                       'schemaName': schema_name, 'schema': schema,
                       'schemaEncoding': schema_encoding}
            self._channels[cid] = channel
            text = advertise([channel])
            for client in self._clients:
                client.send(text, control=True)
        return cid

    def log(self, channel: int, data: bytes, time_ns: int) -> int:
        """``data`` of ``channel`` to each client subscribed to it; how many."""
        sent = 0
        for client in self._clients:
            sub = client.subscriptions.get(channel)
            if sub is not None:
                client.send(message_frame(sub, time_ns, data))
                sent += 1
        return sent

    def close(self) -> None:
        """Stop listening and close every connection."""
        self._server.shutdown()
        with self._lock:
            clients, self._clients = self._clients, ()
        for client in clients:
            client.close()
        self._thread.join(5)

    def _handle(self, connection) -> None:
        """A connection's life: told of every channel, then its requests until it closes."""
        from websockets.exceptions import ConnectionClosed
        client = Client(connection, self.backlog)
        with self._lock:
            client.send(server_info(self.name, self.session_id), control=True)
            if self._channels:
                client.send(advertise(self._channels.values()), control=True)
            self._clients = self._clients + (client,)
        client.thread.start()
        try:
            for frame in connection:
                if isinstance(frame, str):
                    self._request(client, frame)
        except ConnectionClosed:
            pass
        finally:
            with self._lock:
                self._clients = tuple(c for c in self._clients if c is not client)
            client.close()
            client.thread.join(5)

    def _request(self, client: Client, text: str) -> None:
        """A client's JSON request: subscribe, unsubscribe; anything else is answered with a
        status saying it is not supported."""
        try:
            msg = json.loads(text)
            op = msg['op']
        except (ValueError, KeyError, TypeError):
            client.send(status(LEVEL_ERROR, f'not a JSON message with an op: {text[:80]}'),
                        control=True)
            return
        if op == 'subscribe':
            for sub in msg.get('subscriptions', ()):
                cid, sid = sub.get('channelId'), sub.get('id')
                with self._lock:
                    known = cid in self._channels
                if not known:
                    client.send(status(LEVEL_WARNING, f'Unknown channel ID: {cid}'),
                                control=True)
                elif cid in client.subscriptions:
                    client.send(status(LEVEL_ERROR, f'channel {cid} already subscribed'),
                                control=True)
                elif sid in client.subscriptions.values():
                    client.send(status(LEVEL_ERROR, f'subscription ID {sid} already in use'),
                                control=True)
                else:
                    subs = dict(client.subscriptions)
                    subs[cid] = sid
                    client.subscriptions = subs
        elif op == 'unsubscribe':
            gone = set(msg.get('subscriptionIds', ()))
            client.subscriptions = {c: s for c, s in client.subscriptions.items()
                                    if s not in gone}
        else:
            client.send(status(LEVEL_WARNING, f'{op}: not supported by this server'),
                        control=True)
