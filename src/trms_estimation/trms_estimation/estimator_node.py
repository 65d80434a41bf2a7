"""Estimator node: ``/trms/measurement`` + ``/trms/applied_command`` -> ``/trms/state/estimate``.

Each estimate carries its measurement's stamp and uses the voltage applied over the period
before it. With ``sync: exact`` (lockstep) measurement k waits for the applied command stamped
one period earlier, so the result does not depend on the order in which the two topics arrive;
with ``sync: latest`` (realtime) the newest applied command is used. ``source: truth`` forwards
``/trms/state/truth`` (simulation only). Gains: ``config/estimation.yaml``.
"""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState

from trms_common import conversions as cv
from trms_common.node_runtime import (OK, READER_QOS, RT_PROCESS_PARAMETER, SENSOR_QOS, WARN,
                                      declare_parameters, diagnostic_status, refuse_changes,
                                      run_node, subscribe_when_matched, sync_mode)
from trms_common.pairing import StampPairing
from trms_common.config import as_float

from .estimator import Estimator, estimator_config, load_estimation_yaml

PARAMETERS = {
    'source': ('observer', 'observer, ured (+ rotor model) or truth (simulation only)'),
    'parameter_set': ('seed', 'model parameters'),
    'model_fidelity': ('seed', 'seed or full (cross-reaction lag)'),
    'rate_hz': (1000.0, 'loop rate (Hz)'),
    'sync': ('auto', 'exact (applied command matched by stamp), latest, or auto'),
    'start_subscribers': (0, 'estimate readers to wait for before subscribing to the inputs'),
    'rt_process_priority': RT_PROCESS_PARAMETER,
}


class EstimatorNode(Node):
    def __init__(self, node_name: str = 'estimator', *, namespace: str = 'trms', **kwargs):
        # composable: context, parameter_overrides, ... go to Node (trms_bringup.container)
        super().__init__(node_name, namespace=namespace, **kwargs)
        defaults = load_estimation_yaml()
        table = dict(PARAMETERS)
        for k in ('source', 'parameter_set', 'model_fidelity'):
            if k in defaults:
                table[k] = (defaults[k], PARAMETERS[k][1])
        for group in ('ured', 'observer'):
            for axis, gains in defaults.get(group, {}).items():
                for g, v in gains.items():
                    table[f'{group}.{axis}.{g}'] = (float(v), f'{group} gain {g} on {axis}')
        p = declare_parameters(self, table)
        refuse_changes(self, table)       # all fixed at start-up: say so on a change
        spec = {'source': p['source'], 'parameter_set': p['parameter_set'],
                'model_fidelity': p['model_fidelity'], 'ured': {}, 'observer': {}}
        for name, value in p.items():
            if name.count('.') == 2:
                group, axis, g = name.split('.')
                spec[group].setdefault(axis, {})[g] = value
        self.core = Estimator(estimator_config(spec, base={}))
        rate = as_float(p['rate_hz'], 'rate_hz', minimum=1.0, maximum=20000.0)
        self.period_ns = int(round(1e9 / rate))
        self.h = self.period_ns * 1e-9
        self.sync = sync_mode(self, p['sync'])
        self.rt_process_priority = int(p['rt_process_priority'])
        # Measurement k (left) with the voltage applied over period k-1 (right, keyed k).
        self.pairs = StampPairing()
        self.latest_u = (0.0, 0.0)
        self.first_ns = None
        self.count = 0
        self.pub = self.create_publisher(JointState, 'state/estimate', SENSOR_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.writer = cv.StateWriter()

        # Pairing by stamp (lockstep, replay) needs every input: readers as deep as the
        # writers; realtime takes the newest, and a shallow reader costs its publisher less.
        qos = SENSOR_QOS if self.sync == 'exact' else READER_QOS

        def listen():
            if self.core.config.source == 'truth':
                self.create_subscription(JointState, 'state/truth', self.on_truth, qos)
            else:
                self.create_subscription(JointState, 'measurement', self.on_measurement, qos)
                self.create_subscription(JointState, 'applied_command', self.on_applied, qos)

        # Inputs only once the estimates have their readers (the plant's gate waits for them).
        subscribe_when_matched(self, self.pub, int(p['start_subscribers']), listen)
        self.get_logger().info(f'source {self.core.config.source}, sync {self.sync}')

    def on_truth(self, msg: JointState) -> None:
        self.pub.publish(msg)
        self.count += 1

    def on_applied(self, msg: JointState) -> None:
        stamp = cv.stamp_to_ns(msg.header.stamp)
        u = cv.efforts(msg)
        self.latest_u = u
        if self.sync == 'latest':
            return
        nxt = stamp + self.period_ns
        y = self.pairs.right(nxt, u)
        if y is not None:
            self.estimate(nxt, y, u)

    def on_measurement(self, msg: JointState) -> None:
        stamp = cv.stamp_to_ns(msg.header.stamp)
        y = cv.angles(msg)
        if self.first_ns is None:
            self.first_ns = stamp
        if self.sync == 'latest' or stamp == self.first_ns:
            self.estimate(stamp, y, self.latest_u if stamp != self.first_ns else (0.0, 0.0))
            return
        u = self.pairs.left(stamp, y)
        if u is not None:
            self.estimate(stamp, y, u)

    def estimate(self, stamp: int, y, u) -> None:
        x = self.core.update(y, u, self.h)
        self.pub.publish(self.writer.fill(stamp, x))
        self.count += 1
        if self.count % int(round(1e9 / self.period_ns)) == 0:
            msg = DiagnosticArray()
            cv.ns_to_stamp(stamp, msg.header.stamp)
            msg.status.append(diagnostic_status(
                'trms/estimator', 'trms_estimator', WARN if self.pairs.waiting_left else OK,
                f'source {self.core.config.source}',
                {'source': self.core.config.source, 'estimates': self.count,
                 'waiting_for_applied': self.pairs.waiting_left}))
            self.pub_diag.publish(msg)


def main(args=None) -> int:
    return run_node('estimator_node', EstimatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
