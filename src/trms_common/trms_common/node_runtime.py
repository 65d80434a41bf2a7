"""What every TRMS node's ``main()`` shares: the Jazzy entry-point pattern and diagnostics.

- :func:`run_node` initialises rclpy, builds the node, spins it until it says it is done or the
  process is told to stop (SIGINT/SIGTERM, or its launcher dying: ``trms_common.lifetime``),
  and shuts down cleanly: a stop is never a failure exit code. A configuration error at
  start-up (bad parameter value, unreadable params file) is one line on stderr and exit code 2,
  never a traceback.
- :func:`diagnostic_status` builds one ``diagnostic_msgs/DiagnosticStatus``.

The executor is rclpy's EventsExecutor driven by ``spin_once`` (its ``spin()`` busy-loops in
rclpy 7.1), falling back on the SingleThreadedExecutor when ``TRMS_EXECUTOR=single``.
"""
from __future__ import annotations

import collections
import faulthandler
import gc
import math
import os
import signal
import sys
import time
from typing import Callable

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from .config import ConfigError
from .lifetime import ExitBound, StopRequest, die_with_parent
from .node_bus import LocalBus
from .timing import raise_priority

EXIT_FAILED = 1
EXIT_CONFIG = 2
POLL_S = 0.05         # longest wait in the executor: how soon a stop or a finish is seen
CHECK_NS = 5_000_000  # how often the spinner asks whether to go on
LINGER_S = 0.3
SETTLE_S = 0.03     # after the last acknowledgement: in-process subscribers take theirs
SLACK_MARGIN_NS = 50_000   # a slack task is asked to end this long before the next sample
DEFERRED_COST_S = 200e-6   # what in_slack's work may take (a node's diagnostics: 0.1-0.2 ms)
SLACK_WAIT_NS = 100_000_000  # work waiting for slack that long runs at the next reply anyway
DRAIN_IDLE_S = 0.3
DRAIN_MAX_S = 1.0     # a graph still publishing never goes idle: stop draining after this
# Destroying the nodes and shutting rclpy down takes some 30 ms (three nodes); a process still
# in it this long after has met a middleware that does not return, and ends anyway
# (lifetime.ExitBound).
TEARDOWN_GRACE_S = 2.0
# While the process's bus has deliveries queued (a lockstep chain never stops), the executor
# still gets a turn this often: its timers, services and messages from other processes.
BUS_POLL_NS = 500_000
# Another Python thread of a node process (the recorder's disk sync) hands the GIL over within
# a tenth of a period, not CPython's default 5 ms, or a callback could wait that long for it.
GIL_SWITCH_S = 1e-4


# -- QoS profiles of the TRMS topics, one definition for every node ----------------------------
# Reliable, and a second of history at 1 kHz: a reliable writer can only resend what its
# history still holds, so a reader that lost a packet under load (shared-memory queues do
# overflow on a busy two-core machine) needs the writer to keep it long enough.
SENSOR_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST)
# What a node subscribes with where it does not pair every message by stamp (the plant's
# commands, realtime inputs): reliable, and a tenth of a second of backlog (a reader keeps up or
# the loop is lost anyway). Not deeper: Fast DDS walks a reader's history on every delivery, so
# a deep reader costs its publisher (docs/performance.md). Readers that pair by stamp (lockstep,
# replay) take SENSOR_QOS, as deep as the writers.
READER_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST)
# For realtime consumers that want the newest sample only (the controller): reliable, keep last 1.
LATEST_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST)
# For subscribers that watch rather than control (observers, recorders): a slow reader must
# not lose samples while it catches up, so its history holds a minute at 1 kHz.
MONITOR_QOS = QoSProfile(depth=60000, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)


def make_executor(context=None, kind: str | None = None):
    """The executor named by ``kind`` or ``$TRMS_EXECUTOR`` (``events``, the default, or
    ``single``)."""
    kind = kind or os.environ.get('TRMS_EXECUTOR', 'events')
    if kind == 'single':
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental.events_executor import EventsExecutor
    # Its constructor calls faulthandler.enable(), which needs a stderr with a file descriptor:
    # give it the process's own while it is built (a captured or notebook stderr has none).
    saved = sys.stderr
    try:
        sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        sys.stderr = sys.__stderr__
    try:
        return EventsExecutor(context=context)
    finally:
        sys.stderr = saved


def teardown(executor, nodes, context=None) -> None:
    """Take ``nodes`` off ``executor`` (None: none was made), destroy them, then shut
    ``context`` down: in this order.

    An executor holds a node's subscriptions and the event handlers of its publishers and
    subscriptions while it has the node, and ``destroy_node`` only marks what is held: those
    were destroyed afterwards by the executor's own destruction, after the context's shutdown,
    in no order, and Fast DDS was seen never to return from such a destruction (in CI, and
    here once in some 550 stops of seven node processes at once). Off the executor first,
    every entity is destroyed by ``destroy_node`` while the context is up.
    """
    try:
        if executor is not None:
            executor.shutdown()
    finally:
        try:
            for n in reversed(nodes):
                n.destroy_node()
        finally:
            shutdown_context(context)


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def shutdown_context(context=None) -> None:
    """``rclpy.try_shutdown`` that never fails a stop: a context shut down meanwhile (by an
    external shutdown) is what was wanted."""
    try:
        rclpy.try_shutdown(context=context)
    except RuntimeError:          # RCLError: rcl_shutdown already called on the given context
        pass


def _node_of(exc: BaseException, nodes) -> str | None:
    """The name of the node whose callback raised ``exc`` (from the traceback's frames)."""
    tb, found = exc.__traceback__, None
    while tb is not None:
        owner = tb.tb_frame.f_locals.get('self')
        for n in nodes:
            if owner is n:
                found = n.get_fully_qualified_name()
        tb = tb.tb_next
    return found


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


def _fits(cost_ns: int, waiting_since_ns: int, left_ns: float, fresh: bool, now: int) -> bool:
    """Whether slack work of ``cost_ns`` may run now: it fits in what is left of the period, or
    this is the first look after a reply and it has waited SLACK_WAIT_NS."""
    return cost_ns <= left_ns or (fresh and now - waiting_since_ns >= SLACK_WAIT_NS)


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
        return rclpy.ok(context=self.context) and not self.stop

    def finished(self) -> bool:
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
        if queue and not busy and _fits(queue[0][0], queue[0][1], left, fresh, now):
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
                if run_at <= now and not _fits(task.cost_ns, run_at, left, fresh, now):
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


def run_node(prog: str, factory: Callable, args=None) -> int:
    """Run the node built by ``factory()`` (Jazzy main pattern); return the exit code."""
    return run_nodes(prog, {prog: factory}, args)


def run_nodes(prog: str, factories: dict, args=None) -> int:
    """Build every node of ``factories`` (label -> factory) in this process, spin them on one
    executor (see :class:`Spinner`), and shut down cleanly; return the exit code.

    A node may define ``done`` (False until it has finished; the process ends when every node
    with a ``done`` that is not None has finished), ``exit_code``, and ``close()``, called
    before the node is destroyed. A node class with ``DRAIN_ON_STOP`` (the recorder) keeps
    taking messages after a stop request until idle. SIGINT and SIGTERM are stops: exit code 0
    (or a node's own ``exit_code``), never a failure. A node that fails at start-up or in a
    callback is named on stderr; the others are closed and the process exits non-zero.
    """
    sys.setswitchinterval(GIL_SWITCH_S)
    # `kill -USR1 PID` writes every thread's Python stack to the node's log: what a node that
    # does not stop is doing
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    stop = StopRequest().install()
    if not die_with_parent():
        return 0
    from rclpy.signals import SignalHandlerOptions
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # rclpy raises RCLError (a RuntimeError) for bad --ros-args
        msg = _one_line(exc)
        if 'params file' in msg:
            msg = 'cannot read the params file: ' + msg.split('Error:')[-1].split(', at ')[0]
        print(f'{prog}: error: {msg}', file=sys.stderr)
        return EXIT_CONFIG
    nodes = []
    code = 0
    executor = None
    where = lambda n: f'{n}: ' if len(factories) > 1 else ''   # noqa: E731
    try:
        for label, factory in factories.items():
            try:
                nodes.append(factory())
            except (ConfigError, ParameterException) as exc:
                raise ConfigError(f'{where(label)}{_one_line(exc)}') from None
        executor = make_executor()
        for n in nodes:
            executor.add_node(n)
        prio = max((getattr(n, 'rt_process_priority', 0) for n in nodes), default=0)
        if prio > 0:
            got = raise_priority(prio, whole_process=True)
            if got.startswith('normal ('):
                nodes[0].get_logger().warn(f'rt_process_priority {prio}: {got}')
        # What start-up built (modules, nodes) is never garbage: kept out of the collector's
        # way, a collection only walks what the loop allocates.
        gc.collect()
        gc.freeze()
        spinner = Spinner(executor, nodes, stop)
        try:
            spinner.run()
        except Exception as exc:
            name = _node_of(exc, nodes)
            if name is None or not rclpy.ok():
                raise
            print(f'{prog}: error: node {name} failed: {type(exc).__name__}: {_one_line(exc)}',
                  file=sys.stderr)
            code = EXIT_FAILED
        if not code:
            code = next((n.exit_code for n in nodes if getattr(n, 'exit_code', 0)), 0)
            failed = next((n for n in nodes if getattr(n, 'exit_code', 0)), None)
            if failed is not None and len(nodes) > 1:
                print(f'{prog}: node {failed.get_fully_qualified_name()} ended with exit code '
                      f'{code}', file=sys.stderr)
    except ConfigError as exc:
        print(f'{prog}: error: {_one_line(exc)}', file=sys.stderr)
        code = EXIT_CONFIG
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError as exc:
        # rclpy 7.1's EventsExecutor can raise from a callback that an external shutdown cut
        # short ("Unable to convert call argument ..."): a stop, not a failure. Anything while
        # the context is still up is a real error.
        if rclpy.ok():
            raise
        print(f'{prog}: stopped during a callback ({_one_line(exc)})', file=sys.stderr)
    finally:
        try:
            for n in reversed(nodes):
                close = getattr(n, 'close', None)
                if close is not None:
                    close()
        finally:
            # The nodes' own work is done (a bag finalized, a device told 0 V): what is left
            # is the middleware's, and the process ends within TEARDOWN_GRACE_S whatever it
            # does, with the run's exit code (1 if an exception is on its way out).
            failing = sys.exc_info()[0] is not None
            for stream in (sys.stdout, sys.stderr):     # an exit at the bound flushes nothing
                try:
                    stream.flush()
                except (AttributeError, OSError, ValueError):
                    pass
            bound = ExitBound(TEARDOWN_GRACE_S, EXIT_FAILED if failing else code)
            try:
                teardown(executor, nodes)
            finally:
                bound.cancel()
                stop.restore()
    return code


def declare_parameters(node, table) -> dict:
    """Declare the node's parameters from their one declaration (a tuple of
    :class:`trms_common.parameters.Param`) and return the values in force (the defaults
    overridden by ``--params-file`` or the container), each checked by its declaration.

    Each descriptor carries the description and unit, the accepted values in words
    (``additional_constraints``), the range when both bounds are finite, and ``read_only``
    unless the parameter is live, so ``ros2 param describe`` tells a user what it takes.
    Types stay dynamic (a YAML ``1000`` is a valid float): the declaration checks them.
    """
    values = {}
    for p in table:
        d = ParameterDescriptor(description=p.text(), additional_constraints=p.constraint(),
                                dynamic_typing=True)
        default = list(p.default) if p.kind is list else p.default
        # Declared open first, so a bad start-up value is refused in the declaration's words
        # (ConfigError naming it); then the full descriptor (range, read-only) applies.
        values[p.name] = p.check(node.declare_parameter(p.name, default, d).value)
        d = ParameterDescriptor(description=d.description, dynamic_typing=True,
                                additional_constraints=d.additional_constraints)
        if p.low is not None and p.high is not None:
            if p.kind is float:
                d.floating_point_range = [FloatingPointRange(
                    from_value=float(p.low), to_value=float(p.high), step=0.0)]
            elif p.kind is int:
                d.integer_range = [IntegerRange(from_value=int(p.low), to_value=int(p.high),
                                                step=1)]
        d.read_only = not p.live
        node.set_descriptor(p.name, d)
    return values


def watch_parameters(node, table, validate: Callable | None = None,
                     apply: Callable | None = None) -> None:
    """Live changes the same way in every node: each changed value is checked by its
    declaration, then ``validate(values, names)`` (``values``: every live parameter with the
    change in it; may raise :class:`ConfigError`) decides, in the on-set callback; ``apply``
    (same arguments) puts an accepted change into effect after it is set. A refusal carries
    the reason. A start-up parameter is read-only (its descriptor says so) and refused by
    rclpy before these run."""
    declared = {p.name: p for p in table}
    live = [p.name for p in table if p.live]

    def merged(params) -> tuple:
        names = [q.name for q in params if q.name in declared]
        values = {n: node.get_parameter(n).value for n in live}
        values.update({q.name: q.value for q in params if q.name in declared})
        return values, names

    def on_set(params) -> SetParametersResult:
        try:
            for q in params:
                p = declared.get(q.name)
                if p is None:
                    continue            # rclpy's own (use_sim_time)
                if not p.live:
                    raise ConfigError(fixed_at_start([q.name]))
                p.check(q.value)
            values, names = merged(params)
            if names and validate is not None:
                validate(values, names)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def after(params) -> None:
        values, names = merged(params)
        if names and apply is not None:
            apply({n: declared[n].check(v) for n, v in values.items()}, names)

    node.add_on_set_parameters_callback(on_set)
    node.add_post_set_parameters_callback(after)


def fixed_at_start(names) -> str:
    """The reason a change of start-up parameters ``names`` is refused."""
    return f'{", ".join(names)}: fixed at start-up; restart the node to change'


def sync_mode(node, value: str) -> str:
    """``exact`` (pair inputs by stamp: lockstep), ``latest`` (newest input: realtime), or
    ``auto``: exact when the node runs on sim time."""
    if value == 'auto':
        return 'exact' if node.get_parameter('use_sim_time').value else 'latest'
    if value not in ('exact', 'latest'):
        raise ConfigError(f'sync: expected exact, latest or auto, got {value!r}')
    return value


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


def summary_line(t: float, steps: int, values: dict) -> str:
    """One line of a node's periodic summary: ``t = 10.0 s, 10000 steps, key value, ...``."""
    return f't = {t:.1f} s, {steps} steps, ' + ', '.join(f'{k} {v}' for k, v in values.items())


def subscribe_when_matched(node, publisher, subscribers: int, subscribe: Callable) -> None:
    """Call ``subscribe()`` once ``publisher`` has ``subscribers`` matched readers.

    A node in the middle of the chain (reference, estimator) takes its inputs only when its
    outputs have their readers: the plant's start gate waits for those inputs' subscriptions,
    so sample 0 cannot go out before the node's first output would be heard downstream.
    """
    if subscribers <= 0:
        subscribe()
        return
    state = {}

    def check():
        if publisher.get_subscription_count() >= subscribers:
            state['timer'].cancel()
            node.destroy_timer(state['timer'])
            subscribe()

    # A steady clock: on sim time the node's own clock stands still until /clock runs, and
    # /clock waits for this very subscription.
    state['timer'] = node.create_timer(0.05, check, clock=Clock(clock_type=ClockType.STEADY_TIME))


def diagnostic_status(name: str, hardware_id: str, level: int, message: str,
                      values: dict) -> DiagnosticStatus:
    """One DiagnosticStatus; ``values`` are formatted with ``str`` (floats with repr)."""
    st = DiagnosticStatus()
    st.name = name
    st.hardware_id = hardware_id
    st.level = bytes([level])
    st.message = message
    st.values = [KeyValue(key=k, value=v if isinstance(v, str) else repr(v))
                 for k, v in values.items()]
    return st


OK, WARN, ERROR = 0, 1, 2
