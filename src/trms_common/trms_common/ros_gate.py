"""A node in the middle of the chain waiting for its outputs' readers before it takes its
inputs (the node side of the start gate, :mod:`trms_common.gate`)."""
from __future__ import annotations

from typing import Callable

from rclpy.clock import Clock, ClockType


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
