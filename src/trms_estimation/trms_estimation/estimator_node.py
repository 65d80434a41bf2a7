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

from trms_common import ros_messages
from trms_common.ros_diagnostics import OK, WARN, diagnostic_status
from trms_common.ros_entry import node_main
from trms_common.ros_gate import subscribe_when_matched
from trms_common.pairing import sync_mode
from trms_common.ros_qos import READER_QOS, SENSOR_QOS
from trms_common.ros_parameters import declare_parameters, watch_parameters
from trms_common.slack import in_slack
from trms_common.parameters import config_values
from trms_common.pairing import StampPairing
from trms_common.node_bus import IN_ORDER, LocalPublisher

from .estimator import Estimator, estimator_config
from .node_parameters import ESTIMATOR_PARAMETERS, parameter_table


class EstimatorNode(Node):
    """The state estimate, as a node (``/trms/estimator``).

    Subscribes ``/trms/measurement`` and ``/trms/applied_command`` (``source: truth``:
    ``/trms/state/truth``, forwarded); publishes ``/trms/state/estimate`` (the truth's layout)
    and ``/diagnostics``. Parameters:
    :data:`~trms_estimation.node_parameters.ESTIMATOR_PARAMETERS` with the defaults of
    ``config/estimation.yaml``, and the live gains ``ured.<axis>.<gain>`` and
    ``observer.<axis>.lambda``.
    """
    def __init__(self, node_name: str = 'estimator', *, namespace: str = 'trms', **kwargs):
        # composable: context, parameter_overrides, ... go to Node (trms_bringup.container)
        super().__init__(node_name, namespace=namespace, **kwargs)
        table = parameter_table()
        p = declare_parameters(self, table)
        self.start_spec = config_values(ESTIMATOR_PARAMETERS, p, 'estimator')
        self.core = Estimator(estimator_config(self.spec(p), base={}))
        # The gains are live: checked as a whole (estimator_config) before they are set, in
        # effect from the next estimate; the rest is fixed at start-up.
        watch_parameters(self, table, validate=lambda v, _: self.config_of(v),
                         apply=self.retune)
        rate = p['rate_hz']
        self.period_ns = int(round(1e9 / rate))
        self.steps_per_diag = max(1, int(round(rate)))
        self.h = self.period_ns * 1e-9
        self.sync = sync_mode(self, p['sync'])
        self.rt_process_priority = p['rt_process_priority']
        # Measurement k (left) with the voltage applied over period k-1 (right, keyed k).
        self.pairs = StampPairing()
        self.latest_u = (0.0, 0.0)
        self.first_ns = None
        self.count = 0
        # The estimate is what the controller answers: handed to it inside publish() once
        # the bus holds nothing published before it (the bus's IN_ORDER).
        self.pub = LocalPublisher(self, JointState, 'state/estimate', SENSOR_QOS,
                                  at_once=IN_ORDER)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.writer = ros_messages.StateWriter()

        # Pairing by stamp (lockstep, replay) needs every input: readers as deep as the
        # writers; realtime takes the newest, and a shallow reader costs its publisher less.
        qos = SENSOR_QOS if self.sync == 'exact' else READER_QOS

        def listen():
            if self.core.config.source == 'truth':
                # Forwarded as they come: the bytes of the truth are the estimate's.
                self.create_subscription(JointState, 'state/truth', self.on_truth, qos,
                                         raw=True)
            else:
                ros_messages.measurement_reader().subscribe(
                    self, 'measurement', self.on_measurement, qos)
                ros_messages.command_reader().subscribe(
                    self, 'applied_command', self.on_applied, qos)

        # Inputs only once the estimates have their readers (the plant's gate waits for them).
        subscribe_when_matched(self, self.pub, p['start_subscribers'], listen)
        self.get_logger().info(f'source {self.core.config.source}, sync {self.sync}')

    @staticmethod
    def spec(values: dict) -> dict:
        """Parameter values -> an ``estimator:`` mapping for :func:`estimator_config`."""
        spec = config_values([p for p in ESTIMATOR_PARAMETERS if p.name in values], values,
                             'estimator')
        for name, value in values.items():
            if name.count('.') == 2:
                group, axis, g = name.split('.')
                spec.setdefault(group, {}).setdefault(axis, {})[g] = value
        return spec

    def config_of(self, gains: dict):
        """The configuration the node would run with these (live) gain values."""
        return estimator_config(dict(self.spec(gains), **self.start_spec), base={})

    def retune(self, gains: dict, names) -> None:
        """Apply accepted live gains from the next estimate on."""
        c = self.config_of(gains)
        self.core.retune(c.ured, c.observer)
        self.get_logger().info('gains now ' + ', '.join(f'{n} = {gains[n]:g}' for n in names))

    def on_truth(self, msg: bytes) -> None:
        """``source: truth``: forward the truth's bytes as the estimate."""
        self.pub.publish(msg)
        self.count += 1

    def on_applied(self, msg: JointState) -> None:
        """A voltage the source applied: kept as the newest, and (exact sync) paired with the
        measurement one period later."""
        stamp = ros_messages.stamp_to_ns(msg.header.stamp)
        u = ros_messages.efforts(msg)
        self.latest_u = u
        if self.sync == 'latest':
            return
        nxt = stamp + self.period_ns
        y = self.pairs.right(nxt, u)
        if y is not None:
            self.estimate(nxt, y, u)

    def on_measurement(self, msg: JointState) -> None:
        """New angles: estimated at once (latest sync, or the first one), or when the voltage
        applied over the period before is there (exact sync)."""
        stamp = ros_messages.stamp_to_ns(msg.header.stamp)
        y = ros_messages.angles(msg)
        if self.first_ns is None:
            self.first_ns = stamp
        if self.sync == 'latest' or stamp == self.first_ns:
            self.estimate(stamp, y, self.latest_u if stamp != self.first_ns else (0.0, 0.0))
            return
        u = self.pairs.left(stamp, y)
        if u is not None:
            self.estimate(stamp, y, u)

    def estimate(self, stamp: int, y, u) -> None:
        """One estimate from the angles ``y`` and the voltages ``u`` of the period before,
        published with the measurement's stamp."""
        x = self.core.update(y, u, self.h)
        self.pub.publish(self.writer.fill(stamp, x))
        self.count += 1
        if self.count % self.steps_per_diag == 0:
            in_slack(self, lambda: self.publish_diagnostics(stamp))

    def publish_diagnostics(self, stamp: int) -> None:
        """/diagnostics at ``stamp``: the source, the estimates so far, measurements waiting for
        their voltage."""
        msg = DiagnosticArray()
        ros_messages.ns_to_stamp(stamp, msg.header.stamp)
        msg.status.append(diagnostic_status(
            'trms/estimator', 'trms_estimator', WARN if self.pairs.waiting_left else OK,
            f'source {self.core.config.source}',
            {'source': self.core.config.source, 'estimates': self.count,
             'waiting_for_applied': self.pairs.waiting_left}))
        self.pub_diag.publish(msg)


main = node_main('estimator_node', EstimatorNode)


if __name__ == '__main__':
    raise SystemExit(main())
