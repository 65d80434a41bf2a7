"""The plant and bridge nodes' shared safety surface, on nodes built in the test's own process:
a live safety change applies or is refused with its reason, a start-up parameter is refused, the
e-stop latches 0 V and only reset_faults clears it."""
import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from trms_bridge.bridge_node import BridgeNode
from trms_common.ros_executor import shutdown_context
from trms_plant.plant_node import PlantNode

pytestmark = pytest.mark.graph


@pytest.fixture(params=['plant', 'bridge'])
def node(request, domain_id, tmp_path):
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    cls = PlantNode if request.param == 'plant' else BridgeNode
    extra = [] if request.param == 'plant' else [Parameter('port', value=str(tmp_path / 'none'))]
    n = cls(context=ctx, parameter_overrides=extra)
    try:
        yield n
    finally:
        n.close()
        n.destroy_node()
        shutdown_context(ctx)


def test_a_live_safety_change_applies_or_is_refused_with_its_reason(node):
    assert node.set_parameters([Parameter('u_max', value=1.5)])[0].successful
    assert node.supervisor.config.u_max == 1.5
    bad = node.set_parameters([Parameter('pitch_envelope', value=[0.5, -0.5])])[0]
    assert not bad.successful and 'pitch_envelope' in bad.reason
    assert node.supervisor.config.pitch_envelope.low == -1.1      # unchanged
    fixed = node.set_parameters([Parameter('rate_hz', value=500.0)])[0]
    assert not fixed.successful and 'read-only parameter: rate_hz' in fixed.reason
    if isinstance(node, PlantNode):
        bad = node.set_parameters([Parameter('lockstep_timeout', value=-1.0)])[0]
        assert not bad.successful and 'lockstep_timeout' in bad.reason
        assert node.supervisor.config.u_max == 1.5 and node.lockstep_timeout == 1.0
        assert node.set_parameters([Parameter('lockstep_timeout', value=0.5)])[0].successful
        assert node.lockstep_timeout == 0.5


def test_the_estop_latches_until_reset_faults(node):
    node.on_estop(Bool(data=False))
    assert not node.supervisor.estopped
    node.on_estop(Bool(data=True))
    assert node.supervisor.estopped and node.supervisor.faulted
    reply = node.on_reset_faults(Trigger.Request(), Trigger.Response())
    assert reply.success, reply.message
    assert not node.supervisor.estopped
