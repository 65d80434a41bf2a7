"""A node process's teardown (trms_common.ros_executor.teardown_nodes): every entity of its nodes
is destroyed by ``destroy_node`` while the context is up, not later by the executor's own
destruction after the context's shutdown, where Fast DDS was seen never to return."""
import pytest
import rclpy
from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64

from trms_common.ros_executor import make_executor, teardown_nodes
from trms_common.ros_qos import SENSOR_QOS

pytestmark = pytest.mark.graph


def alive(subscription) -> bool:
    try:
        subscription.handle.get_topic_name()
        return True
    except Exception:        # InvalidHandle, or RCLError from a finalised subscription
        return False


class AtShutdown:
    """Whether the subscription is still there when the context shuts down."""

    def __init__(self, subscription):
        self.subscription, self.seen = subscription, []

    def look(self):
        self.seen.append(alive(self.subscription))


@pytest.mark.parametrize('kind', ['events', 'single'])
def test_teardown_destroys_what_the_executor_held_before_the_context_shuts_down(
        domain_id, kind):
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('held', context=ctx)
    pub = node.create_publisher(Float64, 'x', SENSOR_QOS)
    sub = node.create_subscription(Float64, 'x', lambda m: None, SENSOR_QOS)
    executor = make_executor(context=ctx, kind=kind)
    executor.add_node(node)
    pub.publish(Float64(data=1.0))
    executor.spin_once(timeout_sec=0.2)     # the executor now holds the subscription
    probe = AtShutdown(sub)
    ctx.on_shutdown(probe.look)
    teardown_nodes(executor, [node], ctx)
    assert probe.seen == [False]        # gone before the shutdown, not after it
    assert not ctx.ok()
