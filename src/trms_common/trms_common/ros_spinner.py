"""The loop of a node process: one executor in the calling thread, the realtime sampler's
deadlines, the slack tasks between them, the process's bus, and the ending (linger,
drain).
"""
from __future__ import annotations

import collections
import math
import os
import time

import rclpy
from rclpy.duration import Duration

from .node_bus import LocalBus
from .slack import SLACK_MARGIN_NS, slack_fits


POLL_S = 0.05         # longest wait in the executor: how soon a stop or a finish is seen


CHECK_NS = 5_000_000  # how often the spinner asks whether to go on


LINGER_S = 0.3


SETTLE_S = 0.03     # after the last acknowledgement: in-process subscribers take theirs


DRAIN_IDLE_S = 0.3


DRAIN_MAX_S = 1.0     # a graph still publishing never goes idle: stop draining after this


# While the process's bus has deliveries queued (a lockstep chain never stops), the executor
# still gets a turn this often: its timers, services and messages from other processes.
BUS_POLL_NS = 500_000


class Spinner:
    """Spin ``nodes`` on one executor in the calling thread, until a stop request, a failed
    node, or every node that can finish (a ``done`` attribute) has finished.

    A node with ``next_sample_ns`` (monotonic ns of its next realtime sample, or None),
    ``sample()`` and ``awaiting_reply`` (True from a sample until the command that answers it)
    is a sampler (the realtime plant): the spinner waits in the executor until that instant at
    most, then calls ``sample()``. So a sample, the callbacks it sets off in the other nodes of
    the process and the command that comes back all run on one thread: no second Python thread
    fights the executor for the GIL. In a process with a sampler, the nodes' slack tasks
    (:func:`slack_task`) run here, while no sampler awaits its reply, instead of on their
    timers.
    """

    def __init__(self, executor, nodes, stop, context=None):
        self.executor, self.nodes, self.stop, self.context = executor, list(nodes), stop, context
        self.samplers = [n for n in self.nodes if hasattr(n, 'next_sample_ns')]
        # The nodes' lists themselves: a node may add a task later (the reference, at its
        # first measurement).
        self.slack = ([n.__dict__.setdefault('slack_tasks', []) for n in self.nodes]
                      if self.samplers else [])
        # in_slack's queue, one for the process: only a process with a sampler has slack to
        # wait for
        self.queue, self.was_busy = collections.deque(), False
        if self.samplers:
            for n in self.nodes:
                n.slack_queue = self.queue
        # Nodes that end by themselves: ``done`` False until they have; None (or no ``done``):
        # a node without an end of its own (a reference without a duration), which does not
        # keep the process alive. No such node at all: the process runs until stopped.
        self.finishing = [n for n in self.nodes if getattr(n, 'done', None) is not None]
        # The process's bus (trms_common.node_bus): the nodes' messages to one another
        # without the middleware, unless TRMS_LOCAL_BUS=0.
        self.local_publishers = [p for n in self.nodes
                                 for p in n.__dict__.get('local_publishers', ())]
        self.bus = None
        if self.local_publishers and os.environ.get('TRMS_LOCAL_BUS', '1') != '0':
            self.bus = LocalBus(self.nodes)
            for p in self.local_publishers:
                p.bus = self.bus
        self.poll_at = 0

    def ok(self) -> bool:
        """Whether to go on: the context is up and no stop was asked."""
        return rclpy.ok(context=self.context) and not self.stop

    def finished(self) -> bool:
        """Whether every node that ends by itself has, or one gave up."""
        if any(getattr(n, 'exit_code', 0) for n in self.finishing):
            return True                 # a node gave up (e.g. its start gate timed out)
        return bool(self.finishing) and all(n.done for n in self.finishing)

    def spin_once(self, timeout: float, sample: bool = True) -> None:
        """One step: a sample that is due, else a slack task that may run, else the
        executor's next event (waiting ``timeout`` at most, and no later than either)."""
        now = time.monotonic_ns()
        busy, deadline = False, None
        if sample:
            for s in self.samplers:
                due = s.next_sample_ns
                if due is not None:
                    if due <= now:
                        s.sample()
                        return
                    timeout = min(timeout, (due - now) * 1e-9)
                    busy = busy or s.awaiting_reply
                    deadline = due if deadline is None else min(deadline, due)
        bus = self.bus
        if bus is not None and bus.queue:
            if now < self.poll_at:      # until the executor's turn, or a sample is due
                bus.drain_until(self.poll_at if deadline is None
                                else min(self.poll_at, deadline))
                return
            timeout = 0.0               # the executor's turn, then the bus again
        left = math.inf if deadline is None else deadline - SLACK_MARGIN_NS - now
        # The first look after a reply has the most slack this period will have: work that
        # has waited SLACK_WAIT_NS for enough of it runs then anyway.
        fresh, self.was_busy = self.was_busy and not busy, busy
        queue = self.queue
        if queue and not busy and slack_fits(queue[0][0], queue[0][1], left, fresh, now):
            queue.popleft()[2]()
            return
        for tasks in self.slack:
            for task in tasks:
                if task.timer is not None:          # adopted: from now on it runs here
                    task.node.destroy_timer(task.timer)
                    task.period_ns = task.slack_period_ns
                    task.timer, task.due_ns = None, now + task.period_ns
                # While a sample awaits its reply, a task waits, one period at most.
                run_at = task.due_ns + (task.period_ns if busy else 0)
                if run_at <= now and not slack_fits(task.cost_ns, run_at, left, fresh, now):
                    continue                        # too little slack: after the next reply
                if run_at <= now:
                    task.due_ns += task.period_ns
                    if task.due_ns <= now:          # fell behind: keep the period from here
                        task.due_ns = now + task.period_ns
                    task.callback(None if deadline is None else deadline - SLACK_MARGIN_NS)
                    return
                timeout = min(timeout, (run_at - now) * 1e-9)
        self.executor.spin_once(timeout_sec=timeout)
        self.poll_at = time.monotonic_ns() + BUS_POLL_NS

    def run(self) -> None:
        """Spin until finished or stopped, the bus detached afterwards."""
        try:
            self._run()
        finally:
            for p in self.local_publishers:     # after the spinner: through the middleware
                p.bus = None

    def _run(self) -> None:
        # Whether to go on is asked every CHECK_NS, not at every event: a lockstep step is a
        # dozen events, and the question costs a few microseconds.
        check_at = 0
        while True:
            now = time.monotonic_ns()
            if now >= check_at:
                if not self.ok() or self.finished():
                    break
                check_at = now + CHECK_NS
            self.spin_once(POLL_S)
        if self.bus is not None:
            self.bus.drain_all()
        while self.queue and rclpy.ok(context=self.context):   # in_slack's, still waiting
            self.queue.popleft()[2]()
        if self.stop:
            self.drain()
        elif self.ok():
            # Done by itself: spin until every reliable subscriber has the last messages
            # (acknowledged), LINGER_S at most, then a moment more for the callbacks of
            # subscribers in this process. In one process that is at once; a fixed wait was
            # 0.3 s of every lockstep run.
            end = time.monotonic() + LINGER_S
            pubs = [pub for n in self.nodes for pub in n.publishers]
            now = Duration()
            while self.ok() and time.monotonic() < end:
                self.spin_once(0.01, sample=False)
                if (all(pub.wait_for_all_acked(now) for pub in pubs)
                        and not (self.bus is not None and self.bus.queue)):
                    break
            settle = time.monotonic() + SETTLE_S
            while self.ok() and time.monotonic() < settle:
                self.spin_once(0.005, sample=False)

    def drain(self) -> None:
        """After a stop request: spin while a ``DRAIN_ON_STOP`` node (the recorder) still takes
        messages, until it has been idle for ``DRAIN_IDLE_S`` (``DRAIN_MAX_S`` at most)."""
        drains = [n for n in self.nodes if getattr(n, 'DRAIN_ON_STOP', False)]
        if not drains:
            return
        last, idle_since = sum(n.activity for n in drains), time.monotonic()
        end = idle_since + DRAIN_MAX_S
        while (rclpy.ok(context=self.context) and time.monotonic() - idle_since < DRAIN_IDLE_S
               and time.monotonic() < end):
            self.spin_once(0.02, sample=False)
            now = sum(n.activity for n in drains)
            if now != last:
                last, idle_since = now, time.monotonic()
