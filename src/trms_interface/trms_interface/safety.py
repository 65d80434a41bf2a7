"""Safety supervisor shared by the plant simulator and the hardware bridge (docs/plant.md).

Pure logic, no ROS: the node feeds it commands, e-stops and angles with their times, and asks
it which voltages may be applied. Rules:

- a command with a NaN or Inf is rejected (counted; it does not feed the watchdog);
- a finite command is clamped to +-u_max (counted when clamping changed it);
- watchdog: armed by the first valid command; once armed, no valid command for longer than
  ``watchdog_timeout`` -> 0 V and a fault (latched unless ``latch_watchdog`` is false);
- angle envelope: an angle outside its limits -> 0 V and a latched fault;
- e-stop: 0 V and a latched fault;
- more writers on the command topic than the run expects (a second controller started by
  mistake, a stray node): 0 V and a latched fault that names them (:meth:`writers_fault`);
- plausibility, sample by sample (:meth:`sample`, on the samples' own clock): an angle that
  moves faster than ``max_rate`` between two samples (an encoder glitch: no beam moves so
  fast), or that reads exactly the same for ``stuck_timeout`` while its rotor is driven at
  ``u_max`` (its applied voltage: a stuck encoder, the controller chasing a reading that cannot
  change): 0 V and a latched fault that says which;
- the device restarted (the bridge: its encoders lost their zero): 0 V and a latched fault
  (:meth:`device_fault`);
- :meth:`reset_faults` clears latched faults, unless the angle is still outside the envelope.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from trms_common.arith import clamp
from trms_common.config import ConfigError, Limits, as_float
from trms_common.parameters import defaults
from trms_common.source_parameters import SAFETY_PARAMETERS

_DEFAULT = defaults(SAFETY_PARAMETERS)      # the one declaration of the limits' defaults


# What the middleware calls a node whose name it has not learnt yet (rmw's placeholders).
UNKNOWN_NAME = '_UNKNOWN_'


@dataclass(frozen=True)
class SafetyConfig:
    """Limits of the supervisor; units V, s and rad (rad/s for ``max_rate``). Their defaults
    are the parameters' (:data:`trms_common.source_parameters.SAFETY_PARAMETERS`)."""

    u_max: float = _DEFAULT['u_max']
    watchdog_timeout: float = _DEFAULT['watchdog_timeout']
    latch_watchdog: bool = _DEFAULT['latch_watchdog']
    pitch_envelope: Limits = field(default_factory=lambda: Limits(*_DEFAULT['pitch_envelope']))
    yaw_envelope: Limits = field(default_factory=lambda: Limits(*_DEFAULT['yaw_envelope']))
    max_rate: float = _DEFAULT['max_rate']              # 0: no check
    stuck_timeout: float = _DEFAULT['stuck_timeout']    # 0: no check

    @classmethod
    def from_values(cls, values) -> 'SafetyConfig':
        """A checked configuration from the parameters' values by name (those missing at
        their defaults); ConfigError naming a bad one."""
        v = dict(_DEFAULT, **{k: values[k] for k in values if k in _DEFAULT})
        if not isinstance(v['latch_watchdog'], bool):
            raise ConfigError(f'latch_watchdog: expected true or false, got '
                              f'{v["latch_watchdog"]!r}')
        return cls(
            u_max=as_float(v['u_max'], 'u_max', minimum=0.0, strict_min=True),
            watchdog_timeout=as_float(v['watchdog_timeout'], 'watchdog_timeout', minimum=0.0,
                                      strict_min=True),
            latch_watchdog=v['latch_watchdog'],
            pitch_envelope=Limits.parse(list(v['pitch_envelope']), 'pitch_envelope'),
            yaw_envelope=Limits.parse(list(v['yaw_envelope']), 'yaw_envelope'),
            max_rate=as_float(v['max_rate'], 'max_rate', minimum=0.0),
            stuck_timeout=as_float(v['stuck_timeout'], 'stuck_timeout', minimum=0.0),
        )


class SafetySupervisor:
    """Decides the applied voltages from the latest command and the fault state."""

    FAULTS = ('watchdog', 'envelope', 'estop', 'writers', 'implausible', 'device')

    def __init__(self, config: SafetyConfig):
        self.config = config
        self.reset()

    def reset(self) -> None:
        """Forget commands, faults and counters."""
        self.u = (0.0, 0.0)
        self.applied = (0.0, 0.0)       # the last output
        self.last_valid_time: float | None = None
        self.watchdog = False
        self.envelope = False
        self.estopped = False
        self.writers = False            # too many command writers (latched)
        self.writer_names = ''          # who they were, when it latched
        self.writers_trips = 0
        self.rejected = 0
        self.clamped = 0
        self.accepted = 0
        self.watchdog_trips = 0
        self.rearms = 0
        self.envelope_trips = 0
        self.saturated_steps = 0
        self.zeroed_steps = 0
        self.implausible = False        # an encoder glitch or a stuck encoder (latched)
        self.implausible_why = ''
        self.implausible_trips = 0
        self.device = False             # the device restarted (latched)
        self.device_why = ''
        self.device_trips = 0
        self._last = None               # the last sample: (time, pitch, yaw)
        self._still = [0.0, 0.0]        # per axis, since when it reads the same, driven at u_max

    # -- inputs -------------------------------------------------------------------------------
    def command(self, t: float, u1: float, u2: float) -> bool:
        """Offer a command received at time ``t`` (s). Returns False if rejected (NaN/Inf)."""
        if not (math.isfinite(u1) and math.isfinite(u2)):
            self.rejected += 1
            return False
        um = self.config.u_max
        c1 = um if u1 > um else -um if u1 < -um else u1    # min/max cost ten times more
        c2 = um if u2 > um else -um if u2 < -um else u2
        if c1 != u1 or c2 != u2:
            self.clamped += 1
        self.u = (c1, c2)
        self.last_valid_time = t
        self.accepted += 1
        if self.watchdog and not self.config.latch_watchdog:
            self.watchdog = False
        return True

    def rearm(self) -> None:
        """Wait for a fresh command: 0 V until the next valid one, which re-arms the
        watchdog (a pause in the samples, when a silent controller is not the controller's
        fault). No fault."""
        self.u = (0.0, 0.0)
        self.last_valid_time = None
        self.rearms += 1

    def estop(self) -> None:
        """Latch the e-stop fault."""
        self.estopped = True

    def writers_fault(self, names: str) -> None:
        """Latch the command-writers fault: ``names`` are the writers seen. While it is
        latched, a later view that names a writer the first could not (the middleware learns a
        new participant's endpoints before its node names: ``_NODE_NAME_UNKNOWN_``) replaces
        it; one that names fewer does not (a writer that left stays named)."""
        if not self.writers:
            self.writers_trips += 1
            self.writer_names = names
        elif names.count(UNKNOWN_NAME) < self.writer_names.count(UNKNOWN_NAME):
            self.writer_names = names
        self.writers = True

    def sample(self, t: float, pitch: float, yaw: float) -> None:
        """The plausibility check of one sample at its own time ``t`` (s: the sample's
        instant, not when it was received), its angles (rad): latches ``implausible``."""
        last, self._last = self._last, (t, pitch, yaw)
        if last is None:
            self._still = [t, t]
            return
        dt = t - last[0]
        if dt <= 0.0:
            return
        cfg = self.config
        for i, (axis, a, b) in enumerate((('pitch', last[1], pitch), ('yaw', last[2], yaw))):
            moved = abs(b - a)
            if cfg.max_rate > 0.0 and moved > cfg.max_rate * dt:
                self._latch('implausible',
                            f'{axis} moved {moved:.3g} rad in {1e3 * dt:.3g} ms (over max_rate '
                            f'{cfg.max_rate:g} rad/s: an encoder glitch?)')
            if moved != 0.0 or abs(self.applied[i]) < cfg.u_max:
                self._still[i] = t
            elif cfg.stuck_timeout > 0.0 and t - self._still[i] >= cfg.stuck_timeout:
                self._latch('implausible',
                            f'{axis} read {b:.4f} rad for {t - self._still[i]:.3g} s with its '
                            f'rotor at {cfg.u_max:g} V (a stuck encoder?)')

    def rebase(self) -> None:
        """The angles' zero changed (the encoders zeroed): the next sample starts the
        plausibility check afresh instead of reading the change as a jump."""
        self._last = None

    def _latch(self, name: str, why: str) -> None:
        """Latch fault ``name`` (``implausible``, ``device``): its flag, its trips and, from
        its first trip, why."""
        if not getattr(self, name):
            setattr(self, name + '_trips', getattr(self, name + '_trips') + 1)
            setattr(self, name + '_why', why)
        setattr(self, name, True)

    def device_fault(self, why: str) -> None:
        """Latch the device fault (the device restarted: ``why``)."""
        self._latch('device', why)

    def reset_faults(self, pitch: float, yaw: float, t: float) -> tuple:
        """Clear latched faults. Returns (success, message)."""
        if not self._inside(pitch, yaw):
            return False, (f'angle outside the envelope (pitch {pitch:.3f}, yaw {yaw:.3f} rad); '
                           'move the beam back inside before resetting')
        cleared = [n for n in self.FAULTS if self.active(n)]
        self.watchdog = self.envelope = self.estopped = self.writers = False
        self.implausible = self.device = False
        self._last = None
        # A fresh start: the watchdog re-arms on the next valid command.
        self.last_valid_time = None
        self.u = (0.0, 0.0)
        return True, ('cleared: ' + ', '.join(cleared)) if cleared else 'no fault was active'

    def active(self, name: str) -> bool:
        """Whether the fault ``name`` (one of :attr:`FAULTS`) is active."""
        return {'watchdog': self.watchdog, 'envelope': self.envelope,
                'estop': self.estopped, 'writers': self.writers,
                'implausible': self.implausible, 'device': self.device}[name]

    @property
    def faulted(self) -> bool:
        """Whether any fault holds the output at 0 V."""
        return (self.watchdog or self.envelope or self.estopped or self.writers
                or self.implausible or self.device)

    def _inside(self, pitch: float, yaw: float) -> bool:
        pe, ye = self.config.pitch_envelope, self.config.yaw_envelope
        return pe.low <= pitch <= pe.high and ye.low <= yaw <= ye.high

    # -- output -------------------------------------------------------------------------------
    def output(self, t: float, pitch: float, yaw: float) -> tuple:
        """Voltages to apply at time ``t`` given the angles; updates faults and counters."""
        if not self._inside(pitch, yaw) and not self.envelope:
            self.envelope = True
            self.envelope_trips += 1
        lv = self.last_valid_time
        if lv is not None and not self.watchdog and t - lv > self.config.watchdog_timeout + 1e-12:
            self.watchdog = True
            self.watchdog_trips += 1
        if self.faulted or lv is None:
            self.zeroed_steps += 1
            self.applied = (0.0, 0.0)
            return self.applied
        um = self.config.u_max
        if abs(self.u[0]) >= um or abs(self.u[1]) >= um:
            self.saturated_steps += 1
        self.applied = self.u
        return self.u

    def fault_text(self) -> str:
        """The active faults in words ('none' when there is none), the extra command writers
        named."""
        said = {'writers': f'writers ({self.writer_names})',
                'implausible': f'implausible ({self.implausible_why})',
                'device': f'device ({self.device_why})'}
        active = [said.get(n, n) for n in self.FAULTS if self.active(n)]
        return ', '.join(active) if active else 'none'


class BatchSafety:
    """:class:`SafetySupervisor`'s rules for a batch of N in-process runs at once, on arrays
    (:mod:`trms_engines.batch`): a rejected (non-finite) command holds the last valid one, a
    valid one is clamped; no voltage before the first valid command; the watchdog, the
    angle envelope and the plausibility check (:meth:`sample`) latch 0 V per run. E-stops,
    fault resets and device restarts come from a graph's topics, services and rig, which a
    batch has not. A test holds it to the supervisor's output, run by run."""

    def __init__(self, config: SafetyConfig, runs: int):
        self.config = config
        self.runs = runs
        self.reset()

    def reset(self) -> None:
        """No valid command yet, no fault, for every run."""
        n = self.runs
        self.u = (np.zeros(n), np.zeros(n))
        self.last_valid_time = np.full(n, -math.inf)      # -inf: no valid command yet
        self.watchdog = np.zeros(n, dtype=bool)
        self.envelope = np.zeros(n, dtype=bool)
        self.implausible = np.zeros(n, dtype=bool)
        self.applied = (np.zeros(n), np.zeros(n))      # the last output
        self._last = None               # the last sample: (t, pitch, yaw)
        self._still = None              # per axis and run, since when it reads the same at u_max

    def command(self, t: float, u1, u2) -> None:
        """A new command per run at ``t`` (s): a non-finite one is rejected (the last valid one
        holds), a valid one clamped to u_max; an unlatched watchdog clears on it."""
        valid = np.isfinite(u1) & np.isfinite(u2)
        um = self.config.u_max
        self.u = (np.where(valid, clamp(u1, um), self.u[0]),
                  np.where(valid, clamp(u2, um), self.u[1]))
        self.last_valid_time = np.where(valid, t, self.last_valid_time)
        if not self.config.latch_watchdog:
            self.watchdog &= ~valid

    def output(self, t: float, pitch, yaw) -> tuple:
        """The voltages to apply per run at ``t`` given the angles (rad): 0 V before the first
        valid command and while a run's watchdog, envelope or plausibility fault holds."""
        cfg = self.config
        pe, ye = cfg.pitch_envelope, cfg.yaw_envelope
        inside = (pe.low <= pitch) & (pitch <= pe.high) & (ye.low <= yaw) & (yaw <= ye.high)
        self.envelope |= ~inside
        armed = self.last_valid_time > -math.inf
        self.watchdog |= armed & (t - self.last_valid_time > cfg.watchdog_timeout + 1e-12)
        off = self.watchdog | self.envelope | self.implausible | ~armed
        self.applied = (np.where(off, 0.0, self.u[0]), np.where(off, 0.0, self.u[1]))
        return self.applied

    def sample(self, t: float, pitch, yaw) -> None:
        """:meth:`SafetySupervisor.sample`'s rules, per run (angles arrays of the runs, rad)."""
        pitch, yaw = np.asarray(pitch, float), np.asarray(yaw, float)
        last, self._last = self._last, (t, pitch, yaw)
        if last is None:
            self._still = np.full((2, self.runs), t)
            return
        dt = t - last[0]
        if dt <= 0.0:
            return
        cfg = self.config
        for i, (a, b) in enumerate(((last[1], pitch), (last[2], yaw))):
            moved = np.abs(b - a)
            if cfg.max_rate > 0.0:
                self.implausible |= moved > cfg.max_rate * dt
            self._still[i] = np.where((moved != 0.0) | (np.abs(self.applied[i]) < cfg.u_max),
                                      t, self._still[i])
            if cfg.stuck_timeout > 0.0:
                self.implausible |= t - self._still[i] >= cfg.stuck_timeout
