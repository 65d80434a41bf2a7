"""Plant simulator node: the TRMS core behind the topics of docs/architecture.md.

Timing modes (parameter ``mode``):

- ``lockstep``: the node owns simulated time. It publishes ``/clock`` and measurement k, waits for
  the command whose stamp equals measurement k's, applies it over one period, steps, and goes on.
  A command that does not come within ``lockstep_timeout`` (wall seconds) counts a deadline miss
  and the step proceeds with what the safety supervisor allows.
- ``realtime``: the node steps on absolute wall-clock deadlines (no drift); each period it
  publishes the measurement and applies the latest valid command (zero-order hold). A command
  answering sample k-1 that has not arrived by deadline k counts as late. The samples are
  taken by the process's spinner (``ros_spinner.Spinner``) on the executor's thread, between
  callbacks: no second Python thread, so nothing waits for the GIL.

Both modes start when the graph is connected (the ``start_*peers`` counts of subscribers and
publishers, then ``start_delay``), or exit with code 3 after ``start_timeout``.

Safety (docs/plant.md) is the :class:`~trms_interface.safety.SafetySupervisor`; ``/trms/estop``
latches a fault, the ``/trms/reset_faults`` service clears it. ``/diagnostics`` every second of
plant time (every ``rate_hz`` steps, so lockstep runs stay reproducible).
"""
from __future__ import annotations

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from trms_interface.faults import parse_faults, with_encoder_faults
from trms_interface.safety import SafetySupervisor
from trms_interface.source_node_base import SourceNode, safety_config_from_params, safety_values
from trms_common import ros_messages
from trms_common.ros_diagnostics import ERROR, OK, WARN, diagnostic_status
from trms_common.ros_entry import node_main
from trms_common.ros_qos import READER_QOS, SENSOR_QOS
from trms_common.ros_parameters import declare_parameters
from trms_common.parameters import config_values, parse_yaml
from trms_common.timing import LatencyStats, raise_priority
from trms_common.node_bus import IN_ORDER, LocalPublisher

from .model import TrmsPlant
from .params import PlantConfig
from .node_parameters import PLANT_PARAMETERS


def plant_config_from_params(p: dict) -> PlantConfig:
    """Node parameters (plain values) -> PlantConfig."""
    return PlantConfig.from_mapping(config_values(PLANT_PARAMETERS, p, 'plant'))


def parameter_table() -> tuple:
    """The node's parameters, one declaration each (``trms params plant`` prints them)."""
    return PLANT_PARAMETERS


class PlantNode(SourceNode):
    """The plant simulator, as a node (``/trms/plant``).

    Subscribes ``/trms/command``, ``/trms/estop`` and serves ``/trms/reset_faults``; publishes
    ``/trms/measurement``, ``/trms/applied_command``, ``/trms/state/truth``, ``/diagnostics``
    and, in lockstep, ``/clock``. Parameters:
    :data:`~trms_plant.node_parameters.PLANT_PARAMETERS` (``config/plant.yaml`` documents
    them); the safety limits are live. Wiring only: parameters, publishers, subscriptions;
    the work is in the cores.
    """

    def __init__(self, node_name: str = 'plant', *, namespace: str = 'trms', **kwargs):
        # composable: context, parameter_overrides, ... go to Node (trms_bringup.container)
        super().__init__(node_name, namespace=namespace, **kwargs)
        p = declare_parameters(self, PLANT_PARAMETERS)
        self.mode = p['mode']
        rate = p['rate_hz']
        self.period_ns = int(round(1e9 / rate))
        self.dt = self.period_ns * 1e-9
        self.steps_per_diag = max(1, int(round(rate)))
        duration = p['duration']
        self.max_steps = int(round(duration / self.dt)) if duration > 0 else 0
        self.lockstep_timeout = p['lockstep_timeout']
        self.start_clock_peers = p['start_clock_peers']
        self.start_state_peers = p['start_state_peers']
        config = plant_config_from_params(p)
        self.plant = with_encoder_faults(
            TrmsPlant(config, np.random.default_rng(int(p['seed']))),
            parse_faults(parse_yaml(p['faults'], 'faults')), config.sensor.device_counts)
        self.safety = self.supervisor = SafetySupervisor(safety_config_from_params(p))

        self.k = 0                          # index of the current sample
        self.t0_ns = 0                      # stamp of sample 0
        self.y = self.plant.measure()       # measurement k
        self.waiting = False
        self.wait_since = 0.0
        self.started = False
        self.done = False
        self.exit_code = 0
        self.deadline_misses = 0
        self.late_commands = 0
        self.stale_commands = 0
        self.pending = None                 # realtime: (stamp_ns, u1, u2) from the callback
        self.held = None                    # realtime: the one put by for the open period
        self.answered_ns = -1               # realtime: stamp of the newest command received

        # Realtime: the sample is handed to the readers of the process inside publish(), after
        # what the bus held (IN_ORDER); lockstep keeps its chain queued.
        sample_at_once = IN_ORDER if self.mode == 'realtime' else None
        self.pub_meas = LocalPublisher(self, JointState, 'measurement', SENSOR_QOS,
                                       at_once=sample_at_once)
        self.pub_applied = LocalPublisher(self, JointState, 'applied_command', SENSOR_QOS)
        self.pub_truth = LocalPublisher(self, JointState, 'state/truth', SENSOR_QOS,
                                        at_once=sample_at_once)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.pub_clock = (LocalPublisher(self, Clock, '/clock', SENSOR_QOS)
                          if self.mode == 'lockstep' else None)
        self.sub_cmd = ros_messages.command_reader().subscribe(
            self, 'command', self.on_command, READER_QOS)
        self.init_source(p, PLANT_PARAMETERS)

        self.w_meas = ros_messages.measurement_writer()
        self.w_applied = ros_messages.command_writer()
        self.w_truth = ros_messages.StateWriter()
        self.w_clock = ros_messages.ClockWriter()

        self.next_sample_ns = None          # realtime: monotonic ns of the next sample
        self.step_due = False               # realtime: the period opened by sample() to step
        self.truth_first = False
        self.rt_priority = p['rt_priority']
        self.rt_process_priority = p['rt_process_priority']
        self.latency = LatencyStats(self.period_ns)     # realtime: sample -> command arrival
        # realtime: the answer, from the wake-up for a sample to its command (1-us bins)
        self.answer = LatencyStats(self.period_ns, bin_ns=1_000)
        self.woke_ns = 0
        self.in_sample = False
        self.prepared = None                # realtime: sample_bytes() of the next sample
        self.scheduling = 'normal'          # the stepping thread's, once it runs
        self.create_timer(0.005, self.tick)
        self.get_logger().info(
            f'{self.mode} at {rate:g} Hz, {self.plant.config.fidelity} fidelity, '
            f'parameters {self.plant.params.name}')

    # -- callbacks ------------------------------------------------------------------------------
    def on_command(self, msg: JointState) -> None:
        """A command (V) on /trms/command: realtime, the newest one held for the next step;
        lockstep, the one stamped with the sample awaited lets the plant step (others are
        counted stale)."""
        stamp = ros_messages.stamp_to_ns(msg.header.stamp)
        u1, u2 = ros_messages.efforts(msg)
        if self.mode == 'realtime':
            self.pending = (stamp, u1, u2)
            self.latency.add(self.get_clock().now().nanoseconds - stamp)
            if self.step_due:
                self.answer.add(time.monotonic_ns() - self.woke_ns)
                if not self.in_sample:
                    self.step_period()
            return
        if not self.waiting or stamp != self.t0_ns + self.k * self.period_ns:
            self.stale_commands += 1
            return
        self.safety.command(self.k * self.period_ns * 1e-9, u1, u2)
        self.cycle()

    def reset_supervisor(self) -> tuple:
        """Clear the latched faults if the last angles are inside the envelope: (success,
        message)."""
        return self.safety.reset_faults(self.y[0], self.y[1], self.k * self.period_ns * 1e-9)

    def apply_live(self, p: dict, names) -> None:
        """The live parameters changed: the safety limits and the lockstep timeout."""
        super().apply_live(p, names)
        self.lockstep_timeout = p['lockstep_timeout']

    # -- lockstep -------------------------------------------------------------------------------
    def tick(self) -> None:
        """Start when the graph is connected; in lockstep, count a miss when a command is late."""
        now = time.monotonic()
        if self.done:
            return
        if not self.started:
            state = self.poll_gate(now)
            if state == 'open':
                self.started = True
                self.start()
            elif state == 'timeout':
                self.get_logger().error('the graph did not connect within start_timeout '
                                        '(no controller?); exiting')
                self.exit_code, self.done = 3, True
            return
        if self.waiting and now - self.wait_since > self.lockstep_timeout:
            self.deadline_misses += 1
            self.cycle()

    def gate_checks(self) -> list:
        """What the start gate waits for: the shared checks, the truth's readers and, in
        lockstep, /clock's."""
        checks = super().gate_checks() + [
            ('/trms/state/truth readers', self.pub_truth.get_subscription_count(),
             self.start_state_peers)]
        if self.pub_clock is not None:
            checks.append(('/clock readers', self.pub_clock.get_subscription_count(),
                           self.start_clock_peers))
        return checks

    def choose_lead(self) -> None:
        """The topic the controller (or the estimator) reads goes first: the one with more
        subscribers (the recorder takes both). Looked at again with each diagnostics: a
        reader that only starts the run (the reference's first measurement) leaves."""
        self.truth_first = (self.pub_truth.get_subscription_count()
                            > self.pub_meas.get_subscription_count())

    def start(self) -> None:
        """The gate opened: sample 0 out, lockstep or realtime."""
        self.choose_lead()
        self.get_logger().info(
            'sample 0 out: ' + ('waiting for each command (lockstep)' if self.mode == 'lockstep'
                                else 'stepping on the wall clock (realtime)')
            + (f', {self.max_steps} steps' if self.max_steps else ', until stopped'))
        if self.mode == 'lockstep':
            self.publish_sample()
            self.waiting, self.wait_since = True, time.monotonic()
            return
        # Sample k is taken at start + k periods (monotonic) and stamped t0 + k periods (ROS
        # time): both read here, together, so that a stamp is the instant of its sample. The
        # spinner of the process (ros_spinner.Spinner) calls sample() at each deadline, on the
        # executor's own thread.
        self.scheduling = raise_priority(self.rt_priority)
        if self.scheduling.startswith('normal ('):
            self.get_logger().warn(f'rt_priority {self.rt_priority}: {self.scheduling}')
        self.start_mono_ns = time.monotonic_ns()
        self.t0_ns = self.get_clock().now().nanoseconds
        self.next_sample_ns = self.start_mono_ns

    def cycle(self) -> None:
        """Apply what the supervisor allows over [t_k, t_k+1), step, publish sample k+1."""
        self.waiting = False
        applied = self.advance(publish=False)
        if self.max_steps and self.k >= self.max_steps:
            self.pub_applied.publish(applied)
            self.finish()
            return
        # Sample k+1 first: the applied voltage of k is for the recorder and the estimator,
        # which needs sample k+1 as well.
        self.publish_sample()
        self.pub_applied.publish(applied)
        self.waiting, self.wait_since = True, time.monotonic()

    # -- realtime -------------------------------------------------------------------------------
    def sample(self) -> None:
        """Realtime sample k, due at ``next_sample_ns`` (absolute deadlines start + k periods:
        no drift). A wake-up later than a period counts a deadline miss; the samples missed
        meanwhile are taken at once, one per call, so the grid is kept.

        Only what the control chain waits for happens before the answer: sample k goes out
        (its bytes made after the step that reached it; the topic the controller or the
        estimator reads first) and the newest command is put by for the period. In one
        process the sample is handed to its readers inside ``publish``, after what the bus
        still held (``IN_ORDER``: the reference, the applied voltage), so the chain runs and
        the controller's command (``AHEAD``) comes back within this call; the period is then
        stepped here. Otherwise (readers in other processes) the supervisor's work for the
        period, the step to t_k+1 and the applied-command message wait until the command
        answering sample k has come (:meth:`on_command`), or the next deadline. The answer
        waits for as little as it can: a stall of the machine that comes in the middle of it
        makes it late (docs/performance.md)."""
        if self.step_due:
            self.step_period()
            if self.done:
                return
        deadline = self.next_sample_ns
        self.woke_ns = time.monotonic_ns()
        if self.woke_ns - deadline > self.period_ns:
            self.deadline_misses += 1
        self.held, self.pending = self.pending, None
        self.step_due = self.in_sample = True
        try:
            self.publish_sample()
        finally:
            self.in_sample = False
        self.next_sample_ns = deadline + self.period_ns
        if self.pending is not None:        # answered inside publish_sample (at_once)
            self.step_period()

    @property
    def awaiting_reply(self) -> bool:
        """Realtime: sample k is out and its command has not come (ros_spinner.Spinner)."""
        return self.step_due

    def step_period(self) -> None:
        """Realtime: the period that :meth:`sample` opened: the command put by then goes to the
        supervisor (a late one counted), x_k -> x_k+1 under the voltage it allows, the
        applied-command message (stamp k), and sample k+1's bytes made."""
        self.step_due = False
        period = self.period_ns
        t = self.k * period * 1e-9
        held, self.held = self.held, None
        if held is not None:
            self.safety.command(t, held[1], held[2])
            self.answered_ns = held[0]
        if (self.k > 0 and self.answered_ns < self.t0_ns + (self.k - 1) * period
                and self.safety.last_valid_time is not None):
            self.late_commands += 1
        self.safety.sample(t, self.y[0], self.y[1])
        u = self.safety.output(t, self.y[0], self.y[1])
        self.pub_applied.publish(self.w_applied.fill(self.t0_ns + self.k * period, u))
        self.step(u)
        if self.max_steps and self.k >= self.max_steps:
            self.next_sample_ns = None
            self.finish()
            return
        self.prepared = self.sample_bytes()     # sample k+1's, ready for its deadline

    # -- shared ---------------------------------------------------------------------------------
    def publish_sample(self) -> None:
        """Publish the measurement, truth and /clock of sample k.

        What the controller (or the estimator) waits for goes first; /clock last, since the
        reference node publishes a period ahead of it in lockstep (its ``lead``)."""
        prepared, self.prepared = self.prepared, None
        if prepared is None or prepared[0] != self.k:
            prepared = self.sample_bytes()
        _, stamp, meas, truth = prepared
        if self.truth_first:
            self.pub_truth.publish(truth)
            self.pub_meas.publish(meas)
        else:
            self.pub_meas.publish(meas)
            self.pub_truth.publish(truth)
        if self.pub_clock is not None:
            self.pub_clock.publish(self.w_clock.fill(stamp))

    def sample_bytes(self) -> tuple:
        """Sample k's (k, stamp, measurement bytes, truth bytes): realtime, made right after
        the step that reaches x_k, so the deadline only has to send them."""
        stamp = self.t0_ns + self.k * self.period_ns
        return (self.k, stamp, self.w_meas.fill(stamp, self.y),
                self.w_truth.fill(stamp, self.plant.x))

    def advance(self, publish: bool = True):
        """Supervisor output for sample k, applied over one period; then k -> k+1. Returns
        the applied-command message (published here unless ``publish`` is false)."""
        t = self.k * self.period_ns * 1e-9
        stamp = self.t0_ns + self.k * self.period_ns
        self.safety.sample(t, self.y[0], self.y[1])
        u = self.safety.output(t, self.y[0], self.y[1])
        applied = self.w_applied.fill(stamp, u)
        if publish:
            self.pub_applied.publish(applied)
        self.step(u)
        return applied

    def step(self, u) -> None:
        """Apply ``u`` over [t_k, t_k+1) and integrate: k -> k+1."""
        self.plant.step(self.k * self.period_ns * 1e-9, self.dt, u[0], u[1])
        self.k += 1
        self.y = self.plant.measure()
        self.report(self.k, self.t0_ns + self.k * self.period_ns)

    def finish(self) -> None:
        """The run's length reached: the last diagnostics, and done."""
        if self.k % self.steps_per_diag:
            self.publish_diagnostics(self.t0_ns + self.k * self.period_ns)
        self.get_logger().info(f'done after {self.k} steps ({self.k * self.dt:.3f} s)')
        self.done = True

    def publish_diagnostics(self, stamp_ns: int) -> None:
        """/diagnostics at ``stamp_ns``: faults, timing, counters, the safety's and the loop's
        figures."""
        self.choose_lead()
        s = self.safety
        level = ERROR if s.faulted else (WARN if self.deadline_misses or self.late_commands
                                         else OK)
        msg = DiagnosticArray()
        ros_messages.ns_to_stamp(stamp_ns, msg.header.stamp)
        msg.status.append(diagnostic_status(
            'trms/plant', 'trms_plant_sim', level,
            f'faults: {s.fault_text()}',
            {'mode': self.mode, 'scheduling': self.scheduling, 'steps': self.k,
             'plant_time_s': self.k * self.dt,
             'rate_hz': 1.0 / self.dt, 'deadline_misses': self.deadline_misses,
             'late_commands': self.late_commands, 'stale_commands': self.stale_commands,
             **safety_values(s), 'stop_hits': self.plant.stop_hits, **self.latency_values()}))
        self.pub_diag.publish(msg)

    def summary_values(self) -> dict:
        """The periodic summary line's values: faults, deadline misses, late commands (realtime:
        the on-time share)."""
        values = {'faults': self.safety.fault_text(), 'deadline misses': self.deadline_misses,
                  'late commands': self.late_commands}
        if self.mode == 'realtime':
            values['on time'] = f'{self.latency.summary()["on_time_fraction"]:.3f}'
        return values

    def latency_values(self) -> dict:
        """Realtime: the loop's latency figures for the diagnostics (none in lockstep): from
        the sample's instant to its command, and the answer (from the wake-up for the sample to
        its command: what the graph adds to the wake-up's delay)."""
        if self.mode != 'realtime':
            return {}
        a = self.answer
        return {**{f'loop_{k}': v for k, v in self.latency.summary().items()},
                **{f'loop_answer_p{q}_us': a.percentile_us(q) for q in (50, 90, 99)}}

    def close(self) -> None:
        """No further realtime sample (the spinner stops asking)."""
        self.next_sample_ns = None


main = node_main('plant_node', PlantNode)


if __name__ == '__main__':
    raise SystemExit(main())
