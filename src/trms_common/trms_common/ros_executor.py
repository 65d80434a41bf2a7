"""The executor of a node process, and the order in which a process takes it and its nodes
down.

The executor is rclpy's EventsExecutor driven by ``spin_once`` (its ``spin()`` busy-loops in
rclpy 7.1), falling back on the SingleThreadedExecutor when ``TRMS_EXECUTOR=single``.
"""
from __future__ import annotations

import os
import sys

import rclpy
from rclpy.executors import SingleThreadedExecutor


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


def teardown_nodes(executor, nodes, context=None) -> None:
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


def shutdown_context(context=None) -> None:
    """``rclpy.try_shutdown`` that never fails a stop: a context shut down meanwhile (by an
    external shutdown) is what was wanted."""
    try:
        rclpy.try_shutdown(context=context)
    except RuntimeError:          # RCLError: rcl_shutdown already called on the given context
        pass
