"""What every TRMS node's ``main()`` shares: the Jazzy entry-point pattern and diagnostics.

- :func:`run_node` initialises rclpy, builds the node, spins it until it says it is done or the
  process is told to stop (SIGINT/SIGTERM, or its launcher dying: ``trms_plant.lifetime``),
  and shuts down cleanly: a stop is never a failure exit code. A configuration error at
  start-up (bad parameter value, unreadable params file) is one line on stderr and exit code 2,
  never a traceback.
- :func:`diagnostic_status` builds one ``diagnostic_msgs/DiagnosticStatus``.

The executor is rclpy's EventsExecutor driven by ``spin_once`` (its ``spin()`` busy-loops in
rclpy 7.1), falling back on the SingleThreadedExecutor when ``TRMS_EXECUTOR=single``.
"""
from __future__ import annotations

import os
import sys
import time
from typing import Callable

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from .params import ConfigError
from .lifetime import StopRequest, die_with_parent
from .timing import raise_priority

EXIT_CONFIG = 2
LINGER_S = 0.3
DRAIN_IDLE_S = 0.3
DRAIN_MAX_S = 1.0     # a graph still publishing never goes idle: stop draining after this
GIL_SWITCH_S = 1e-4


RT_PRIORITY_PARAMETER = (0, 'SCHED_FIFO priority of the sampling thread, if the system permits '
                            'it (0: normal scheduling)')
RT_PROCESS_PARAMETER = (0, 'SCHED_FIFO priority of every thread of the node, if permitted '
                           '(0: normal scheduling)')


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


def run_node(prog: str, factory: Callable, args=None) -> int:
    """Run the node built by ``factory()`` (Jazzy main pattern); return the exit code.

    The node may define ``done`` (bool attribute): spinning stops when it becomes true, and
    ``close()``, called before the node is destroyed. A node class with ``DRAIN_ON_STOP`` (the
    recorder) keeps spinning after a stop request until its ``activity`` counter has not moved
    for ``DRAIN_IDLE_S`` (at most ``DRAIN_MAX_S``), so nothing queued is lost. SIGINT and
    SIGTERM are stops: exit code 0 (or the node's own ``exit_code``), never a failure.
    """
    # A node runs a loop thread (plant, bridge) beside the executor's: hand the GIL over within
    # a tenth of a period, not CPython's default 5 ms, or a callback waits that long for it.
    sys.setswitchinterval(GIL_SWITCH_S)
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
    node = None
    code = 0
    try:
        node = factory()
        # A node class may insist on one (the recorder: rclpy 7.1's EventsExecutor fails on raw
        # subscriptions whose callback takes the message info).
        executor = make_executor(kind=getattr(factory, 'EXECUTOR', None))
        executor.add_node(node)
        prio = getattr(node, 'rt_process_priority', 0)
        if prio > 0:
            got = raise_priority(prio, whole_process=True)
            if got.startswith('normal ('):
                node.get_logger().warn(f'rt_process_priority {prio}: {got}')
        while rclpy.ok() and not getattr(node, 'done', False) and not stop:
            executor.spin_once(timeout_sec=0.05)
        if stop and getattr(factory, 'DRAIN_ON_STOP', False):
            last, idle_since = node.activity, time.monotonic()
            end = idle_since + DRAIN_MAX_S
            while (rclpy.ok() and time.monotonic() - idle_since < DRAIN_IDLE_S
                   and time.monotonic() < end):
                executor.spin_once(timeout_sec=0.02)
                if node.activity != last:
                    last, idle_since = node.activity, time.monotonic()
        code = getattr(node, 'exit_code', 0)
        if not stop:
            # Done by itself: give reliable subscribers a moment to take the last messages.
            end = time.monotonic() + LINGER_S
            while rclpy.ok() and time.monotonic() < end and not stop:
                executor.spin_once(timeout_sec=0.02)
    except (ConfigError, ParameterException) as exc:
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
            if node is not None:
                close = getattr(node, 'close', None)
                if close is not None:
                    close()
                node.destroy_node()
        finally:
            shutdown_context()
            stop.restore()
    return code


def declare_parameters(node, table: dict) -> dict:
    """Declare ``{name: (default, description)}`` (types checked by the node, not rclpy);
    return the values in force (defaults overridden by ``--params-file``)."""
    for name, (default, text) in table.items():
        node.declare_parameter(name, default,
                               ParameterDescriptor(description=text, dynamic_typing=True))
    return {n: node.get_parameter(n).value for n in table}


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
