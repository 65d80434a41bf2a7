"""Work that need not run at an exact instant, in a realtime process's slack: between the
reply to a sample and the next sample (:class:`~trms_common.ros_spinner.Spinner` runs it).
"""
from __future__ import annotations

import time
from typing import Callable


SLACK_MARGIN_NS = 50_000   # a slack task is asked to end this long before the next sample


DEFERRED_COST_S = 200e-6   # what in_slack's work may take (a node's diagnostics: 0.1-0.2 ms)


SLACK_WAIT_NS = 100_000_000  # work waiting for slack that long runs at the next reply anyway


class SlackTask:
    """Periodic work that need not run at an exact instant (the recorder's take, a reference
    on a timer): on a timer of its own, unless the process has a realtime sampler; there the
    :class:`Spinner` runs it in the sampler's slack, between the reply to a sample and the
    next sample, so that it never sits between a sample and the command that answers it.
    Deferred at most one period. ``callback(deadline_ns)``: from the spinner, the monotonic ns
    by which it should return (the next sample, less a margin); from its timer, no argument:
    a callback takes ``deadline_ns=None``. ``slack_period_s``: its period once the spinner
    runs it (default: ``period_s``), for work that is cheaper in small pieces there (a slack
    can be shorter than a large piece)."""

    def __init__(self, node, period_s: float, callback: Callable[[], None],
                 cost_s: float = 0.0, slack_period_s: float | None = None):
        self.node, self.period_ns = node, max(1, int(round(period_s * 1e9)))
        if slack_period_s is not None:
            self.slack_period_ns = max(1, int(round(slack_period_s * 1e9)))
        else:
            self.slack_period_ns = self.period_ns
        self.callback = callback
        self.cost_ns = int(cost_s * 1e9)    # run only when this much slack is left
        self.timer = node.create_timer(period_s, callback)
        self.due_ns = None


def slack_task(node, period_s: float, callback: Callable[[], None],
               cost_s: float = 0.0, slack_period_s: float | None = None) -> SlackTask:
    """Run ``callback`` every ``period_s`` (see :class:`SlackTask`); kept in
    ``node.slack_tasks``, where the spinner of the node's process finds it. ``cost_s``: what
    one call may take; in a realtime process it waits for a slack that long (a callback that
    cannot stop at its deadline, such as a diagnostics message), SLACK_WAIT_NS at most.
    ``slack_period_s``: the period there instead of ``period_s``."""
    task = SlackTask(node, period_s, callback, cost_s, slack_period_s)
    if not hasattr(node, 'slack_tasks'):
        node.slack_tasks = []
    node.slack_tasks.append(task)
    return task


def in_slack(node, fn: Callable[[], None], cost_s: float = DEFERRED_COST_S) -> None:
    """Call ``fn`` now, or, in a process whose spinner has a realtime sampler, in the
    sampler's next slack with ``cost_s`` left (after the command that answers the sample in
    flight, before the next sample). For work a callback on the control path does now and
    then that the next command need not wait for, such as a node's diagnostics every second.
    The spinner runs what is still queued when it ends."""
    queue = getattr(node, 'slack_queue', None)
    if queue is None:
        fn()
    else:
        queue.append((int(cost_s * 1e9), time.monotonic_ns(), fn))


def slack_fits(cost_ns: int, waiting_since_ns: int, left_ns: float, fresh: bool, now: int) -> bool:
    """Whether slack work of ``cost_ns`` may run now: it fits in what is left of the period, or
    this is the first look after a reply and it has waited SLACK_WAIT_NS."""
    return cost_ns <= left_ns or (fresh and now - waiting_since_ns >= SLACK_WAIT_NS)
