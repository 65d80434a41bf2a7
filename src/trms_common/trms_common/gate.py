"""Waiting for the graph: the realtime and lockstep sources' start gate, and a node in the
middle of the chain that subscribes to its inputs only once its outputs have readers.
"""
from __future__ import annotations

import time
from typing import Callable


class StartGate:
    """Sample 0 waits until the graph is connected: ``missing()`` (the peers still missing, as
    words) must stay empty for ``delay`` seconds; after ``timeout`` seconds (0: never)
    without that, the gate gives up.

    :meth:`poll` returns ``'open'`` (go), ``'wait'`` or ``'timeout'``. With a ``log``
    (``node.get_logger().info``), what the gate waits for is said when it changes and every
    ``REPORT_S`` seconds while it lasts, so a graph started by hand says what it lacks.
    """

    REPORT_S = 5.0

    def __init__(self, missing: Callable[[], list], delay: float, timeout: float,
                 log: Callable[[str], None] | None = None):
        self.missing, self.delay, self.timeout, self.log = missing, delay, timeout, log
        self.created = time.monotonic()
        self.since = None
        self.said, self.said_at = None, 0.0

    def poll(self, now: float | None = None) -> str:
        """'open', 'wait' or 'timeout' now (``now``: monotonic seconds), saying what is missing
        when that changes."""
        now = time.monotonic() if now is None else now
        missing = self.missing()
        if self.log is not None and (missing != self.said or now - self.said_at >= self.REPORT_S):
            if missing:
                self.log('waiting for ' + ', '.join(missing))
            elif self.said:
                self.log(f'graph connected; sample 0 in {self.delay:g} s')
            self.said, self.said_at = missing, now
        if not missing:
            if self.since is None:
                self.since = now
            if now - self.since >= self.delay:
                return 'open'
            return 'wait'
        self.since = None
        if self.timeout > 0 and now - self.created > self.timeout:
            return 'timeout'
        return 'wait'


def missing_peers(checks) -> list:
    """``[(what, have, want), ...]`` -> the words for those with ``have < want``, e.g.
    ``'/trms/command writers 0/1'``."""
    return [f'{what} {have}/{want}' for what, have, want in checks if have < want]


# -- peers found, not counted ------------------------------------------------------------------
# Every node announces its endpoints (trms_common.ros_ready): (kind, topic, matched), kind
# 'writer' (matched: the readers its writer is matched with) or 'reader' (the writers its reader
# is matched with). A source told which nodes it needs opens its gate when each of them has
# announced and every link among them (and itself) is matched from both ends.

def resolve_names(names, namespace: str) -> list:
    """Node names as fully qualified ones: a name without a leading ``/`` is in ``namespace``
    (``controller`` in ``/trms`` is ``/trms/controller``)."""
    ns = namespace.rstrip('/')
    return [n if n.startswith('/') else f'{ns}/{n}' for n in names]


def graph_missing(announced: dict, wanted, own: str) -> list:
    """What a graph of the ``wanted`` nodes (fully qualified names) and ``own`` lacks, as
    words: the wanted nodes not yet announced, then each endpoint of theirs (or ``own``'s)
    matched with fewer peers than those nodes have at the other end of its topic.

    ``announced``: node -> its endpoints, ``[(kind, topic, matched), ...]``. Endpoints of
    nodes not in the graph are not waited for, but count when matched (a matched count may
    exceed what is asked).
    """
    nodes = [own] + [n for n in wanted if n != own]
    missing = [f'node {n}' for n in nodes if n not in announced]
    if missing:
        return missing
    readers, writers = {}, {}
    for n in nodes:
        for kind, topic, _ in announced[n]:
            side = writers if kind == 'writer' else readers
            side[topic] = side.get(topic, 0) + 1
    for n in nodes:
        for kind, topic, matched in announced[n]:
            want = readers.get(topic, 0) if kind == 'writer' else writers.get(topic, 0)
            if matched < want:
                missing.append(f'{topic} {kind} of {n} ({matched} of {want} '
                               f'{"readers" if kind == "writer" else "writers"} matched)')
    return missing
