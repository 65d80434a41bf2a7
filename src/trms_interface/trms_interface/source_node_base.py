"""What the plant node and the bridge node share: the two sources of the graph's samples
(the plant's and the bridge's base class, parameters and safety surface).

Both publish ``/trms/measurement`` and ``/trms/applied_command``, obey ``/trms/command``
through a :class:`~trms_interface.safety.SafetySupervisor`, and offer the same safety surface:

- ``/trms/estop`` (``std_msgs/Bool``, true: 0 V, latched), open to every writer;
- one commanding writer: the publishers matched on ``/trms/command`` are looked at every
  ``WRITER_CHECK_S``; more than ``command_writers`` -> 0 V and a latched fault naming them
  (a second controller started by mistake stops the rig instead of fighting the first);
- the ``/trms/reset_faults`` service (``std_srvs/Trigger``), the only way back from a latch;
- the live safety parameters (``trms_common.source_parameters.SAFETY_PARAMETERS``), checked
  before they apply, refused with the reason;
- the start gate: sample 0 waits until the peers the run expects are matched: the nodes named
  in ``start_nodes``, found from what they announce (:mod:`trms_common.ros_ready`), with
  every link among them matched from both ends, and any ``start_*_peers`` counts.

A subclass sets ``self.supervisor`` (its SafetySupervisor), ``steps_per_diag`` and
``period_ns``, and defines :meth:`reset_supervisor`, :meth:`publish_diagnostics` and
:meth:`summary_values`; it may extend :meth:`gate_checks` and :meth:`apply_live`.
"""
from __future__ import annotations

import functools

from rclpy.node import Node
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from trms_common.ros_diagnostics import summary_line
from trms_common.gate import graph_missing, missing_peers, resolve_names, StartGate
from trms_common.ros_ready import announce
from trms_common.ros_parameters import watch_parameters
from trms_common.slack import in_slack, slack_task

from .safety import SafetyConfig

SUMMARY_S = 10               # a summary line at INFO every this many seconds of sample time
WRITER_CHECK_S = 0.1         # how often the command topic's writers are counted (wall time)
# what a source's diagnostics message and summary take (the bridge's: 0.31 ms at the median,
# 0.78 ms at most)
DIAG_COST_S = 0.35e-3


def safety_config_from_params(p: dict) -> SafetyConfig:
    """The safety limits from the node's parameters."""
    return SafetyConfig.from_values(p)


def safety_values(s) -> dict:
    """The supervisor's counters and states for ``/diagnostics`` (one set of keys for both
    sources)."""
    return {'accepted_commands': s.accepted, 'rejected_commands': s.rejected,
            'clamped_commands': s.clamped, 'saturated_steps': s.saturated_steps,
            'zeroed_steps': s.zeroed_steps, 'watchdog': s.watchdog, 'rearms': s.rearms,
            'watchdog_trips': s.watchdog_trips, 'envelope': s.envelope, 'estop': s.estopped,
            'writers': s.writers, 'command_writers': s.writer_names,
            'implausible': s.implausible, 'implausible_trips': s.implausible_trips,
            'implausible_why': s.implausible_why, 'device_restarted': s.device,
            'device_restarts': s.device_trips}


class SourceNode(Node):
    """Base of the plant and bridge nodes (see the module docstring)."""

    def init_source(self, p: dict, table) -> None:
        """After the parameters (``table``) are declared (values ``p``) and
        ``self.supervisor`` is set: the start gate, the e-stop, the reset service and the
        live-parameter checks."""
        self.start_peers = p['start_peers']
        self.start_command_peers = p['start_command_peers']
        self.start_applied_peers = p['start_applied_peers']
        self.start_nodes = resolve_names(p['start_nodes'].replace(',', ' ').split(),
                                         self.get_namespace())
        self.announcer = announce(self)
        self.gate = StartGate(self.peers_missing, p['start_delay'], p['start_timeout'],
                              log=self.get_logger().info)
        self.create_subscription(Bool, 'estop', self.on_estop, 10)
        self.create_service(Trigger, 'reset_faults', self.on_reset_faults)
        self.command_writers = p['command_writers']
        if self.command_writers > 0:
            # off the control path in a realtime process: between a command and the next sample
            slack_task(self, WRITER_CHECK_S, self.check_writers)
        watch_parameters(self, table, validate=self.validate_live, apply=self.apply_live)

    # -- the start gate ---------------------------------------------------------------------
    def gate_checks(self) -> list:
        """``[(what, have, want), ...]``: the peers sample 0 waits for."""
        return [('/trms/measurement readers', self.pub_meas.get_subscription_count(),
                 self.start_peers),
                ('/trms/command writers', self.sub_cmd.get_publisher_count(),
                 self.start_command_peers),
                ('/trms/applied_command readers', self.pub_applied.get_subscription_count(),
                 self.start_applied_peers)]

    def peers_missing(self) -> list:
        """The start gate's missing peers, as words: the named nodes and their links, then the
        counts."""
        missing = []
        if self.start_nodes:
            me = self.announcer.name
            missing = graph_missing({**self.announcer.announced, me: self.announcer.own()},
                                    self.start_nodes, me)
        return missing + missing_peers(self.gate_checks())

    def poll_gate(self, now: float | None = None) -> str:
        """The start gate's state (:meth:`StartGate.poll`); once it opens, the run's start is
        announced (the other nodes stop watching their links)."""
        state = self.gate.poll(now)
        if state == 'open':
            self.announcer.start()
        return state

    # -- diagnostics ------------------------------------------------------------------------
    def report(self, k: int, stamp_ns: int) -> None:
        """After sample k: every ``steps_per_diag`` samples the diagnostics, every SUMMARY_S
        seconds of samples a summary line at INFO; in a realtime process in the sampler's
        slack (``in_slack``), not between a sample and its command."""
        if k % self.steps_per_diag == 0:
            in_slack(self, functools.partial(self._report, k, stamp_ns), DIAG_COST_S)

    def _report(self, k: int, stamp_ns: int) -> None:
        self.publish_diagnostics(stamp_ns)
        if k % (SUMMARY_S * self.steps_per_diag) == 0:
            self.get_logger().info(summary_line(k * self.period_ns * 1e-9, k,
                                                self.summary_values()))

    def publish_diagnostics(self, stamp_ns: int) -> None:
        """/diagnostics at ``stamp_ns`` (each source its own)."""
        raise NotImplementedError

    def summary_values(self) -> dict:
        """What the summary line says (label -> value)."""
        raise NotImplementedError

    # -- safety -----------------------------------------------------------------------------
    def on_estop(self, msg: Bool) -> None:
        """/trms/estop true: latch the e-stop (0 V until the faults are reset)."""
        if msg.data:
            self.supervisor.estop()
            self.get_logger().warn('e-stop: 0 V until /trms/reset_faults')

    def check_writers(self, deadline_ns=None) -> None:
        """More writers on the command topic than the run expects: 0 V, latched, named."""
        infos = self.get_publishers_info_by_topic(self.sub_cmd.topic_name)
        if len(infos) <= self.command_writers:
            return
        names = ', '.join(sorted(f'{i.node_namespace.rstrip("/")}/{i.node_name}'
                                 for i in infos))
        if not self.supervisor.writers:
            self.get_logger().error(
                f'{len(infos)} writers on {self.sub_cmd.topic_name} ({names}), '
                f'{self.command_writers} expected: 0 V until /trms/reset_faults')
        self.supervisor.writers_fault(f'{len(infos)} on {self.sub_cmd.topic_name}, '
                                      f'{self.command_writers} expected: {names}')

    def reset_supervisor(self) -> tuple:
        """Clear the latched faults if the state allows it: (ok, text)."""
        raise NotImplementedError

    def on_reset_faults(self, request, response):
        """/trms/reset_faults: clear the latched faults if the state allows it, with the reason."""
        ok, text = self.reset_supervisor()
        response.success, response.message = ok, text
        self.get_logger().info(f'reset_faults: {text}')
        return response

    def validate_live(self, p: dict, names) -> None:
        """Refuse a live change (``p``: every live value, the change included) by raising
        ConfigError. The base checks the safety limits as a whole (envelope in order)."""
        safety_config_from_params(p)

    def apply_live(self, p: dict, names) -> None:
        """Put an accepted live change into effect. The base applies the safety limits."""
        self.supervisor.config = safety_config_from_params(p)
