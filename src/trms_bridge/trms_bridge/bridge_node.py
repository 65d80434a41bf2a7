"""Bridge node: the physical rig (or its emulator) behind the plant node's topics.

It publishes and subscribes exactly like the plant node in realtime mode: ``/trms/measurement``
and ``/trms/applied_command`` out, ``/trms/command`` and ``/trms/estop`` in, the
``/trms/reset_faults`` service, and ``/diagnostics`` under the plant's status name
(``trms/plant``, hardware id ``trms_bridge``), so the rest of the graph cannot tell sim from
rig. The device is the clock master: each SENSOR frame is one sample (see
``docs/bridge-protocol.md``).

The port is read on the executor's own thread, between callbacks: the node is a sampler of its
process's spinner (``trms_common.ros_spinner.Spinner``), which calls :meth:`sample` (a look at
the port) when a frame is due (a period after the last was sent, a little early) and then every
``POLL_NS`` until it has come. So in a container the bridge, the controller and the recorder
share one thread, and no serial thread fights the executor for the interpreter lock. For each
SENSOR frame (:mod:`.protocol`) :class:`~trms_bridge.core.BridgeCore` gives the measurement
and the applied voltages; the ACTUATOR frame for the next period goes out when the command
answering the sample comes (or with the next sample, if it has not come by then). A lost
port (cable pulled, device reset, emulator closed) is a fault in ``/diagnostics``, not a
crash: the node retries every ``reconnect_period`` and carries on when the port returns; the
safety supervisor's latched watchdog keeps the outputs at 0 V until ``/trms/reset_faults``.
"""
from __future__ import annotations

import time

import serial
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState

from trms_common import ros_messages
from trms_common.ros_diagnostics import ERROR, OK, WARN, diagnostic_status
from trms_common.ros_entry import node_main
from trms_common.ros_qos import READER_QOS, SENSOR_QOS
from trms_common.ros_parameters import declare_parameters
from trms_common.config import ConfigError
from trms_common.timing import LatencyStats, raise_priority
from trms_common.node_bus import IN_ORDER, LocalPublisher
from trms_interface.source_node_base import SourceNode, safety_config_from_params, safety_values

from . import protocol as pr
from .calibration import AxisCalibration, Calibration
from .core import BridgeCore, hello_mismatches
from .node_parameters import BRIDGE_PARAMETERS

HEARTBEAT_S = 0.1
POLL_NS = 50_000            # between two looks at the port while a frame is due
# The first look: this long before a period after the last frame. Frames were read at the due
# instant + 51 us (median; 1st percentile -6 us) with a first look 200 us early, after three
# looks for nothing: at 50 us the bridge takes 1.0 looks a frame instead of 3.3, the executor
# 6.5 turns a period instead of 8.9, and the slack after a reply is 0.15 ms longer.
EARLY_NS = 50_000
IDLE_POLL_NS = 2_000_000    # no frames coming (before HELLO, a silent device)


def parameter_table() -> tuple:
    """The node's parameters, one declaration each (``trms params bridge`` prints them)."""
    return BRIDGE_PARAMETERS


def calibration_from_params(p: dict) -> Calibration:
    """The encoders' calibration from the node's ``<axis>_*`` parameters; ConfigError naming the
    axis."""
    axes = {}
    for axis in ('pitch', 'yaw'):
        try:
            axes[axis] = AxisCalibration(int(p[f'{axis}_counts_per_turn']),
                                         int(p[f'{axis}_sign']), int(p[f'{axis}_offset']))
        except (ConfigError, TypeError, ValueError) as exc:
            raise ConfigError(f'{axis} calibration: {exc}') from None
    return Calibration(**axes)


class BridgeNode(SourceNode):
    """The rig's microcontroller behind a serial port, as a node (``/trms/plant``, hardware id
    ``trms_bridge``).

    Subscribes ``/trms/command``, ``/trms/estop`` and serves ``/trms/reset_faults``; publishes
    ``/trms/measurement`` (calibrated encoder angles), ``/trms/applied_command`` (what the
    device applied) and ``/diagnostics``. Parameters:
    :data:`~trms_bridge.node_parameters.BRIDGE_PARAMETERS` (the port, the calibration, the
    safety limits, which are live, and the start gate).
    """
    def __init__(self, node_name: str = 'bridge', *, namespace: str = 'trms', **kwargs):
        # composable: context, parameter_overrides, ... go to Node (trms_bringup.container)
        super().__init__(node_name, namespace=namespace, **kwargs)
        p = declare_parameters(self, BRIDGE_PARAMETERS)
        rate = p['rate_hz']
        self.period_ns = int(round(1e9 / rate))
        duration = p['duration']
        self.max_steps = int(round(duration * rate)) if duration > 0 else 0
        self.steps_per_diag = max(1, int(round(rate)))
        self.port_name = p['port']
        self.baud = p['baud']
        self.reconnect_period = p['reconnect_period']
        self.zero = p['zero_at_start']
        self.zero_samples = p['zero_samples']
        self.zero_tolerance = p['zero_tolerance']
        self.core = BridgeCore(calibration_from_params(p), safety_config_from_params(p))
        self.supervisor = self.core.safety
        self.decoder = pr.FrameDecoder()
        self.rt_priority = p['rt_priority']
        self.latency = LatencyStats(self.period_ns)     # sample -> command arrival
        self.scheduling = None              # the spinner thread's, from the first poll
        self.started = False
        self.done = False
        self.exit_code = 0
        self.k = 0                          # samples published
        self.connected = False
        self.connects = 0
        self.port_faults = 0
        self.last_error = ''
        self.hello = None
        self.rest = []                      # counts collected for zeroing
        self.zeroed = not self.zero

        # The measurement is what the chain answers: handed to the readers of the process
        # inside publish(), after what the bus held (the bus's IN_ORDER), so the command
        # comes back within on_frame.
        self.pub_meas = LocalPublisher(self, JointState, 'measurement', SENSOR_QOS,
                                       at_once=IN_ORDER)
        self.pub_applied = LocalPublisher(self, JointState, 'applied_command', SENSOR_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.sub_cmd = ros_messages.command_reader().subscribe(
            self, 'command', self.on_command, READER_QOS)
        self.init_source(p, BRIDGE_PARAMETERS)
        self.w_meas = ros_messages.measurement_writer()
        self.w_applied = ros_messages.command_writer()
        self.create_timer(1.0, self.on_diag_timer)
        self.port = None
        self.retry_ns = 0                   # monotonic ns of the next attempt to open the port
        self.last_beat = 0.0
        self.last_frame_ns = None           # monotonic ns of the last SENSOR frame
        self.frame_due_ns = 0               # monotonic ns at which the next one is due
        # The spinner's sampler protocol: the next look at the port (None: no more), and
        # whether a measurement is out whose command has not come (slack tasks wait).
        self.next_sample_ns = time.monotonic_ns()
        self.awaiting_reply = False
        self.out_stamp_ns = 0               # stamp of the last measurement published
        self.get_logger().info(f'bridge on {self.port_name} at {rate:g} Hz')

    # -- ROS side -------------------------------------------------------------------------------
    def on_command(self, msg: JointState) -> None:
        """A command (V): to the core (the supervisor checks it), its latency counted; the
        sample it answers is replied."""
        u1, u2 = ros_messages.efforts(msg)
        stamp = ros_messages.stamp_to_ns(msg.header.stamp)
        self.latency.add(self.get_clock().now().nanoseconds - stamp)
        t = time.monotonic()
        self.core.command(t, stamp, u1, u2)
        if stamp >= self.out_stamp_ns:
            self.awaiting_reply = False
        if self.port is not None and self.active:
            frame = self.core.reply(t, stamp)
            if frame is not None:
                self.write(frame)

    @property
    def active(self) -> bool:
        """Samples go out and commands reach the device: the graph connected, not done."""
        return self.started and not self.done

    def on_estop(self, msg) -> None:
        """The e-stop: latched, and 0 V sent to the device at once."""
        super().on_estop(msg)
        if msg.data and self.port is not None:
            self.write(self.core.actuator_frame((0.0, 0.0), enable=False))   # now, not next

    def reset_supervisor(self) -> tuple:
        """Clear the latched faults if the angles allow it and the encoders are zeroed:
        (success, message)."""
        if not self.zeroed:
            return False, ('the encoders are being zeroed (the beam at rest for '
                           f'{self.zero_samples} samples) after the device restarted; try again '
                           'when the log says "zeroed at rest"')
        return self.core.reset_faults(time.monotonic())

    def on_diag_timer(self) -> None:
        # Samples drive the diagnostics; without samples (port lost) this timer does.
        """Diagnostics while there are no samples to drive them (port lost, before the start)."""
        if not self.connected or not self.started:
            self.publish_diagnostics(self.get_clock().now().nanoseconds)

    # -- serial side ----------------------------------------------------------------------------
    def open_port(self):
        # Never blocks: the spinner's thread reads what is there and comes back.
        """Open the serial port without blocking, the link's state reset (and zeroing armed);
        the port."""
        port = serial.Serial(self.port_name, self.baud, timeout=0, write_timeout=0.05)
        port.reset_input_buffer()
        self.core.link_reset()
        self.decoder.reset()
        self.rest = []
        self.zeroed = not self.zero
        port.write(self.core.frame(pr.HelloRequest()))
        return port

    def sample(self) -> None:
        """A look at the port (the spinner calls it at ``next_sample_ns``): open it if it is
        closed, take the frames that have come, send a heartbeat when one is due, and say
        when to look next."""
        if self.scheduling is None:
            self.scheduling = raise_priority(self.rt_priority)
            if self.scheduling.startswith('normal ('):
                self.get_logger().warn(f'rt_priority {self.rt_priority}: {self.scheduling}')
        now = time.monotonic_ns()
        if self.port is None:
            if now < self.retry_ns:
                self.next_sample_ns = self.retry_ns
                return
            try:
                self.port = self.open_port()
            except (serial.SerialException, OSError, ValueError) as exc:
                self.lost(f'cannot open {self.port_name}: {exc}')
                self.retry_ns = self.next_sample_ns = now + int(self.reconnect_period * 1e9)
                return
            self.connected = True
            self.connects += 1
            self.last_frame_ns = None
            self.get_logger().info(f'connected to {self.port_name}'
                                   + (f' (reconnection {self.connects - 1})'
                                      if self.connects > 1 else ''))
        port = self.port
        try:
            waiting = port.in_waiting
            frames = self.decoder.feed(port.read(waiting)) if waiting else []
            for f in frames:
                if self.on_frame(port, f):
                    self.last_frame_ns = now
            if now * 1e-9 - self.last_beat > HEARTBEAT_S:
                port.write(self.core.frame(pr.Heartbeat(int(now // 1_000_000) & 0xFFFFFFFF)))
                self.last_beat = now * 1e-9
        except (serial.SerialException, OSError) as exc:
            self.port_lost(exc, now)
            return
        if self.done:
            self.next_sample_ns = None
            self.close_port(disable=True)
            return
        if self.last_frame_ns is None or now - self.last_frame_ns > 4 * self.period_ns:
            self.next_sample_ns = now + IDLE_POLL_NS         # no stream (yet)
        elif self.last_frame_ns == now:       # a frame now: look again just before the next
            self.next_sample_ns = max(now + POLL_NS, self.frame_due_ns - EARLY_NS)
        else:
            self.next_sample_ns = now + POLL_NS

    def write(self, frame: bytes) -> None:
        """A frame to the device from a callback (the port is open)."""
        try:
            self.port.write(frame)
        except (serial.SerialException, OSError) as exc:
            self.port_lost(exc, time.monotonic_ns())

    def port_lost(self, exc: Exception, now: int) -> None:
        """The port failed: closed, reported, retried after ``reconnect_period``."""
        self.close_port()
        self.lost(f'lost {self.port_name}: {exc}')
        self.retry_ns = self.next_sample_ns = now + int(self.reconnect_period * 1e9)

    def close_port(self, disable: bool = False) -> None:
        """Close the port (with ``disable``, 0 V and outputs off sent first)."""
        port, self.port = self.port, None
        if port is None:
            return
        try:
            if disable:
                port.write(self.core.actuator_frame((0.0, 0.0), enable=False))
            port.close()
        except (serial.SerialException, OSError):
            pass

    def lost(self, why: str) -> None:
        """Record why the link is down (logged once per loss)."""
        if self.connected or not self.last_error:
            self.port_faults += 1
            self.get_logger().error(f'{why}; retrying every {self.reconnect_period:g} s')
        self.connected = False
        self.last_error = why

    def check_hello(self, h) -> None:
        """Log what the device says it is, and what differs from this bridge's parameters."""
        log = self.get_logger()
        log.info(f'device: firmware {h.firmware_major}.{h.firmware_minor}, protocol '
                 f'{h.protocol}, {h.rate_hz} Hz, watchdog {h.watchdog_ms} ms, counts per turn '
                 f'{h.pitch_counts_per_turn} / {h.yaw_counts_per_turn}')
        for level, line in hello_mismatches(h, round(1e9 / self.period_ns),
                                            self.core.calibration):
            getattr(log, level)(line)

    def on_frame(self, port, f) -> bool:
        """One frame from the device; True for a SENSOR frame."""
        body = f.body
        if isinstance(body, pr.Hello):
            if body != self.hello:
                self.check_hello(body)
            self.hello = body
            return False
        if not isinstance(body, pr.Sensor):
            return False
        if not self.zeroed:
            self.collect_rest(body)
        if not self.started and self.zeroed:
            state = self.poll_gate()
            if state == 'open':
                self.started = True
                self.get_logger().info(
                    'sample 0 out: stepping on the device\'s clock'
                    + (f', {self.max_steps} samples' if self.max_steps else ', until stopped'))
            elif state == 'timeout':
                self.get_logger().error('the graph did not connect within start_timeout; '
                                        'exiting')
                self.exit_code, self.done = 3, True
        active = self.active
        rx_ns, rx_mono = self.get_clock().now().nanoseconds, time.monotonic_ns()
        s = self.core.on_sensor(body, rx_mono * 1e-9, rx_ns, active=active)
        if self.core.rehome:
            self.core.rehome = False
            self.zeroed, self.rest = False, []
            self.get_logger().error(self.core.safety.device_why)
        # The next frame is due a period after this one was sent (its stamp: the device's
        # clock less the quickest transfer seen), not a period after it was read: a frame read
        # late does not make the look for the next one late.
        self.frame_due_ns = rx_mono - (rx_ns - s.stamp_ns) + self.period_ns
        if s.actuator is not None:
            port.write(s.actuator)
        if not active:
            return True
        # Awaiting first: in one process the chain's command may come back inside the
        # measurement's publish().
        self.out_stamp_ns, self.awaiting_reply = s.stamp_ns, True
        self.pub_meas.publish(self.w_meas.fill(s.stamp_ns, s.angles))
        if s.applied is not None and self.k > 0:
            self.pub_applied.publish(self.w_applied.fill(s.applied[0], s.applied[1:]))
        self.k += 1
        self.report(self.k, s.stamp_ns)
        if self.max_steps and self.k >= self.max_steps:
            self.publish_diagnostics(s.stamp_ns)
            self.get_logger().info(f'done after {self.k} samples')
            self.done = True
        return True

    def summary_values(self) -> dict:
        """The periodic summary line's values: faults, the device's flags, late commands, the
        on-time share."""
        return {'faults': self.core.safety.fault_text(), 'device': self.core.device_flags(),
                'late commands': self.core.late_commands,
                'on time': f'{self.latency.summary()["on_time_fraction"]:.3f}'}

    def collect_rest(self, body: pr.Sensor) -> None:
        """One sample at rest towards zeroing: with enough of them, both encoders zeroed at
        their median (refused if the beam moved)."""
        self.rest.append((body.pitch_counts, body.yaw_counts))
        if len(self.rest) < self.zero_samples:
            return
        cal = self.core.calibration
        try:
            pitch = cal.pitch.zeroed([r[0] for r in self.rest], self.zero_tolerance)
            yaw = cal.yaw.zeroed([r[1] for r in self.rest], self.zero_tolerance)
        except ConfigError as exc:
            self.get_logger().warn(f'{exc}; trying again')
            self.rest = []
            return
        self.core.calibration = Calibration(pitch, yaw)
        self.core.safety.rebase()
        self.zeroed = True
        self.get_logger().info(f'zeroed at rest: pitch offset {pitch.offset}, '
                               f'yaw offset {yaw.offset} counts')

    def publish_diagnostics(self, stamp_ns: int) -> None:
        """/diagnostics at ``stamp_ns``: the link, the device, the faults, the counters and the
        loop's figures."""
        c, s, d = self.core, self.core.safety, self.decoder
        device_off = bool(c.status & pr.ST_OUTPUTS_OFF)
        level = ERROR if (s.faulted or not self.connected or device_off) else \
            (WARN if c.late_commands or d.seq_gaps or d.crc_errors else OK)
        if not self.connected:
            text = f'port lost: {self.last_error}'
        else:
            text = f'faults: {s.fault_text()}; device: {c.device_flags()}'
        msg = DiagnosticArray()
        ros_messages.ns_to_stamp(stamp_ns, msg.header.stamp)
        values = {'mode': 'realtime', 'scheduling': self.scheduling or 'normal',
                  'backend': 'bridge',
                  'port': self.port_name,
                  'connected': self.connected, 'connections': self.connects,
                  'port_faults': self.port_faults, 'steps': self.k,
                  'rate_hz': 1e9 / self.period_ns,
                  'late_commands': c.late_commands, **safety_values(s),
                  'device_flags': c.device_flags(), 'device_faults': c.device_faults,
                  'calibrated': self.zeroed}
        values.update({f'link_{k}': v for k, v in d.counters().items()})
        values.update({f'loop_{k}': v for k, v in self.latency.summary().items()})
        if self.hello is not None:
            values['firmware'] = f'{self.hello.firmware_major}.{self.hello.firmware_minor}'
        msg.status.append(diagnostic_status('trms/plant', 'trms_bridge', level, text, values))
        self.pub_diag.publish(msg)

    def close(self) -> None:
        """The node ends: no further sample, 0 V and outputs off sent, the port closed."""
        self.next_sample_ns = None
        self.close_port(disable=True)


main = node_main('bridge_node', BridgeNode)


if __name__ == '__main__':
    raise SystemExit(main())
