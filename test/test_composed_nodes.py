"""The node classes composed in the test's own process, as the container composes them: each
built with a context and parameter overrides (no params file, no process), all spun by one
Spinner on one executor. A lockstep run of case 4.1 then gives the in-process engine's numbers,
and the nodes keep their own names and parameters."""
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from trms_bringup.container import node_class
from trms_bringup.driver_node import Observer
from trms_bringup.scenario import run_scenario
from trms_bringup.graph_spec import graph_nodes
from trms_bringup.scenario import load_scenario
from trms_common.lifetime import StopRequest
from trms_common.ros_executor import make_executor, teardown_nodes
from trms_common.ros_spinner import Spinner

pytestmark = pytest.mark.graph


def overrides(params: dict) -> list:
    return [Parameter(k, value=v) for k, v in params.items()]


def test_composed_graph_steps_like_the_engine_in_one_process(domain_id):
    scn = load_scenario('case41_step_disturbance', duration=0.6)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    executor = make_executor(context=ctx)
    try:
        for spec in graph_nodes(scn, 'lockstep'):
            params = dict(spec.params)
            if spec.name == 'plant':
                params.update(start_delay=0.3, start_peers=1)    # and wait for the observer
            nodes.append(node_class(spec.name)(context=ctx,
                                               parameter_overrides=overrides(params)))
        obs = Observer(scn.steps, context=ctx)
        nodes.append(obs)
        for n in nodes:
            executor.add_node(n)
        assert [n.get_fully_qualified_name() for n in nodes[:3]] == [
            '/trms/plant', '/trms/reference', '/trms/controller']
        assert nodes[2].get_parameter('law').value == scn.controller['law']
        Spinner(executor, nodes, StopRequest(), context=ctx).run()
        data = obs.run_data({})
    finally:
        for n in nodes:
            n.close() if hasattr(n, 'close') else None
        teardown_nodes(executor, nodes, ctx)
    ref = run_scenario(scn)
    assert len(data) == scn.steps
    for field in ('measurement', 'truth', 'command', 'applied'):
        assert np.max(np.abs(getattr(data, field) - getattr(ref, field))) <= 1e-9, field
    assert np.max(np.abs(data.reference - ref.reference[..., 0])) <= 1e-9
