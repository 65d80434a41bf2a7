"""Grey-box identification of the TRMS: the model's own parameters fitted to recorded runs.

The model is the plant's (:func:`trms_plant.model.make_rhs`, its batch form, and
:func:`trms_plant.model.actuator` for the rig's dead zone and offset): no second copy of the
equations. What is fitted, to the measured angles of one or several records
(:mod:`trms_analysis.idrecords`):

- the physical parameters of :data:`trms_plant.params.PARAMETER_NAMES` the fidelity uses,
- the rig's imperfections: each rotor's dead zone and voltage offset, the pitch encoder's zero
  offset (the yaw's is the yaw's initial angle: yaw has no restoring force), and the input
  delay (fitted in fractions of a period, the voltages interpolated between whole delays, and
  reported rounded to the whole periods a rig has),
- each record's initial rotor states, and each segment's initial angles and rates.

The fit is multiple shooting: every record is cut into segments of ``segment_s`` seconds,
each simulated from its own initial angles and rates (fitted, per segment) and from the
rotor states that the record's voltages give at its start (the rotor lags and the
cross-reaction lag are linear: filtered over the whole record, so the segments stay one
record). Every segment of every parameter perturbation is one column of a batch that the
model's array form advances in one pass. Levenberg-Marquardt on the normal equations, with
the segments' initial states eliminated (a Schur complement per segment).

Not every parameter can be told from the angles: scaling a rotor's state against its motor
gain and thrust coefficients, an inertia with every moment of its axis, or a rotor's time
constants together leaves the angles as they were (:func:`symmetries`). Those are fixed at
their start values (``GAUGE``) and the others are then identified as combinations with them
(:func:`combinations`); any further direction the data leave flat is found from the
Jacobian (pivoted QR of the scaled normal matrix) and held too, and reported as such.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from trms_plant.dynamics import cross_reaction_rate, rotor_lag_step
from trms_plant.model import actuator, make_stepper, simulate_batch
from trms_plant.params import PARAMETER_NAMES, PlantParams

from .idrecords import IdentificationError, Record
from .idsignal import first_order

IMPERFECTIONS = ('dead_zone_main', 'dead_zone_tail', 'voltage_offset_main',
                 'voltage_offset_tail', 'encoder_offset_pitch', 'input_delay')
ROTOR_STARTS = ('tau1_0', 'tau2_0', 'MR_0')
UNUSED_BY_SEED = ('B2psi', 'B2phi', 'Tp', 'T0')
# fixed where the angles cannot tell them from the others (one per symmetry below)
GAUGE = ('I1', 'I2', 'K1', 'K2', 'T11', 'T21')
# scales of the absolute (not relative) unknowns: V, rad, rad/s, rotor state
_SCALE = {'dead_zone': 0.1, 'voltage_offset': 0.1, 'encoder_offset': 0.01, 'tau': 0.1,
          'MR': 0.01, 'input': 1.0}
FD_STEP = 1e-6


def symmetries(fidelity: str) -> dict:
    """The model's scalings that leave the angles unchanged: name -> {parameter: exponent}
    (each parameter times c**exponent, for any c > 0). Tested against the model."""
    seed = fidelity == 'seed'
    return {
        'pitch inertia': dict(I1=1, a1=1, b1=1, Mg=1, B1psi=1, B2psi=1, H=1,
                              **({'Kc': -1} if seed else {})),
        'yaw inertia': dict(I2=1, a2=1, b2=1, B1phi=1, B2phi=1, Kc=1, MR_0=1),
        'main rotor state': dict(K1=1, a1=-2, b1=-1, tau1_0=1,
                                 **({} if seed else {'Kc': -1})),
        'tail rotor state': dict(K2=1, a2=-2, b2=-1, tau2_0=1),
        'main rotor time': dict(K1=1, T10=1, T11=1),
        'tail rotor time': dict(K2=1, T20=1, T21=1),
    }


def combinations(names, fixed, fidelity: str) -> dict:
    """For each free parameter, the product with the ``fixed`` ones that no symmetry changes:
    name -> {parameter: exponent} (its own exponent 1). The free estimate, with the fixed
    parameters at their start values, is that product's value."""
    sym = list(symmetries(fidelity).values())
    fixed = [f for f in fixed if any(f in s for s in sym)]
    E = np.array([[s.get(f, 0) for s in sym] for f in fixed], dtype=float)     # (F, S)
    out = {}
    for n in names:
        e = np.array([s.get(n, 0) for s in sym], dtype=float)
        if not e.any() or not fixed:
            out[n] = {n: 1}
            continue
        beta, *_ = np.linalg.lstsq(E.T, -e, rcond=None)
        combo = {n: 1}
        combo.update({f: round(float(b) * 2) / 2 for f, b in zip(fixed, beta)
                      if abs(b) > 1e-9})
        out[n] = combo
    return out


def combination_text(combo: dict) -> str:
    """``b1 K1 / (I1 T11)`` from {b1: 1, K1: 1, I1: -1, T11: -1}."""
    def part(items):
        return ' '.join(n if e == 1 else f'{n}^{e:g}' for n, e in items)
    num = [(n, e) for n, e in combo.items() if e > 0]
    den = [(n, -e) for n, e in combo.items() if e < 0]
    if not den:
        return part(num)
    d = part(den)
    return f'{part(num)} / ({d})' if len(den) > 1 else f'{part(num)} / {d}'


def combination_value(combo: dict, values: dict) -> float:
    """The product's value for the parameter values ``values``."""
    out = 1.0
    for n, e in combo.items():
        out *= values[n] ** e
    return out


@dataclass
class Unknowns:
    """The unknowns' names, start values and scales; the free ones are fitted."""

    start: dict
    free: list
    scale: dict = field(default_factory=dict)

    def values(self, delta: np.ndarray) -> dict:
        """Every unknown's value for the free ones' steps ``delta`` (in scale units)."""
        v = dict(self.start)
        for n, d in zip(self.free, delta):
            v[n] = self.start[n] + self.scale[n] * d
        return v


def unknowns(start: PlantParams, records, fidelity: str, fix=()) -> Unknowns:
    """The fit's unknowns: every parameter the fidelity uses, the imperfections, each record's
    initial rotor states; ``fix`` (names) held at ``start``'s values."""
    unused = UNUSED_BY_SEED if fidelity == 'seed' else ()
    v = {n: getattr(start, n) for n in PARAMETER_NAMES}
    v.update({n: 0.0 for n in IMPERFECTIONS})
    scale = {n: abs(v[n]) or 0.01 for n in PARAMETER_NAMES}
    scale.update({n: _SCALE[n.rsplit('_', 1)[0]] for n in IMPERFECTIONS})
    for i in range(len(records)):
        for n in ROTOR_STARTS:
            v[f'{n}@{i}'] = 0.0
            scale[f'{n}@{i}'] = _SCALE['MR' if n == 'MR_0' else 'tau']
    free = [n for n in v if n not in unused and n not in fix
            and not (fidelity == 'seed' and n.startswith('MR_0'))]
    return Unknowns(v, free, scale)


def params_of(values: dict, name: str = 'identified') -> PlantParams:
    """The physical parameters of ``values`` as a :class:`PlantParams`."""
    return PlantParams(name=name, **{n: values[n] for n in PARAMETER_NAMES})


# -- the model over a batch of columns -----------------------------------------------------


@dataclass
class Shooting:
    """One record cut into segments of equal length: segment starts (sample indices), the
    number of samples per segment, the decimation (samples per integration step)."""

    record: Record
    starts: np.ndarray
    length: int
    decimate: int

    @classmethod
    def of(cls, record: Record, segment_s: float, decimate: int) -> 'Shooting':
        """The record's segments of ``segment_s`` seconds (a whole number of ``decimate`` steps)
        within its spans; IdentificationError if none fits."""
        L = max(decimate, int(round(segment_s / record.dt)) // decimate * decimate)
        starts = [a for s0, s1 in record.spans for a in range(s0, s1 - L, L)]
        if not starts:
            raise IdentificationError(f'{record.name}: no span as long as a segment '
                                      f'({segment_s:g} s)')
        return cls(record, np.array(starts), L, decimate)

    def local_start(self, enc_pitch: float) -> np.ndarray:
        """Initial angles and rates per segment from the angles (a quadratic over 40 ms)."""
        y, dt = self.record.y, self.record.dt
        k = np.arange(40)
        out = []
        for a in self.starts:
            row = []
            for axis in self.record.free_axes:
                c = np.polyfit(k * dt, y[a:a + 40, axis], 2)
                row += [c[2] - (enc_pitch if axis == 0 else 0.0), c[1]]
            out.append(row)
        return np.array(out)

    def measured(self) -> np.ndarray:
        """The angles the segments predict: (S, J, axes) at every ``decimate``-th sample."""
        idx = self.starts[:, None] + np.arange(self.decimate, self.length + 1, self.decimate)
        return self.record.y[idx][:, :, list(self.record.free_axes)]


def delayed(u: np.ndarray, delay: float) -> np.ndarray:
    """``u`` (n, 2) ``delay`` samples late, 0 before it. A fractional delay interpolates with
    Catmull-Rom's cubic (four samples; exact at whole delays, and smooth in the delay across
    them, so that the fit's steps in it converge as they do in the other unknowns)."""
    delay = max(float(delay), 0.0)
    whole = int(math.floor(delay))
    f = delay - whole
    if f == 0.0:
        return _shift(u, whole)
    f2, f3 = f * f, f * f * f
    weights = ((-f3 + 2 * f2 - f) / 2, (3 * f3 - 5 * f2 + 2) / 2, (-3 * f3 + 4 * f2 + f) / 2,
               (f3 - f2) / 2)
    return sum(w * _shift(u, whole + k) for w, k in zip(weights, (-1, 0, 1, 2)))


def _shift(u: np.ndarray, k: int) -> np.ndarray:
    """``u`` k samples late (0 before the first), or -k early (the last held after it)."""
    if k == 0:
        return u
    if k > 0:
        return np.concatenate([np.zeros((k,) + u.shape[1:]), u[:len(u) - k]])
    return np.concatenate([u[-k:], np.repeat(u[-1:], -k, axis=0)])


def motor_voltage(u: np.ndarray, values: dict, rotor: str) -> np.ndarray:
    """The ``rotor``'s (``main`` or ``tail``) voltage at the motor, (n,): its applied voltages
    ``u`` (n,) ``values['input_delay']`` samples late, then the plant's own
    :func:`trms_plant.model.actuator` with the rotor's offset and dead zone."""
    return actuator(delayed(u, values.get('input_delay', 0.0)),
                    float(values[f'voltage_offset_{rotor}']),
                    max(float(values[f'dead_zone_{rotor}']), 0.0))


def motor_voltages(u: np.ndarray, values: dict) -> np.ndarray:
    """(2, n) voltages at the motors from the applied ``u`` (n, 2): :func:`motor_voltage`."""
    return np.stack([motor_voltage(u[:, i], values, rotor)
                     for i, rotor in enumerate(('main', 'tail'))])


LOCKED_INERTIA = 1e12           # a locked axis, in a batch of records: its inertia this large
_ROTORS = (('main', 'K1', 'T10', 'T11'), ('tail', 'K2', 'T20', 'T21'))


class RotorLags:
    """The motor voltages and the rotor states of the records of ``shots``, per record and
    rotor, each computed once for the values it depends on (a column of one rotor's parameter
    leaves the other rotor's lag, and the initial rotor states' columns every filter, as
    column 0's). The lags are linear, so each is a filter over the whole record whose
    coefficients are read off the model's own functions: the rotor lags' exact one-step
    solution (:func:`trms_plant.dynamics.rotor_lag_step`) and the cross-reaction lag's rate
    (:func:`trms_plant.dynamics.cross_reaction_rate`, its input averaged over the period).
    Each filter's response to the voltages and to a unit initial state are kept; a column's
    initial rotor states (``tau1_0@r``, ``tau2_0@r``, ``MR_0@r``) scale the latter.

    Kept across the fit's batches (:meth:`next_batch`), it keeps what the last batch used:
    a step's residuals and the linearization at the step's point share their column 0."""

    def __init__(self, shots, fidelity: str):
        self.shots, self.fidelity = shots, fidelity
        self.cache, self.previous = {}, {}

    def next_batch(self):
        """Forget what neither this batch nor the one before used (bounded memory)."""
        self.previous, self.cache = self.cache, {}

    def _get(self, key, make):
        if key not in self.cache:
            self.cache[key] = self.previous[key] if key in self.previous else make()
        return self.cache[key]

    def voltage(self, r: int, i: int, val: dict) -> tuple:
        """Rotor i's motor voltage over record r (n,) and its means over the integration
        steps of the segments (S, J)."""
        rotor = _ROTORS[i][0]
        key = ('v', r, i) + self.voltage_key(i, val)

        def make():
            sh = self.shots[r]
            v = motor_voltage(sh.record.u[:, i], val, rotor)
            blocks = sh.starts[:, None] + np.arange(0, sh.length)
            m = sh.decimate
            return v, v[blocks].reshape(len(sh.starts), sh.length // m, m).mean(axis=-1)
        return self._get(key, make)

    def lag(self, r: int, i: int, val: dict) -> tuple:
        """Rotor i's lag over record r: (response to the voltage (n,), decay per sample)."""
        _, K, T0, T1 = _ROTORS[i]
        key = ('lag', r, i, val[K], val[T0], val[T1]) + self.voltage_key(i, val)

        def make():
            v = self.voltage(r, i, val)[0]
            p = params_of(val)
            dt = self.shots[r].record.dt
            decay = rotor_lag_step(p, 1.0, 1.0, 0.0, 0.0, dt)[i]
            gain = rotor_lag_step(p, 0.0, 0.0, 1.0, 1.0, dt)[i]
            return np.concatenate([[0.0], first_order(gain * v[:-1], decay)]), decay
        return self._get(key, make)

    @staticmethod
    def voltage_key(i, val) -> tuple:
        """What rotor i's motor voltage depends on."""
        rotor = _ROTORS[i][0]
        return (val['input_delay'], val[f'dead_zone_{rotor}'], val[f'voltage_offset_{rotor}'])

    def cross_reaction(self, r: int, val: dict) -> tuple:
        """M_R over record r: (response to the main rotor's forced lag (n,), to its unit
        initial state at the segments' starts (S,), decay per sample)."""
        key = ('mr', r, val['Kc'], val['Tp'], val['T0'], val['K1'], val['T10'],
               val['T11']) + self.voltage_key(0, val)

        def make():
            forced, decay = self.lag(r, 0, val)
            p = params_of(val)
            dt = self.shots[r].record.dt
            # M_R' = a tau1 + b tau1' + c M_R, the coefficients the model's rate gives
            a, b, c = (cross_reaction_rate(p, *e) for e in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0),
                                                            (0.0, 0.0, 1.0)))
            f = math.exp(c * dt)
            gain = (f - 1.0) / c
            drive = a * 0.5 * (forced[:-1] + forced[1:]) + b * np.diff(forced) / dt
            response = np.concatenate([[0.0], first_order(gain * drive, f)])
            # tau1 = decay^k drives the same filter with g decay^k: in closed form
            k = self.shots[r].starts.astype(float)
            g = gain * (a * 0.5 * (1.0 + decay) + b * (decay - 1.0) / dt)
            if abs(decay - f) > 1e-9 * max(decay, f):
                init = g * (decay ** k - f ** k) / (decay - f)
            else:
                init = g * k * f ** np.maximum(k - 1.0, 0.0)
            return response, init, f
        return self._get(key, make)

    def starts(self, r: int, val: dict) -> list:
        """tau1, tau2, M_R at the segments' starts of record r for the column ``val``."""
        at = self.shots[r].starts
        out = []
        for i in (0, 1):
            forced, decay = self.lag(r, i, val)
            out.append(forced[at] + val[f'tau{i + 1}_0@{r}'] * decay ** at)
        if self.fidelity == 'full':
            forced, init, f = self.cross_reaction(r, val)
            out.append(forced[at] + val[f'tau1_0@{r}'] * init + val[f'MR_0@{r}'] * f ** at)
        else:
            out.append(np.zeros(len(at)))
        return out


def simulate_segments(shots: list, cols: list, locals_: list, fidelity: str,
                      coulomb_velocity: float, skip=None, ends: bool = False, rotors=None):
    """Predicted angles for C columns of every record's segments in one batch: ``cols[c]``
    the unknowns' values, ``locals_[c][r]`` (S_r, q_r) record r's segments' initial angles
    and rates. ``skip[c]``: records that column c does not change (its prediction there is
    column 0's, and is not computed again). A locked axis is held by an inertia of
    :data:`LOCKED_INERTIA` (so that records locked differently share one pass). The columns
    that drive a record with the same voltages read them from one table row per segment.
    ``rotors``: a :class:`RotorLags` of ``shots`` to take the rotor states from (kept across
    calls, it computes each once). Returns per record (C, S_r, J, axes_r); with ``ends``, also
    per record the segments' last angles and rates in the order of their initial ones,
    (C, S_r, q_r): (angles, ends)."""
    m = shots[0].decimate
    J = shots[0].length // m
    C = len(cols)
    skip = skip or [()] * C
    if rotors is None:
        rotors = RotorLags(shots, fidelity)
    else:
        rotors.next_batch()
    # record-major: each record's columns one contiguous run of the batch
    done = [[c for c in range(C) if c == 0 or r not in skip[c]] for r in range(len(shots))]
    pairs = [(c, r) for r, cs in enumerate(done) for c in cs]
    sizes = [len(shots[r].starts) for _, r in pairs]
    first = np.concatenate([[0], np.cumsum(sizes)])
    B = int(first[-1])
    base = {n: np.repeat([cols[c][n] for c, _ in pairs], sizes) for n in PARAMETER_NAMES}
    enc = np.repeat([cols[c]['encoder_offset_pitch'] for c, _ in pairs], sizes)
    x = [np.zeros(B) for _ in range(7)]
    rows = np.empty(B, np.int64)
    table: dict = {}                        # (record, voltage keys) -> first row
    v1, v2 = [], []
    for (c, r), a, S in zip(pairs, first, sizes):
        sh, val, sl = shots[r], cols[c], slice(a, a + S)
        rec = sh.record
        for i, start in enumerate(rotors.starts(r, val)):
            x[4 + i][sl] = start
        key = (r, RotorLags.voltage_key(0, val), RotorLags.voltage_key(1, val))
        if key not in table:
            table[key] = sum(len(t) for t in v1)
            v1.append(rotors.voltage(r, 0, val)[1])
            v2.append(rotors.voltage(r, 1, val)[1])
        rows[sl] = table[key] + np.arange(S)
        q = 0
        for axis in rec.free_axes:
            x[2 * axis][sl] = locals_[c][r][:, q]
            x[2 * axis + 1][sl] = locals_[c][r][:, q + 1]
            q += 2
        if rec.locked != 'none':
            base['I1' if rec.locked == 'pitch' else 'I2'][sl] = LOCKED_INERTIA
    final = np.empty((7, B))
    out = simulate_batch(PlantParams(name='batch', **base), fidelity, coulomb_velocity, x,
                         np.concatenate(v1), np.concatenate(v2), m * shots[0].record.dt,
                         final=final, rows=rows)
    out[..., 0] += enc[:, None]
    res, last, a = [], [], 0
    for r, (sh, cs) in enumerate(zip(shots, done)):
        S, axes = len(sh.starts), sh.record.free_axes
        n = len(cs) * S
        block = out[a:a + n].reshape(len(cs), S, J, 2)[..., axes[0]:axes[-1] + 1]
        states = [i for axis in axes for i in (2 * axis, 2 * axis + 1)]
        e = final[states, a:a + n].reshape(len(states), len(cs), S).transpose(1, 2, 0)
        a += n
        res.append(_every_column(block, cs, C))
        last.append(_every_column(e, cs, C))
    return (res, last) if ends else res


def _every_column(done: np.ndarray, cs: list, C: int) -> np.ndarray:
    """``done`` (len(cs), ...): columns ``cs`` of C; the others are column 0's."""
    if len(cs) == C:
        return done
    out = np.empty((C,) + done.shape[1:])
    out[:] = done[0]
    out[cs] = done
    return out


def simulate(record: Record, values: dict, x0, fidelity: str,
             coulomb_velocity: float = 1e-3, start: int = 0) -> np.ndarray:
    """A free run of the record from sample ``start`` in state ``x0`` (7 states: the pitch
    physical, the yaw as its encoder reads it, rates, rotor states), the recorded voltages
    applied: the angles as the encoders read them (n - start, 2)."""
    step = make_stepper(params_of(values), fidelity, record.locked, coulomb_velocity)
    v = motor_voltages(record.u, values)
    x = tuple(float(s) for s in x0)
    d = (0.0, 0.0, 0.0, 0.0)
    out = np.empty((len(record.y) - start, 2))
    v1, v2 = v[0, start:].tolist(), v[1, start:].tolist()
    dt = record.dt
    for k in range(len(out)):
        out[k, 0], out[k, 1] = x[0], x[2]
        x = step(x, v1[k], v2[k], d, dt)
    out[:, 0] += values['encoder_offset_pitch']
    return out


def nrmse_fit(y: np.ndarray, yhat: np.ndarray) -> float:
    """MATLAB ``compare``'s fit (%): 100 (1 - |y - yhat| / |y - mean(y)|)."""
    den = np.linalg.norm(y - y.mean())
    return float(100.0 * (1.0 - np.linalg.norm(y - yhat) / den)) if den > 0 else math.nan
