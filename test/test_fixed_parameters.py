"""Nodes whose parameters only take effect at start-up refuse a live change with the reason,
instead of accepting it and carrying on with the old value (built in the test's process)."""
import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from trms_analysis.recorder_node import RecorderNode
from trms_common.node_runtime import shutdown_context
from trms_control.reference_node import ReferenceNode
from trms_estimation.estimator_node import EstimatorNode

pytestmark = pytest.mark.graph


@pytest.mark.parametrize('cls, change', [
    (EstimatorNode, Parameter('observer.pitch.lambda', value=-5.0)),
    (EstimatorNode, Parameter('source', value='ured')),
    (ReferenceNode, Parameter('rate_hz', value=500.0)),
    (RecorderNode, Parameter('flush_period', value=0.2)),
])
def test_a_start_up_parameter_is_refused_live_with_the_reason(cls, change, domain_id, tmp_path):
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    extra = [Parameter('bag', value=str(tmp_path / 'bag'))] if cls is RecorderNode else []
    node = cls(context=ctx, parameter_overrides=extra)
    try:
        before = node.get_parameter(change.name).value
        result = node.set_parameters([change])[0]
        assert not result.successful
        assert result.reason == f'{change.name}: fixed at start-up; restart the node to change'
        assert node.get_parameter(change.name).value == before
    finally:
        if hasattr(node, 'close'):
            node.close()
        node.destroy_node()
        shutdown_context(ctx)
