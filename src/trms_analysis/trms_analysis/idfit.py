"""The identification's least-squares fit: Levenberg-Marquardt over multiple shooting.

:func:`fit` takes the records and the start values and returns the estimate, its covariance
and what it held and why. The residuals are the measured angles minus the model's
(:func:`trms_analysis.identification.simulate_segments`) at every ``decimate``-th sample;
their Jacobian is by forward differences, every column one more column of the model's
batch. The segments' initial states are eliminated from the normal equations (Schur
complement), so a step costs one solve of the size of the global unknowns. A span that starts
at rest has its first segment's initial rate held there (:data:`AT_REST`).

The covariance of the estimate is the larger, per parameter, of the classical
``sigma^2 (J'J)^-1`` and the cluster-robust one with the segments as clusters (the residuals
of a segment are correlated: quantization, the initial state's error).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from .identification import (FD_STEP, GAUGE, RotorLags, Unknowns, simulate_segments,
                             symmetries)
from .idnormal import covariance, flat_directions, inverse, lm_step, normal_equations
from .idrecords import IdentificationError

# The continuity defects' weights (residual rad per rad, and per rad/s, of a segment's last
# state against the next one's first): a defect of 1 urad costs what a 1 mrad miss of one
# sample does, so consecutive segments join (the segments' initial states stop being free
# nuisance unknowns, which biased the thrust coefficients) while each still starts the
# integration afresh (a long free run's conditioning stays a segment's).
CONTINUITY_ANGLE = 1e3
CONTINUITY_RATE = 1e2
ROUGH = 1e-3                    # a rough fit's last relative decrease of the cost
SETTLE_ITER = 4                 # iterations of the initial states alone (a warm start)
UNCHANGED_RAD = 1e-13           # a column's effect below this on a record: none
LOCAL_STEP = 1e-7               # forward-difference step of an initial angle or rate
POOR = 0.5                      # a 95 % half-width above this share of the scale: held
LOWER = {'dead_zone_main': 0.0, 'dead_zone_tail': 0.0, 'input_delay': 0.0}
STEP_OF_STD = 0.05              # a step below this share of every standard deviation: converged
CHI2_STEP = 0.1                 # a step that lowers chi-square by less: converged
# A segment that starts a span at rest, held by its Coulomb friction: inside the friction's
# smoothing (|rate| below coulomb_velocity) a rate dies within I coulomb_velocity / B2 (2 ms
# on the Feedback yaw), where moving it lasts the viscous time I / B1 (0.2 s). Its effect on
# the angles (rms over the segment, rad per rad/s) is then below AT_REST s: its column says
# nothing the fit can use, and its Gauss-Newton step is wild (a tenth of a rad/s, out of the
# smoothing, where its effect grows a hundredfold), so the damping stays high and the globals
# crawl. It is held there.
AT_REST = 0.01
EXCITED_RAD = 1e-5              # rms angle change per unit of a parameter below this: unexcited
# Once a step lowers the cost by less than CHORD_BELOW of it (the fit crawling along a valley,
# the linearization hardly changing from step to step), the next steps keep the Jacobian and
# take only the new residuals (one evaluation of the model, not one per unknown): up to
# CHORD_MAX of them, each with up to CHORD_TRIES increases of the damping, before the model
# is linearized again. Convergence is judged on a fresh linearization only.
CHORD_BELOW = 1e-3
CHORD_MAX = 8
CHORD_TRIES = 2


@dataclass
class FitResult:
    """What :func:`fit` found: every unknown's value, the free ones' covariance (scale units
    of :class:`Unknowns`), why each held one was held, and the fit's course."""

    values: dict
    unknowns: Unknowns
    cov: np.ndarray
    held: dict
    converged: bool
    iterations: int
    evaluations: int
    cost: float
    sigma: float
    shots: list
    locals: list
    residuals: list = field(default_factory=list)
    earlier_std: dict = field(default_factory=dict)
    # each free unknown's undamped Gauss-Newton step from the estimate, in its own units
    # (where the linearization there puts the optimum)
    newton: dict = field(default_factory=dict)

    def std(self) -> dict:
        """Each free unknown's standard deviation, in its own units (and those of the
        unknowns an earlier fit estimated and this one held, :attr:`earlier_std`)."""
        u = self.unknowns
        out = dict(self.earlier_std)
        out.update({n: float(math.sqrt(max(self.cov[i, i], 0.0)) * u.scale[n])
                    for i, n in enumerate(u.free)})
        return out


class _Problem:
    """The residuals and their Jacobian for the free unknowns of ``unk``: the measured angles'
    and the continuity defects' between consecutive segments."""

    def __init__(self, shots, unk: Unknowns, fidelity: str, coulomb_velocity: float,
                 joined: bool):
        self.shots, self.unk, self.fidelity = shots, unk, fidelity
        self.coulomb_velocity = coulomb_velocity
        self.meas = [sh.measured() for sh in shots]
        # the segments whose end continues into the next one (in the same span); none
        # unless ``joined``
        self.links = [_links(sh) if joined else np.zeros(0, int) for sh in shots]
        self.weights = [np.tile([CONTINUITY_ANGLE, CONTINUITY_RATE], len(sh.record.free_axes))
                        for sh in shots]
        self.evaluations = 0
        self.skip = None        # per Jacobian column, the records it does not change
        self.rotors = RotorLags(shots, fidelity)
        self.hold = None        # per record (S, q): the initial states held (at rest)
        # per record (S,): the segments whose initial rate nothing but their own angles tells,
        # those that start a span of joined segments (none unless ``joined``)
        self.heads = [np.concatenate([[joined], (np.diff(sh.starts) != sh.length) & joined])
                      for sh in shots]

    def predict(self, delta, locs, jacobian: bool):
        """The segments' simulated angles and last states at the unknowns ``delta`` (in the
        fit's scaled coordinates) and the segments' initial states ``locs``; with
        ``jacobian``, the forward-difference columns too (each free unknown, each of the four
        initial angles and rates), all in one batch."""
        unk = self.unk
        v0 = unk.values(delta)
        cols, lcols = [v0], [locs]
        if jacobian:
            for j in range(len(unk.free)):
                d = delta.copy()
                d[j] += FD_STEP
                cols.append(unk.values(d))
                lcols.append(locs)
            for q in range(4):
                cols.append(v0)
                lcols.append([lc + LOCAL_STEP * (np.arange(lc.shape[1]) == q) for lc in locs])
        self.evaluations += len(cols)
        skip = self.skip if jacobian and self.skip is not None else None
        return simulate_segments(self.shots, cols, lcols, self.fidelity, self.coulomb_velocity,
                                 skip, ends=True, rotors=self.rotors)

    def _defects(self, ends, locs, r):
        """Record r's weighted continuity defects (K, q): a segment's last state against the
        next one's first."""
        k = self.links[r]
        return (ends[k] - locs[r][k + 1]) * self.weights[r]

    def residuals(self, delta, locs) -> list:
        """Per record the measured angles' residuals (S, n) and the continuity defects
        (K, q) at ``delta`` and the segments' states ``locs``."""
        pred, ends = self.predict(delta, locs, False)
        return [((p[0] - m).reshape(len(m), -1), self._defects(e[0], locs, r))
                for r, (p, e, m) in enumerate(zip(pred, ends, self.meas))]

    def linearize(self, delta, locs):
        """Per record: residuals (S, n), global Jacobians (S, n, P), local ones (S, n, q),
        and the defects (K, q) with their Jacobians in the unknowns (K, q, P) and in the
        initial state of the segment they end (K, q, q); in the next one's it is minus the
        weight."""
        pred, ends = self.predict(delta, locs, True)
        P = len(self.unk.free)
        if self.skip is None:
            # a column whose predictions no record's differ by more than round-off from the
            # nominal's is not computed again there (a yaw parameter on a yaw-locked record)
            self.skip = [[r for r, (p, e) in enumerate(zip(pred, ends)) if c and
                          np.abs(p[c] - p[0]).max() < UNCHANGED_RAD
                          and np.abs(e[c] - e[0]).max() < UNCHANGED_RAD]
                         for c in range(len(pred[0]))]
        out = []
        for rec, (p, e, m, lc) in enumerate(zip(pred, ends, self.meas, locs)):
            S, q = len(m), lc.shape[1]
            k, w = self.links[rec], self.weights[rec]
            r = (p[0] - m).reshape(S, -1)
            G = ((p[1:1 + P] - p[0]) / FD_STEP).reshape(P, S, r.shape[1]).transpose(1, 2, 0)
            L = ((p[1 + P:1 + P + q] - p[0]) / LOCAL_STEP).reshape(q, S, r.shape[1]).transpose(
                1, 2, 0)
            c = self._defects(e[0], locs, rec)
            Gc = ((e[1:1 + P, k] - e[0, k]) / FD_STEP).transpose(1, 2, 0) * w[:, None]
            Lc = ((e[1 + P:1 + P + q, k] - e[0, k]) / LOCAL_STEP).transpose(1, 2, 0) \
                * w[:, None]
            out.append((r, G, L, c, Gc, Lc, w, k))
        return out

    def at_rest(self, lin: list, delta, locs: list, cost: float) -> tuple:
        """Set to 0 and hold the initial rates of the segments that start a span at rest.
        Each such rate out of the friction's smoothing is set to 0 where that lowers its
        segment's share of the cost (read off noisy angles, or left by a fit whose parameters
        were far off, a rate at rest sits out there, where its effect grows as its square and
        the fit cannot bring it in), and held there (:attr:`hold`, for the rest of the fit);
        then each inside the smoothing whose effect on the angles is below :data:`AT_REST`
        is held. Full fidelity only (the seed model has no Coulomb friction). Returns (locs,
        cost, lin), linearized again where a rate was set."""
        if self.hold is None:
            self.hold = [np.zeros(lc.shape, bool) for lc in locs]
        if self.fidelity != 'full':             # no Coulomb friction: nothing holds an axis
            return locs, cost, lin
        rates = [(np.arange(lc.shape[1]) % 2 == 1) & head[:, None]
                 for lc, head in zip(locs, self.heads)]
        out = [r & ~h & (np.abs(lc) >= self.coulomb_velocity)
               for r, h, lc in zip(rates, self.hold, locs)]
        if any(o.any() for o in out):
            locs, cost, lin, rest = self._to_rest(out, lin, delta, locs, cost)
            # a rate set to 0 stays there (freed, the steps took it out again, and the next
            # linearization set it back: the fit went round without converging)
            self.hold = [h | r for h, r in zip(self.hold, rest)]
        for i, (blk, r, lc) in enumerate(zip(lin, rates, locs)):
            effect = np.sqrt((blk[2] * blk[2]).mean(axis=1))             # (S, q)
            self.hold[i] = self.hold[i] | (r & (np.abs(lc) < self.coulomb_velocity)
                                           & (effect < AT_REST))
        return locs, cost, lin

    def _to_rest(self, found: list, lin: list, delta, locs: list, cost: float) -> tuple:
        """:meth:`at_rest`'s rates ``found`` set to 0 in the segments whose share of the cost
        that lowers, if the cost falls: (locs, cost, lin, the rates set)."""
        before = self._shares([(blk[0], blk[3]) for blk in lin])
        trial = [np.where(f, 0.0, lc) for f, lc in zip(found, locs)]
        # the segment's other initial states follow the rate to 0 (a Gauss-Newton step of
        # theirs on the residuals there): a rate read off noisy angles went with an angle
        trial = [_follow(blk[2], r, f, t) for blk, (r, _), f, t in
                 zip(lin, self.residuals(delta, trial), found, trial)]
        after = self._shares(self.residuals(delta, trial))
        rest = [f & (a < b)[:, None] for f, a, b in zip(found, after, before)]
        none = [np.zeros_like(f) for f in found]
        if not any(r.any() for r in rest):
            return locs, cost, lin, none
        trial = [np.where(r.any(axis=1, keepdims=True), t, lc)
                 for r, t, lc in zip(rest, trial, locs)]
        new = _cost(self.residuals(delta, trial))
        if new >= cost:
            return locs, cost, lin, none
        return trial, new, self.linearize(delta, trial), rest

    def _shares(self, res) -> list:
        """Per record, each segment's share of the squared residuals: its angles' and the
        continuity defects at its two ends."""
        out = []
        for (r, c), k in zip(res, self.links):
            share = (r * r).sum(axis=1)
            d = (c * c).sum(axis=1)
            np.add.at(share, k, d)
            np.add.at(share, k + 1, d)
            out.append(share)
        return out


def _follow(L: np.ndarray, r: np.ndarray, found: np.ndarray, locs: np.ndarray) -> np.ndarray:
    """``locs`` (S, q) with, in each segment with a ``found`` rate, the other initial states
    moved by their Gauss-Newton step on its residuals ``r`` (S, n), their columns ``L``
    (S, n, q)."""
    out = locs.copy()
    for s in np.flatnonzero(found.any(axis=1)):
        free = ~found[s]
        step, *_ = np.linalg.lstsq(L[s][:, free], -r[s], rcond=None)
        out[s, free] += step
    return out


def _cost(res) -> float:
    """Half the sum of squares of (residuals, defects) pairs."""
    return 0.5 * float(sum((r * r).sum() + (c * c).sum() for r, c in res))


def _links(sh) -> np.ndarray:
    """The segments of ``sh`` whose end is the next one's start (the same span)."""
    return np.flatnonzero(np.diff(sh.starts) == sh.length)


def fit(shots: list, unk: Unknowns, fidelity: str, *, max_iter: int = 40,
        coulomb_velocity: float = 1e-3, gauge: bool = True, check_excited: bool = True,
        progress=None, locs=None, warm: bool = False, rough: bool = False) -> FitResult:
    """Fit ``unk``'s free unknowns to the records of ``shots``. ``gauge``: hold
    :data:`GAUGE`'s parameters (the symmetries' scales) at their start.
    ``progress(iteration, cost)`` after each iteration; ``locs``: the segments' initial
    states to start from (per record, (S, q); default: from the angles); ``warm``: the start
    values are an earlier fit's, near the estimate; ``rough``: stop once an iteration lowers the
    cost by less than :data:`ROUGH` of it (a start for a finer fit, not an estimate).

    Consecutive segments are joined (their continuity defects weighted by
    :data:`CONTINUITY_ANGLE` and :data:`CONTINUITY_RATE`). Initial states read off the angles
    are not one trajectory, and pulling them together with the start's parameters leads the
    fit astray; so from the angles, the segments are fitted apart first (``warm``: only
    their initial states, the unknowns held), and joined from there.

    An unknown whose 95 % interval comes out wider than :data:`POOR` of its scale (its start
    value, or the typical size of an imperfection) is held at its start too, and the rest
    fitted again from where they are: the data do not tell it."""
    joins = any(len(_links(sh)) for sh in shots)
    settled = None
    if locs is None and joins and warm:
        settled = _fit(shots, Unknowns(unk.start, [], unk.scale), fidelity, SETTLE_ITER,
                       coulomb_velocity, False, False, None, None, False)
        locs = settled.locals
    if locs is None and joins:
        apart = _fit(shots, unk, fidelity, max_iter, coulomb_velocity, gauge, check_excited,
                     progress, None, False, rough)
        res = _fit(shots, Unknowns(dict(unk.start, **apart.values), apart.unknowns.free,
                                   unk.scale),
                   fidelity, max_iter, coulomb_velocity, False, False, progress, apart.locals,
                   True, rough)
        res.held = dict(apart.held, **res.held)
        res.iterations += apart.iterations
        res.evaluations += apart.evaluations
    else:
        res = _fit(shots, unk, fidelity, max_iter, coulomb_velocity, gauge, check_excited,
                   progress, locs, joins, rough)
    if settled is not None:
        res.iterations += settled.iterations
        res.evaluations += settled.evaluations
    std = res.std()
    poor = {n: 1.96 * sd for n, sd in std.items()
            if '@' not in n and 1.96 * sd > POOR * unk.scale[n]}
    if not poor:
        return res
    start = dict(unk.start)
    start.update({n: v for n, v in res.values.items() if n not in poor})
    again = Unknowns(start, [n for n in res.unknowns.free if n not in poor], unk.scale)
    out = _fit(shots, again, fidelity, max_iter, coulomb_velocity, False, False, progress,
               res.locals, joins, rough)
    out.held = dict(res.held, **out.held, **{
        n: f'poorly determined by these data (95 % half-width {w:.3g}); held at the start'
        for n, w in poor.items()})
    out.iterations += res.iterations
    out.evaluations += res.evaluations
    return out


def covariance_at(shots: list, unk: Unknowns, fidelity: str, locs: list, *,
                  coulomb_velocity: float = 1e-3) -> FitResult:
    """The covariance of ``unk``'s free unknowns at their start values and the segments'
    initial states ``locs``, without a step (one linearization): for an unknown an earlier
    fit held, freed again to give its interval and its share in the others'."""
    joins = any(len(_links(sh)) for sh in shots)
    return _fit(shots, unk, fidelity, 0, coulomb_velocity, False, False, None, locs, joins)


def _fit(shots, unk, fidelity, max_iter, coulomb_velocity, gauge, check_excited,
         progress, locs, joined, rough=False) -> FitResult:
    held = {}
    if gauge:
        scalings = {}
        for name, sym in symmetries(fidelity).items():
            for g in GAUGE:
                if g in sym and g in unk.free:
                    scalings.setdefault(g, []).append(
                        f'{name} scales it with '
                        + ', '.join(n for n in sym if n != g and '@' not in n))
        held = {g: f'not separable from the angles ({"; ".join(why)})'
                for g, why in scalings.items()}
        unk = Unknowns(unk.start, [n for n in unk.free if n not in held], unk.scale)
    prob = _Problem(shots, unk, fidelity, coulomb_velocity, joined)
    delta = np.zeros(len(unk.free))
    if locs is None:
        locs = [sh.local_start(unk.start['encoder_offset_pitch']) for sh in shots]
    lin = prob.linearize(delta, locs)
    P = len(unk.free)
    nrm = normal_equations(lin, P, prob.hold)
    n_res = sum(blk[0].size for blk in lin)
    n_links = sum(blk[3].size for blk in lin)
    if check_excited:
        rms = np.sqrt(np.maximum(np.diag(nrm.schur()), 0.0) / n_res)
        dead = [n for n, v in zip(unk.free, rms) if v < EXCITED_RAD and '@' not in n]
        if dead:
            raise IdentificationError('the data do not excite ' + ', '.join(dead)
                                      + ' (record an experiment that does, or --fix them)')
    flat = flat_directions(nrm.schur(), unk.free) if unk.free else []
    if flat:
        for n in flat:
            held[n] = 'not separable from the others by these data (a flat direction of the fit)'
        keep = [i for i, n in enumerate(unk.free) if n not in flat]
        unk = Unknowns(unk.start, [unk.free[i] for i in keep], unk.scale)
        prob.unk, prob.skip, delta = unk, None, delta[keep]
        lin = prob.linearize(delta, locs)
        P = len(unk.free)
        nrm = normal_equations(lin, P, prob.hold)
    delta, locs, cost, lin, nrm, converged, steps = _descend(
        prob, lin, nrm, delta, locs, n_res, max_iter, rough, progress)
    # the continuity defects are constraints more than observations: each one takes back
    # the degree of freedom of the initial state it ties
    dof = max(n_res + n_links - P - sum(lc.size for lc in locs)
              + sum(int(h.sum()) for h in prob.hold or ()), 1)
    cov, sigma2 = covariance(nrm, cost, dof)
    step, _ = lm_step(nrm, 0.0, locs, delta, np.full(P, -np.inf))
    return FitResult(unk.values(delta), unk, cov, held, converged, steps,
                     prob.evaluations, cost, math.sqrt(sigma2), shots, locs,
                     [blk[0] for blk in lin],
                     newton={n: float(d * unk.scale[n]) for n, d in zip(unk.free, step)})


def _descend(prob, lin, nrm, delta, locs, n_res: int, max_iter: int, rough: bool, progress):
    """Levenberg-Marquardt from the globals ``delta`` and the segments' initial states
    ``locs`` (``lin``, ``nrm``: their linearization and normal equations): (delta, locs, cost,
    lin, nrm, converged, steps), lin and nrm at the estimate's own point."""
    unk, P = prob.unk, len(prob.unk.free)
    cost = _cost([(blk[0], blk[3]) for blk in lin])
    locs, cost, lin = prob.at_rest(lin, delta, locs, cost)
    nrm = normal_equations(lin, P, prob.hold)
    # it: the linearizations (at most max_iter), steps: the iterations (chords too)
    lam, converged, it, steps, chords = 1e-3, False, min(max_iter, 1), 0, 0
    # the unknowns that cannot go below 0 (a dead zone, the delay): their steps stop there
    floor = np.array([(LOWER[n] - unk.start[n]) / unk.scale[n] if n in LOWER else -np.inf
                      for n in unk.free])
    fresh_lam = lam                 # the damping of the last step on a fresh linearization
    while it:
        tries = 0
        if not chords:
            fresh_lam = lam
        while True:
            dg, dl = lm_step(nrm, lam, locs, delta, floor)
            nd, nl = delta + dg, [lc + d for lc, d in zip(locs, dl)]
            blocks = prob.residuals(nd, nl)
            new = _cost(blocks)
            if new < cost:
                break
            lam, tries = lam * 10.0, tries + 1
            if lam > 1e8 or (chords and tries > CHORD_TRIES):
                break
        steps += 1
        if progress:
            progress(steps, min(new, cost))
        if new >= cost and not chords:
            converged = bool(np.abs(dg).max() < 1e-6)
            break
        small, crawl = False, False
        if new < cost:
            # converged once a step lowers chi-square (2 cost / sigma^2) by less than
            # CHI2_STEP, or moves no unknown by more than STEP_OF_STD of its standard deviation
            sigma2 = 2.0 * new / n_res
            std = np.sqrt(np.maximum(sigma2 * np.diag(inverse(nrm.schur())), 1e-300))
            small = ((rough and cost - new < ROUGH * cost)
                     or 2.0 * (cost - new) / sigma2 < CHI2_STEP
                     or (len(dg) > 0 and float(np.max(np.abs(dg) / std)) < STEP_OF_STD))
            crawl = cost - new < CHORD_BELOW * cost
            delta, locs, cost, lam = nd, nl, new, max(lam / 10.0, 1e-9)
        if crawl and not small and chords < CHORD_MAX:
            # a chord step: the Jacobian kept, the residuals the step's own
            lin = [(r, *blk[1:3], c, *blk[4:]) for (r, c), blk in zip(blocks, lin)]
            nrm = normal_equations(lin, P, prob.hold)
            chords += 1
            continue
        if small and not chords or it == max_iter:
            lin = prob.linearize(delta, locs)       # the estimate's own, for its covariance
            nrm = normal_equations(lin, P, prob.hold)
            converged = small and not chords
            break
        lin = prob.linearize(delta, locs)
        locs, cost, lin = prob.at_rest(lin, delta, locs, cost)
        nrm = normal_equations(lin, P, prob.hold)
        if chords:                  # the chords' damping is not the fresh Jacobian's
            lam = min(lam, fresh_lam)
        it, chords = it + 1, 0
    return delta, locs, cost, lin, nrm, converged, steps
