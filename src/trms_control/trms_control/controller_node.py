"""Controller node: the law in force turns (state, reference) into ``/trms/command``.

Subscribes the state (``source: truth`` -> ``/trms/state/truth``, otherwise
``/trms/state/estimate``) and ``/trms/reference``; each state sample is answered once its
reference is there (``sync: exact``, matched by stamp: lockstep) or with the newest reference
(``sync: latest``: realtime). The command carries the state's stamp.

Gains are ROS parameters ``<law>.<axis>.<gain>``, declared from ``config/controllers/*.yaml``
(the same files serve as ``--params-file``). ``law`` and every gain can be changed at run time:
``ros2 param set /trms/controller law tsmc``. The change is validated first (an unknown law or an
invalid gain is refused with the reason, and nothing changes), then applied without a bump.
"""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from trms_common import ros_messages
from trms_common.ros_diagnostics import OK, WARN, diagnostic_status
from trms_common.ros_entry import node_main
from trms_common.pairing import sync_mode
from trms_common.ros_qos import LATEST_QOS, SENSOR_QOS
from trms_common.ros_parameters import declare_parameters, watch_parameters
from trms_common.slack import in_slack
from trms_common.pairing import StampPairing
from trms_common.config import ConfigError
from trms_common.parameters import Param, config_values
from trms_common.sources import check_source, state_topic
from trms_common.node_bus import AHEAD, LocalPublisher

from .ros_control_messages import StateArrayWriter, reference_from_msg, reference_reader
from .laws import AXES, GAINS, Controller, make_axis
from .node_parameters import CONTROLLER_PARAMETERS
from .params import controller_config, load_gain_sets
from .reference import controller_reference


def parameter_table(gain_sets: dict | None = None) -> tuple:
    """The node's parameters: :data:`~trms_control.node_parameters.CONTROLLER_PARAMETERS`
    and every gain of the loaded gain sets (``law.axis.gain``, live, bounded as
    :data:`trms_control.laws.GAINS` says)."""
    sets = load_gain_sets() if gain_sets is None else gain_sets
    gains = []
    for law, axes in sets.items():
        for axis, values in axes.items():
            for g, v in values.items():
                low, strict = GAINS[law][g]
                gains.append(Param(f'{law}.{axis}.{g}', float(v), f'{law} gain {g}, {axis}',
                                   low=low, above=strict, live=True))
    return CONTROLLER_PARAMETERS + tuple(gains)


class ControllerNode(Node):
    """The control law in force, as a node (``/trms/controller``).

    Subscribes ``/trms/state/truth`` (``source: truth``) or ``/trms/state/estimate`` (an
    estimator), and ``/trms/reference``; publishes ``/trms/command`` (u1, u2 in V, stamped with
    the state it answers), ``/trms/controller/state`` (sliding variables, equivalent and
    switching parts) and ``/diagnostics``. Parameters:
    :data:`~trms_control.node_parameters.CONTROLLER_PARAMETERS` and the gains
    ``<law>.<axis>.<gain>`` of ``config/controllers/*.yaml``; ``law`` and the gains are live.
    """
    def __init__(self, node_name: str = 'controller', *, namespace: str = 'trms', **kwargs):
        # composable: context, parameter_overrides, ... go to Node (trms_bringup.container)
        super().__init__(node_name, namespace=namespace, **kwargs)
        table = parameter_table()
        p = declare_parameters(self, table)
        spec = config_values(CONTROLLER_PARAMETERS, p, 'controller')
        self.core = Controller(controller_config(spec, gain_sets=self.gain_sets()))
        rate = p['rate_hz']
        self.dt = int(round(1e9 / rate)) * 1e-9
        self.steps_per_diag = max(1, int(round(rate)))
        self.sync = sync_mode(self, p['sync'])
        self.rt_process_priority = p['rt_process_priority']
        self.pairs = StampPairing()     # state (left) with the reference (right) of its stamp
        self.latest_ref = None
        self.last = ((0.0,) * 7, ((0.0,) * 4, (0.0,) * 4))
        self.updates = 0
        self.last_stamp = None
        self.saturated = 0
        self.switches = 0
        self.pending_switch = None

        topic = state_topic(check_source(p['source'], 'source'))
        # The answer: handed to the plant (or the bridge) of the process inside publish(),
        # ahead of what the bus still holds (node_bus.LocalPublisher's at_once).
        self.pub_cmd = LocalPublisher(self, JointState, 'command', SENSOR_QOS, at_once=AHEAD)
        self.pub_state = LocalPublisher(self, Float64MultiArray, 'controller/state',
                                        SENSOR_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        # Lockstep and replay answer every sample, so their readers hold as much as the writers
        # do (a replay at twice real time once left a reader of 100 behind); realtime answers
        # the newest one: a keep-last-1 reader drops a state that a newer one overtook, so a
        # busy moment never builds a queue of stale states (and a growing delay) in front of
        # the law.
        qos = SENSOR_QOS if self.sync == 'exact' else LATEST_QOS
        ros_messages.state_reader().subscribe(self, topic, self.on_state, qos)
        reference_reader(int(round(1e9 / rate))).subscribe(self, 'reference', self.on_reference,
                                                           qos)
        watch_parameters(self, table, validate=self.validate_parameters,
                         apply=self.apply_parameters)
        self.w_cmd = ros_messages.command_writer()
        self.w_state = StateArrayWriter(Controller.STATE_LABELS)
        self.get_logger().info(f'law {self.core.law}, {self.core.config.decoupling} coupling, '
                               f'state from {topic}, sync {self.sync}')

    def gain_sets(self, changes: dict | None = None) -> dict:
        """law -> axis -> gains from the node's parameters (with pending ``changes``)."""
        out = {}
        for law, gains in GAINS.items():
            out[law] = {}
            for axis in AXES:
                axis_gains = {}
                for g in gains:
                    name = f'{law}.{axis}.{g}'
                    if changes and name in changes:
                        axis_gains[g] = changes[name]
                    elif self.has_parameter(name):
                        axis_gains[g] = self.get_parameter(name).value
                if axis_gains:
                    out[law][axis] = axis_gains
            if not out[law]:
                del out[law]
        return out

    # -- parameters: validate, then apply ---------------------------------------------------
    def validate_parameters(self, values: dict, names) -> None:
        """A live change (``values``: every live parameter, the change in it) as a whole:
        the law has gains, and every axis touched builds (ConfigError otherwise)."""
        law = values['law']
        gains = self.gain_sets({n: values[n] for n in names})
        if law not in gains:
            raise ConfigError(f'law {law}: no gains loaded')
        try:
            for name in names:
                if name.count('.') == 2:
                    l_, a_, _ = name.split('.')
                    make_axis(l_, gains[l_][a_], f'{l_}.{a_}')
            for axis in AXES:
                make_axis(law, gains[law][axis], f'{law}.{axis}')
        except KeyError as exc:
            raise ConfigError(f'law {law}: no gains for {exc}') from None

    def apply_parameters(self, values: dict, names) -> None:
        """An accepted live change of the law or of its gains: switch bumplessly at the next
        sample."""
        law = values['law']
        if 'law' in names or any(n.startswith(f'{law}.') for n in names):
            self.pending_switch = law
            self.get_logger().info(f'switching to {law} at the next sample')

    # -- the loop ---------------------------------------------------------------------------
    def on_reference(self, msg: JointTrajectory) -> None:
        """A reference: kept as the newest, and (exact sync) paired with the state of its stamp."""
        stamp, now, nxt, period = reference_from_msg(msg)
        ref = controller_reference(now, nxt, period)
        self.latest_ref = ref
        if self.sync == 'exact':
            state = self.pairs.right(stamp, ref)
            if state is not None:
                self.compute(stamp, state, ref)

    def on_state(self, msg: JointState) -> None:
        """A state: answered with the reference of its stamp (exact sync) or the newest one
        (latest)."""
        stamp = ros_messages.stamp_to_ns(msg.header.stamp)
        x = ros_messages.state_from_msg(msg)
        if self.sync == 'exact':
            ref = self.pairs.left(stamp, x)
            if ref is None:
                return
        else:
            ref = self.latest_ref
            if ref is None:
                return
        self.compute(stamp, x, ref)

    def compute(self, stamp: int, x, ref) -> None:
        """One period of the law for the state ``x`` and the reference ``ref`` of ``stamp``: the
        command and the controller's state published (a pending switch first)."""
        if self.pending_switch is not None:
            law, self.pending_switch = self.pending_switch, None
            self.core.switch(law, x, ref, gains=self.gain_sets()[law])
            self.switches += 1
        dt = self.dt
        if self.sync == 'latest' and self.last_stamp is not None:
            # Realtime: a state overtaken by a newer one was dropped; the laws' integrators
            # and filters then advance by the time that really passed (at most 20 periods).
            dt = min(max((stamp - self.last_stamp) * 1e-9, self.dt), 20 * self.dt)
        self.last_stamp = stamp
        u = self.core.update(stamp * 1e-9, dt, x, ref)
        self.pub_cmd.publish(self.w_cmd.fill(stamp, u))
        self.pub_state.publish(self.w_state.fill(stamp, self.core.state_values()))
        self.updates += 1
        if self.updates == 1:
            self.get_logger().info(
                f'first command: u = ({u[0]:.3f}, {u[1]:.3f}) V for the sample at '
                f't = {stamp * 1e-9:.3f} s, law {self.core.law}')
        um = self.core.config.u_max
        if abs(u[0]) >= um or abs(u[1]) >= um:
            self.saturated += 1
        if self.updates % self.steps_per_diag == 0:
            in_slack(self, lambda: self.publish_diagnostics(stamp))

    def publish_diagnostics(self, stamp: int) -> None:
        """/diagnostics at ``stamp``: the law, updates, saturated updates, switches, states
        waiting for their reference."""
        msg = DiagnosticArray()
        ros_messages.ns_to_stamp(stamp, msg.header.stamp)
        waiting = self.pairs.waiting_left
        level = WARN if waiting else OK
        msg.status.append(diagnostic_status(
            'trms/controller', 'trms_controller', level, f'law {self.core.law}',
            {'law': self.core.law, 'updates': self.updates, 'saturated_updates': self.saturated,
             'switches': self.switches, 'waiting_for_reference': waiting}))
        self.pub_diag.publish(msg)


main = node_main('controller_node', ControllerNode)


if __name__ == '__main__':
    raise SystemExit(main())
