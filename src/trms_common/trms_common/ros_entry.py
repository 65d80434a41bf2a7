"""What every TRMS node's ``main()`` shares: the Jazzy entry-point pattern.

:func:`run_node` initialises rclpy, builds the node, spins it until it says it is done or the
process is told to stop (SIGINT/SIGTERM, or its launcher dying: ``trms_common.lifetime``),
and shuts down cleanly: a stop is never a failure exit code. A configuration error at
start-up (bad parameter value, unreadable params file) is one line on stderr and exit code 2,
never a traceback. :func:`run_nodes` does the same for several nodes in one process (a
container).
"""
from __future__ import annotations

import faulthandler
import gc
import signal
import sys
from typing import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException

from .config import ConfigError
from .ros_ready import announce
from .ros_executor import make_executor, teardown_nodes
from .lifetime import ExitBound, StopRequest, die_with_parent
from .ros_spinner import Spinner
from .timing import raise_priority


EXIT_FAILED = 1


EXIT_CONFIG = 2


# Destroying the nodes and shutting rclpy down takes some 30 ms (three nodes); a process still
# in it this long after has met a middleware that does not return, and ends anyway
# (lifetime.ExitBound).
TEARDOWN_GRACE_S = 2.0


# Another Python thread of a node process (the recorder's disk sync) hands the GIL over within
# a tenth of a period, not CPython's default 5 ms, or a callback could wait that long for it.
GIL_SWITCH_S = 1e-4


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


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


def run_node(prog: str, factory: Callable, args=None) -> int:
    """Run the node built by ``factory()`` (Jazzy main pattern); return the exit code."""
    return run_nodes(prog, {prog: factory}, args)


def node_main(prog: str, factory: Callable) -> Callable:
    """The console entry point ``main(args=None) -> int`` of the executable ``prog`` that runs
    the node built by ``factory()`` (:func:`run_node`): what ``ros2 run PACKAGE prog`` calls."""
    def main(args=None) -> int:
        return run_node(prog, factory, args)
    package = factory.__module__.partition('.')[0]
    main.__doc__ = f'``ros2 run {package} {prog}``: the node, until stopped; the exit code.'
    main.__qualname__ = main.__name__ = 'main'
    return main


def run_nodes(prog: str, factories: dict, args=None) -> int:
    """Build every node of ``factories`` (label -> factory) in this process, spin them on one
    executor (see :class:`~trms_common.ros_spinner.Spinner`), and shut down cleanly; return the
    exit code.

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
    code = _init(prog, args)
    if code:
        return code
    nodes = []
    code = 0
    executor = None
    try:
        executor = _build(factories, nodes)
        code = _spin(prog, executor, nodes, stop)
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
        _end(executor, nodes, stop, code, failing=sys.exc_info()[0] is not None)
    return code


def _init(prog: str, args) -> int:
    """rclpy.init with the process's arguments: 0, or EXIT_CONFIG with one line on stderr."""
    from rclpy.signals import SignalHandlerOptions
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # rclpy raises RCLError (a RuntimeError) for bad --ros-args
        msg = _one_line(exc)
        if 'params file' in msg:
            msg = 'cannot read the params file: ' + msg.split('Error:')[-1].split(', at ')[0]
        print(f'{prog}: error: {msg}', file=sys.stderr)
        return EXIT_CONFIG
    return 0


def _build(factories: dict, nodes: list):
    """The nodes (appended to ``nodes`` as they are built, so a failure closes those before
    it) and their executor; the process's real-time priority if a node asks for one."""
    where = lambda n: f'{n}: ' if len(factories) > 1 else ''   # noqa: E731
    for label, factory in factories.items():
        try:
            nodes.append(factory())
        except (ConfigError, ParameterException) as exc:
            raise ConfigError(f'{where(label)}{_one_line(exc)}') from None
    for n in nodes:             # what each reads and writes, for a source's start gate
        announce(n)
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
    return executor


def _spin(prog: str, executor, nodes: list, stop) -> int:
    """Spin until done or stopped; the exit code (a node's failure named on stderr)."""
    spinner = Spinner(executor, nodes, stop)
    try:
        spinner.run()
    except Exception as exc:
        name = _node_of(exc, nodes)
        if name is None or not rclpy.ok():
            raise
        print(f'{prog}: error: node {name} failed: {type(exc).__name__}: {_one_line(exc)}',
              file=sys.stderr)
        return EXIT_FAILED
    code = next((n.exit_code for n in nodes if getattr(n, 'exit_code', 0)), 0)
    failed = next((n for n in nodes if getattr(n, 'exit_code', 0)), None)
    if failed is not None and len(nodes) > 1:
        print(f'{prog}: node {failed.get_fully_qualified_name()} ended with exit code '
              f'{code}', file=sys.stderr)
    return code


def _end(executor, nodes: list, stop, code: int, failing: bool) -> None:
    """Close the nodes, then take them and rclpy down within TEARDOWN_GRACE_S."""
    try:
        for n in reversed(nodes):
            close = getattr(n, 'close', None)
            if close is not None:
                close()
    finally:
        # The nodes' own work is done (a bag finalized, a device told 0 V): what is left
        # is the middleware's, and the process ends within TEARDOWN_GRACE_S whatever it
        # does, with the run's exit code (1 if an exception is on its way out).
        for stream in (sys.stdout, sys.stderr):     # an exit at the bound flushes nothing
            try:
                stream.flush()
            except (AttributeError, OSError, ValueError):
                pass
        bound = ExitBound(TEARDOWN_GRACE_S, EXIT_FAILED if failing else code)
        try:
            teardown_nodes(executor, nodes)
        finally:
            bound.cancel()
            stop.restore()
