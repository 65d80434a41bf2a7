"""What the plant node and the bridge node share: the two sources of the graph's samples
(the plant's and the bridge's base class, parameters and safety surface).

Both publish ``/trms/measurement`` and ``/trms/applied_command``, obey ``/trms/command``
through a :class:`~trms_plant.safety.SafetySupervisor`, and offer the same safety surface:

- ``/trms/estop`` (``std_msgs/Bool``, true: 0 V, latched), open to every writer;
- the ``/trms/reset_faults`` service (``std_srvs/Trigger``), the only way back from a latch;
- the live safety parameters (``LIVE``), validated before they apply, refused with the reason;
- the start gate: sample 0 waits until the peers the run expects are matched.

A subclass sets ``self.supervisor`` (its SafetySupervisor) and defines
:meth:`reset_supervisor`; it may extend :meth:`gate_checks` and :meth:`apply_live`.
"""
from __future__ import annotations

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from trms_common.config import ConfigError, as_float
from trms_common.node_runtime import (RT_PRIORITY_PARAMETER, StartGate, live_values,
                                      missing_peers)

from .safety import SafetyConfig

START_DELAY_S = 2.0          # see start_delay below
SUMMARY_S = 10               # a summary line at INFO every this many seconds of sample time
# The parameters both sources declare, name: (default, description). Defaults only; the
# lab's values live in config/plant.yaml.
SOURCE_PARAMETERS = {
    'rate_hz': (1000.0, 'loop rate (Hz)'),
    'duration': (0.0, 'stop after this much plant time (s); 0 runs until stopped'),
    'u_max': (2.5, 'input clamp (V)'),
    'watchdog_timeout': (0.1, 'no valid command for this long (s) -> 0 V and a fault'),
    'latch_watchdog': (True, 'watchdog fault stays until /trms/reset_faults'),
    'pitch_envelope': ([-1.1, 1.1], 'pitch outside -> 0 V and a latched fault (rad)'),
    'yaw_envelope': ([-2.9, 2.9], 'yaw outside -> 0 V and a latched fault (rad)'),
    'start_peers': (1, 'measurement subscribers to wait for before sample 0'),
    'start_command_peers': (1, 'command publishers to wait for (the controller)'),
    'start_applied_peers': (0, 'applied_command subscribers to wait for (an estimator)'),
    # The gate sees a reader matched from the writer's side; the reader may take longer to
    # match the writer (Fast DDS discovery is asymmetric), and drops what comes before. On a
    # loaded two-core machine that took over 2 s once (an observer missed 2412 samples).
    'start_delay': (START_DELAY_S, 'wall seconds between the peers appearing and sample 0'),
    'start_timeout': (30.0, 'wall seconds to wait for the peers (0: forever)'),
    'rt_priority': RT_PRIORITY_PARAMETER,
}
# Parameters that may change while the node runs (the others need a restart).
SAFETY_LIVE = ('u_max', 'watchdog_timeout', 'latch_watchdog', 'pitch_envelope', 'yaw_envelope')


def safety_config_from_params(p: dict) -> SafetyConfig:
    return SafetyConfig.from_values(p['u_max'], p['watchdog_timeout'], p['latch_watchdog'],
                                    p['pitch_envelope'], p['yaw_envelope'])


def safety_values(s) -> dict:
    """The supervisor's counters and states for ``/diagnostics`` (one set of keys for both
    sources)."""
    return {'accepted_commands': s.accepted, 'rejected_commands': s.rejected,
            'clamped_commands': s.clamped, 'saturated_steps': s.saturated_steps,
            'zeroed_steps': s.zeroed_steps, 'watchdog': s.watchdog,
            'watchdog_trips': s.watchdog_trips, 'envelope': s.envelope, 'estop': s.estopped}


class SourceNode(Node):
    """Base of the plant and bridge nodes (see the module docstring)."""

    LIVE = SAFETY_LIVE

    def init_source(self, p: dict) -> None:
        """After the parameters are declared (``p``) and ``self.supervisor`` is set: the
        start gate, the e-stop, the reset service and the live-parameter check."""
        self.start_peers = int(p['start_peers'])
        self.start_command_peers = int(p['start_command_peers'])
        self.start_applied_peers = int(p['start_applied_peers'])
        self.gate = StartGate(self.peers_missing,
                              as_float(p['start_delay'], 'start_delay', minimum=0.0),
                              as_float(p['start_timeout'], 'start_timeout', minimum=0.0),
                              log=self.get_logger().info)
        self.create_subscription(Bool, 'estop', self.on_estop, 10)
        self.create_service(Trigger, 'reset_faults', self.on_reset_faults)
        self.add_on_set_parameters_callback(self.on_set_parameters)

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
        return missing_peers(self.gate_checks())

    # -- safety -----------------------------------------------------------------------------
    def on_estop(self, msg: Bool) -> None:
        if msg.data:
            self.supervisor.estop()
            self.get_logger().warn('e-stop: 0 V until /trms/reset_faults')

    def reset_supervisor(self) -> tuple:
        """Clear the latched faults if the state allows it: (ok, text)."""
        raise NotImplementedError

    def on_reset_faults(self, request, response):
        ok, text = self.reset_supervisor()
        response.success, response.message = ok, text
        self.get_logger().info(f'reset_faults: {text}')
        return response

    def apply_live(self, p: dict) -> None:
        """Validate and apply a live change (``p``: every ``LIVE`` value, the change
        included); raise ConfigError to refuse it. The base applies the safety limits."""
        self.supervisor.config = safety_config_from_params(p)

    def on_set_parameters(self, params) -> SetParametersResult:
        refusal, p = live_values(self, params, self.LIVE)
        if refusal is not None:
            return refusal
        try:
            safety_config_from_params(p)
            self.apply_live(p)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)
