"""The live view's Foxglove server in a process of its own, fed through a pipe.

The process that forwards the messages (the recorder, in a realtime container beside the 1 kHz
loop) must not share its interpreter's lock with the server's threads: measured in a realtime
container, a server on threads of the recorder's process took the loop's on-time share from
99.2-99.6 % to 97.2-97.7 % (p99 latency 0.5-0.9 ms to 2.0-2.4 ms). So
:class:`ServerProcess` starts ``python -m trms_analysis.live_server`` (a
:class:`~trms_analysis.foxglove_ws.FoxgloveServer` on the main thread's behalf) and writes
each channel and each forwarded message to its stdin, without ever waiting: the pipe is
non-blocking, what it cannot take yet stays in a buffer for the next write, and beyond
``MAX_PENDING`` bytes new messages are dropped (counted in :attr:`ServerProcess.dropped`), never
a channel. The child reports its port on stdout, ends when its stdin closes (the parent
closes it, or dies: the kernel also sends it SIGTERM then), and runs at normal priority
whatever its parent's.

Frames on the pipe: one byte of kind, a little-endian uint32 length, the body: ``C`` a
channel (JSON: id, topic, encoding, schemaName, schema, schemaEncoding), ``M`` a message
(uint32 channel id, uint64 log time, the payload).
"""
from __future__ import annotations

import json
import os
import select
import signal
import struct
import subprocess
import sys

_HEAD = struct.Struct('<cI')
_MSG = struct.Struct('<IQ')
MAX_PENDING = 1 << 20           # bytes waiting for the pipe, beyond which messages are dropped
START_TIMEOUT_S = 20.0


class ServerProcess:
    """A Foxglove WebSocket server in a child process: :meth:`add_channel`, :meth:`log`,
    :meth:`close` and :attr:`port`, as :class:`~trms_analysis.foxglove_ws.FoxgloveServer`.

    Raises
    ------
    RuntimeError
        If the server does not start (the port taken, say), with the child's reason.
    """

    def __init__(self, host: str = '127.0.0.1', port: int = 8765, name: str = 'trms'):
        env = dict(os.environ, TRMS_PARENT_PID=str(os.getpid()))
        self.proc = subprocess.Popen(
            [sys.executable, '-m', 'trms_analysis.live_server', host, str(port), name],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
        self.port = self._read_port()
        self._fd = self.proc.stdin.fileno()
        os.set_blocking(self._fd, False)
        self._pending = bytearray()
        self._ids = 0
        self.dropped = 0

    def _read_port(self) -> int:
        out = self.proc.stdout
        ready, _, _ = select.select([out], [], [], START_TIMEOUT_S)
        line = out.readline().decode().strip() if ready else ''
        if not line.isdigit():
            self.proc.kill()
            err = self.proc.communicate(timeout=5)[1].decode(errors='replace').strip()
            raise RuntimeError('the live view\'s server did not start: '
                               + (err.splitlines()[-1] if err else 'no port within '
                                  f'{START_TIMEOUT_S:g} s'))
        return int(line)

    def add_channel(self, topic: str, encoding: str, schema_name: str, schema: str,
                    schema_encoding: str) -> int:
        """Advertise a channel; its id."""
        self._ids += 1
        body = json.dumps({'id': self._ids, 'topic': topic, 'encoding': encoding,
                           'schemaName': schema_name, 'schema': schema,
                           'schemaEncoding': schema_encoding}).encode()
        self._send(_HEAD.pack(b'C', len(body)) + body, control=True)
        return self._ids

    def log(self, channel: int, data: bytes, time_ns: int) -> None:
        """``data`` of ``channel`` to the subscribed clients (through the child)."""
        self._send(_HEAD.pack(b'M', _MSG.size + len(data)) + _MSG.pack(channel, time_ns) + data)

    def _send(self, frame: bytes, control: bool = False) -> None:
        if not control and len(self._pending) > MAX_PENDING:
            self.dropped += 1
        else:
            self._pending += frame
        try:
            n = os.write(self._fd, self._pending)
        except BlockingIOError:
            return
        except BrokenPipeError:         # the child is gone: nothing more to send
            self._pending.clear()
            return
        del self._pending[:n]

    def close(self) -> None:
        """Close the pipe (the child stops its server and exits) and wait for it."""
        try:
            os.set_blocking(self._fd, True)
            if self._pending:
                os.write(self._fd, self._pending)
        except OSError:
            pass
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.proc.stdout.close()
        self.proc.stderr.close()


def _read_exact(f, n: int) -> bytes:
    data = f.read(n)
    return data if data is not None and len(data) == n else b''


def serve(host: str, port: int, name: str, stdin, stdout) -> int:
    """The child's work: a server on ``host:port``, its port on ``stdout``, then the frames of
    ``stdin`` until it closes; the exit code."""
    from .foxglove_ws import FoxgloveServer
    try:
        server = FoxgloveServer(host, port, name)
    except OSError as exc:
        print(f'live view: cannot listen on {host}:{port}: {exc.strerror or exc}',
              file=sys.stderr)
        return 1
    stdout.write(f'{server.port}\n')
    stdout.flush()
    try:
        while True:
            head = _read_exact(stdin, _HEAD.size)
            if not head:
                return 0
            kind, size = _HEAD.unpack(head)
            body = _read_exact(stdin, size)
            if len(body) != size:
                return 0
            if kind == b'M':
                channel, time_ns = _MSG.unpack_from(body)
                server.log(channel, body[_MSG.size:], time_ns)
            elif kind == b'C':
                ch = json.loads(body)
                server.add_channel(ch['topic'], ch['encoding'], ch['schemaName'], ch['schema'],
                                   ch['schemaEncoding'], cid=ch['id'])
    finally:
        server.close()


def main(argv=None) -> int:
    """``python -m trms_analysis.live_server HOST PORT NAME`` (started by ServerProcess)."""
    from trms_common.lifetime import die_with_parent
    host, port, name = (argv if argv is not None else sys.argv[1:])[:3]
    if not die_with_parent():
        return 0
    try:                    # normal priority, whatever the recorder's process runs at
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (AttributeError, OSError):
        pass
    signal.signal(signal.SIGINT, signal.SIG_IGN)     # the parent's Ctrl-C: it closes the pipe
    return serve(host, int(port), name, sys.stdin.buffer, sys.stdout)


if __name__ == '__main__':
    raise SystemExit(main())
