"""The spinner's slack tasks on a driven clock: in a process with a realtime sampler, a slack
task (the recorder's take, a reference on a timer) never runs between a sample and its reply,
is told the deadline of the next sample, keeps its period, and waits one period at most when
no reply comes; without a sampler it stays on its own timer."""
import pytest

from trms_common import ros_spinner as spinning, slack
from trms_common.slack import SLACK_MARGIN_NS, slack_task
from trms_common.ros_spinner import Spinner

MS = 1_000_000


class Clock:
    def __init__(self):
        self.now = 0

    def __call__(self):
        return self.now


class Node:
    """What slack_task needs of a node: timers."""

    def __init__(self):
        self.timers, self.destroyed = [], []

    def create_timer(self, period, callback):
        self.timers.append((period, callback))
        return len(self.timers)

    def destroy_timer(self, timer):
        self.destroyed.append(timer)


class Sampler:
    """A plant-like sampler on a 1 ms grid; its reply comes ``reply_ns`` after each sample
    (None: never)."""

    def __init__(self, clock, reply_ns):
        self.clock, self.reply_ns = clock, reply_ns
        self.next_sample_ns, self.awaiting_reply = 0, False
        self.samples, self.reply_at = [], None

    def sample(self):
        self.samples.append(self.clock.now)
        self.awaiting_reply = True
        self.reply_at = None if self.reply_ns is None else self.clock.now + self.reply_ns
        self.next_sample_ns += MS


class Executor:
    """Waits (the clock jumps) until the timeout or the sampler's reply, whichever first."""

    def __init__(self, clock, sampler):
        self.clock, self.sampler = clock, sampler

    def spin_once(self, timeout_sec):
        end = self.clock.now + int(round(timeout_sec * 1e9))
        s = self.sampler
        if s is not None and s.awaiting_reply and s.reply_at is not None and s.reply_at <= end:
            self.clock.now = max(self.clock.now, s.reply_at)
            s.awaiting_reply = False
        else:
            self.clock.now = end


@pytest.fixture
def clock(monkeypatch):
    c = Clock()
    monkeypatch.setattr(spinning.time, 'monotonic_ns', c)     # the time module: slack's too
    return c


def run(spinner, clock, until_ns):
    while clock.now < until_ns:
        spinner.spin_once(0.05)


def test_a_slack_task_runs_between_a_reply_and_the_next_sample(clock):
    sampler = Sampler(clock, reply_ns=300_000)
    node = Node()
    calls = []
    slack_task(node, 0.005, lambda deadline_ns=None: calls.append((clock.now, deadline_ns,
                                                                   sampler.awaiting_reply)))
    spinner = Spinner(Executor(clock, sampler), [sampler, node], stop=None)
    run(spinner, clock, 100 * MS)
    assert node.destroyed == [1]                 # its timer was replaced by the spinner
    assert len(sampler.samples) == 100
    assert sampler.samples == [k * MS for k in range(100)]     # no sample was delayed
    assert 19 <= len(calls) <= 20                # every 5 ms
    for t, deadline, awaiting in calls:
        assert not awaiting                      # never between a sample and its reply
        assert t % MS >= 300_000
        assert deadline == (t // MS + 1) * MS - SLACK_MARGIN_NS


def test_without_a_reply_a_slack_task_waits_one_period_at_most(clock):
    sampler = Sampler(clock, reply_ns=None)
    node = Node()
    calls = []
    slack_task(node, 0.005, lambda deadline_ns=None: calls.append(clock.now))
    spinner = Spinner(Executor(clock, sampler), [sampler, node], stop=None)
    run(spinner, clock, 100 * MS)
    assert 9 <= len(calls) <= 10                 # every other period of its own
    assert all(b - a <= 10 * MS for a, b in zip(calls, calls[1:]))


def test_without_a_sampler_a_slack_task_keeps_its_timer(clock):
    node = Node()
    slack_task(node, 0.005, lambda deadline_ns=None: None)
    spinner = Spinner(Executor(clock, None), [node], stop=None)
    run(spinner, clock, 20 * MS)
    assert spinner.slack == [] and node.destroyed == []


def test_a_costly_slack_task_waits_for_a_slack_long_enough_then_runs_at_a_reply(clock):
    node = Node()
    calls = []
    slack_task(node, 1.0, lambda deadline_ns=None: calls.append(clock.now), cost_s=600e-6)
    # a reply at 0.3 ms leaves 0.65 ms before the next sample's margin: room for 0.6 ms
    early = Sampler(clock, reply_ns=300_000)
    run(Spinner(Executor(clock, early), [early, node], stop=None), clock, 3500 * MS)
    assert len(calls) == 3 and all(t % MS == 300_000 for t in calls)
    # a reply at 0.5 ms leaves 0.45 ms: it waits, and runs anyway at the first reply after
    # it has waited SLACK_WAIT_NS, never in the last part of a period nor before a reply
    calls.clear()
    node2 = Node()
    slack_task(node2, 1.0, lambda deadline_ns=None: calls.append(clock.now), cost_s=600e-6)
    clock.now = 0
    late = Sampler(clock, reply_ns=500_000)
    run(Spinner(Executor(clock, late), [late, node2], stop=None), clock, 3500 * MS)
    wait = slack.SLACK_WAIT_NS
    assert len(calls) == 3
    for k, t in enumerate(calls, start=1):
        assert t % MS == 500_000 and k * 1000 * MS + wait <= t <= k * 1000 * MS + wait + MS


class DeferringSampler(Sampler):
    """A sampler whose sample defers work with in_slack, as a node's callback on the control
    path defers its diagnostics."""

    def __init__(self, clock, reply_ns, node):
        super().__init__(clock, reply_ns)
        self.node, self.done_at = node, []

    def sample(self):
        super().sample()
        k = len(self.samples) - 1
        slack.in_slack(self.node, lambda: self.done_at.append((k, self.clock.now,
                                                               self.awaiting_reply)))


def test_deferred_work_runs_after_the_reply_in_a_process_with_a_sampler(clock):
    node = Node()
    sampler = DeferringSampler(clock, 300_000, node)
    spinner = Spinner(Executor(clock, sampler), [sampler, node], stop=None)
    run(spinner, clock, 20 * MS)
    assert len(sampler.done_at) >= 19
    for k, t, awaiting in sampler.done_at:
        assert not awaiting and k * MS + 300_000 <= t < (k + 1) * MS


def test_deferred_work_runs_at_once_without_a_sampler_and_is_flushed_at_the_end(clock,
                                                                                monkeypatch):
    monkeypatch.setattr(spinning.rclpy, 'ok', lambda context=None: True)   # a live context
    calls = []
    node = Node()
    slack.in_slack(node, lambda: calls.append('now'))    # no spinner: at once
    assert calls == ['now']
    sampler = Sampler(clock, reply_ns=None)                      # never replies
    spinner = Spinner(Executor(clock, sampler), [sampler, node], stop=None)
    slack.in_slack(node, lambda: calls.append('queued'))
    run(spinner, clock, 5 * MS)
    assert calls == ['now']                                      # busy all along: waits
    spinner.stop = True                                          # run() ends, and flushes
    spinner.run()
    assert calls == ['now', 'queued']
    slack.in_slack(node, lambda: calls.append('after shutdown'))
    monkeypatch.setattr(spinning.rclpy, 'ok', lambda context=None: False)
    spinner.run()                                                # a dead context: dropped
    assert calls == ['now', 'queued']


def test_a_task_with_a_slack_period_runs_that_often_under_a_sampler(clock):
    sampler = Sampler(clock, reply_ns=300_000)
    node = Node()
    calls = []
    slack_task(node, 0.005, lambda deadline_ns=None: calls.append(clock.now),
               slack_period_s=0.001)
    assert node.timers[0][0] == 0.005            # its own timer: the period it was given
    spinner = Spinner(Executor(clock, sampler), [sampler, node], stop=None)
    run(spinner, clock, 50 * MS)
    assert 48 <= len(calls) <= 50                # once per sample, in each slack
    assert all(t % MS >= 300_000 for t in calls)
