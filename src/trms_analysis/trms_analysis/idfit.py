"""The identification's least-squares fit: Levenberg-Marquardt over multiple shooting.

:func:`fit` takes the records and the start values and returns the estimate, its covariance
and what it held and why. The residuals are the measured angles minus the model's
(:func:`trms_analysis.identification.simulate_segments`) at every ``decimate``-th sample;
their Jacobian is by forward differences, every column one more column of the model's
batch. The segments' initial states are eliminated from the normal equations (Schur
complement), so a step costs one solve of the size of the global unknowns.

The covariance of the estimate is the larger, per parameter, of the classical
``sigma^2 (J'J)^-1`` and the cluster-robust one with the segments as clusters (the residuals
of a segment are correlated: quantization, the initial state's error).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import qr

from .identification import (FD_STEP, GAUGE, RANK_TOL, Unknowns, simulate_segments,
                             symmetries)
from .idrecords import IdentificationError

UNCHANGED_RAD = 1e-13           # a column's effect below this on a record: none
LOCAL_STEP = 1e-7               # forward-difference step of an initial angle or rate
POOR = 0.5                      # a 95 % half-width above this share of the scale: held
LOWER = {'dead_zone_main': 0.0, 'dead_zone_tail': 0.0, 'input_delay': 0.0}
STEP_OF_STD = 0.05              # a step below this share of every standard deviation: converged
CHI2_STEP = 0.1                 # a step that lowers chi-square by less: converged
EXCITED_RAD = 1e-5              # rms angle change per unit of a parameter below this: unexcited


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

    def std(self) -> dict:
        """Each free unknown's standard deviation, in its own units (and those of the
        unknowns an earlier fit estimated and this one held, :attr:`earlier_std`)."""
        u = self.unknowns
        out = dict(self.earlier_std)
        out.update({n: float(math.sqrt(max(self.cov[i, i], 0.0)) * u.scale[n])
                    for i, n in enumerate(u.free)})
        return out


class _Problem:
    """The residuals and their Jacobian for the free unknowns of ``unk``."""

    def __init__(self, shots, unk: Unknowns, fidelity: str, coulomb_velocity: float):
        self.shots, self.unk, self.fidelity = shots, unk, fidelity
        self.coulomb_velocity = coulomb_velocity
        self.meas = [sh.measured() for sh in shots]
        self.evaluations = 0
        self.skip = None        # per Jacobian column, the records it does not change

    def predict(self, delta, locs, jacobian: bool):
        """The segments' simulated angles at the unknowns ``delta`` (in the fit's scaled
        coordinates) and the segments' initial states ``locs``; with ``jacobian``, the
        forward-difference columns too (each free unknown, each of the four initial angles and
        rates), all in one batch."""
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
                                 skip)

    def residuals(self, delta, locs) -> list:
        """Residuals per record (S, n) at ``delta`` and the segments' states ``locs``."""
        pred = self.predict(delta, locs, False)
        return [(p[0] - m).reshape(len(m), -1) for p, m in zip(pred, self.meas)]

    def linearize(self, delta, locs):
        """Residuals per record (S, n), global Jacobians (S, n, P), local ones (S, n, q)."""
        pred = self.predict(delta, locs, True)
        P = len(self.unk.free)
        if self.skip is None:
            # a column whose predictions no record's differ by more than round-off from the
            # nominal's is not computed again there (a yaw parameter on a yaw-locked record)
            self.skip = [[r for r, p in enumerate(pred) if c and
                          np.abs(p[c] - p[0]).max() < UNCHANGED_RAD]
                         for c in range(len(pred[0]))]
        out = []
        for p, m, lc in zip(pred, self.meas, locs):
            S, q = len(m), lc.shape[1]
            r = (p[0] - m).reshape(S, -1)
            G = ((p[1:1 + P] - p[0]) / FD_STEP).reshape(P, S, -1).transpose(1, 2, 0)
            L = ((p[1 + P:1 + P + q] - p[0]) / LOCAL_STEP).reshape(q, S, -1).transpose(1, 2, 0)
            out.append((r, G, L))
        return out


def _normal(lin, P):
    """The Schur-reduced normal equations: A (P, P), g (P,), and per record and segment the
    blocks needed to back-substitute the local steps."""
    A, g, blocks = np.zeros((P, P)), np.zeros(P), []
    for r, G, L in lin:
        Gt, Lt = G.transpose(0, 2, 1), L.transpose(0, 2, 1)
        flat = G.reshape(-1, P)
        A += flat.T @ flat
        gs = (Gt @ r[:, :, None])[:, :, 0]             # (S, P)
        g += gs.sum(axis=0)
        B = Gt @ L                                     # (S, P, q)
        D = Lt @ L                                     # (S, q, q)
        lv = (Lt @ r[:, :, None])[:, :, 0]             # (S, q)
        blocks.append((B, D, lv, gs))
    return A, g, blocks


def _reduced(A, g, blocks, lam):
    Ar, gr, solved = A + lam * np.diag(np.diag(A)), g.copy(), []
    for B, D, lv, _ in blocks:
        Dl = D + lam * np.einsum('sii->si', D)[:, :, None] * np.eye(D.shape[1])
        Dinv = np.linalg.inv(Dl)
        BD = np.einsum('spq,sqk->spk', B, Dinv)
        Ar -= np.einsum('spk,sjk->pj', BD, B)
        gr -= np.einsum('spk,sk->p', BD, lv)
        solved.append((BD, Dinv))
    return Ar, gr, solved


def _steps(A, g, blocks, lam):
    Ar, gr, solved = _reduced(A, g, blocks, lam)
    try:
        dg = -np.linalg.solve(Ar, gr)
    except np.linalg.LinAlgError:          # a column without effect (an unknown at a bound)
        dg = -np.linalg.lstsq(Ar, gr, rcond=None)[0]
    dl = [-np.einsum('sqk,sk->sq', Dinv, lv + np.einsum('spk,p->sk', B, dg))
          for (B, _, lv, _), (_, Dinv) in zip(blocks, solved)]
    return dg, dl


def _covariance(A, g, blocks, cost: float, dof: int) -> tuple:
    """(covariance of the global unknowns, sigma^2): per unknown the larger of the
    classical ``sigma^2 (J'J)^-1`` and the cluster-robust one, the segments the clusters."""
    sigma2 = 2.0 * cost / dof
    Ar, _, solved = _reduced(A, g, blocks, 0.0)
    Ainv = _inverse(Ar)
    scores = np.concatenate([gs - np.einsum('spk,sk->sp', BD, lv)
                             for (_, _, lv, gs), (BD, _) in zip(blocks, solved)])
    robust = Ainv @ (scores.T @ scores) @ Ainv
    cov = sigma2 * Ainv
    classical = np.maximum(np.diag(cov), 1e-300)
    scale = np.sqrt(np.maximum(np.diag(robust), classical) / classical)
    return cov * np.outer(scale, scale), sigma2


def _inverse(M: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.inv(M)
    except np.linalg.LinAlgError:
        return np.linalg.pinv(M)


def _cost(res) -> float:
    return 0.5 * float(sum((r * r).sum() for r in res))


def flat_directions(A: np.ndarray, names: list, tol: float = RANK_TOL) -> list:
    """The unknowns a pivoted QR of the scaled normal matrix puts past its numerical rank."""
    d = np.sqrt(np.maximum(np.diag(A), 1e-300))
    As = A / np.outer(d, d)
    w, V = np.linalg.eigh(As)
    R_half = (V * np.sqrt(np.maximum(w, 0.0))).T                   # As = R_half' R_half
    _, R, piv = qr(R_half, pivoting=True, mode='economic')
    diag = np.abs(np.diag(R))
    return [names[piv[i]] for i in range(len(piv)) if diag[i] < tol * diag[0]]


def fit(shots: list, unk: Unknowns, fidelity: str, *, max_iter: int = 40,
        coulomb_velocity: float = 1e-3, gauge: bool = True, check_excited: bool = True,
        progress=None, locs=None) -> FitResult:
    """Fit ``unk``'s free unknowns to the records of ``shots``. ``gauge``: hold
    :data:`GAUGE`'s parameters (the symmetries' scales) at their start.
    ``progress(iteration, cost)`` after each iteration; ``locs``: the segments' initial
    states to start from (per record, (S, q); default: from the angles).

    An unknown whose 95 % interval comes out wider than :data:`POOR` of its scale (its start
    value, or the typical size of an imperfection) is held at its start too, and the rest
    fitted again from where they are: the data do not tell it."""
    res = _fit(shots, unk, fidelity, max_iter, coulomb_velocity, gauge, check_excited,
               progress, locs)
    std = res.std()
    poor = {n: 1.96 * sd for n, sd in std.items()
            if '@' not in n and 1.96 * sd > POOR * unk.scale[n]}
    if not poor:
        return res
    start = dict(unk.start)
    start.update({n: v for n, v in res.values.items() if n not in poor})
    again = Unknowns(start, [n for n in res.unknowns.free if n not in poor], unk.scale)
    out = _fit(shots, again, fidelity, max_iter, coulomb_velocity, False, False, progress,
               res.locals)
    out.held = dict(res.held, **out.held, **{
        n: f'poorly determined by these data (95 % half-width {w:.3g}); held at the start'
        for n, w in poor.items()})
    out.iterations += res.iterations
    out.evaluations += res.evaluations
    return out


def _fit(shots, unk, fidelity, max_iter, coulomb_velocity, gauge, check_excited,
         progress, locs=None) -> FitResult:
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
    prob = _Problem(shots, unk, fidelity, coulomb_velocity)
    delta = np.zeros(len(unk.free))
    if locs is None:
        locs = [sh.local_start(unk.start['encoder_offset_pitch']) for sh in shots]
    lin = prob.linearize(delta, locs)
    P = len(unk.free)
    A, g, blocks = _normal(lin, P)
    n_res = sum(r.size for r, _, _ in lin)
    if check_excited:
        Ar, _, _ = _reduced(A, g, blocks, 0.0)
        rms = np.sqrt(np.maximum(np.diag(Ar), 0.0) / n_res)
        dead = [n for n, v in zip(unk.free, rms) if v < EXCITED_RAD and '@' not in n]
        if dead:
            raise IdentificationError('the data do not excite ' + ', '.join(dead)
                                      + ' (record an experiment that does, or --fix them)')
    flat = flat_directions(_reduced(A, g, blocks, 0.0)[0], unk.free)
    if flat:
        for n in flat:
            held[n] = 'not separable from the others by these data (a flat direction of the fit)'
        keep = [i for i, n in enumerate(unk.free) if n not in flat]
        unk = Unknowns(unk.start, [unk.free[i] for i in keep], unk.scale)
        prob.unk, prob.skip, delta = unk, None, delta[keep]
        lin = prob.linearize(delta, locs)
        P = len(unk.free)
        A, g, blocks = _normal(lin, P)
    cost = _cost([r for r, _, _ in lin])
    lam, converged, it = 1e-3, False, 0
    # the unknowns that cannot go below 0 (a dead zone, the delay): their steps stop there
    floor = np.array([(LOWER[n] - unk.start[n]) / unk.scale[n] if n in LOWER else -np.inf
                      for n in unk.free])
    for it in range(1, max_iter + 1):
        while True:
            dg, dl = _steps(A, g, blocks, lam)
            nd, nl = np.maximum(delta + dg, floor), [lc + d for lc, d in zip(locs, dl)]
            new = _cost(prob.residuals(nd, nl))
            if new < cost:
                break
            lam *= 10.0
            if lam > 1e8:
                break
        if progress:
            progress(it, min(new, cost))
        if new >= cost:
            converged = bool(np.abs(dg).max() < 1e-6)
            break
        # converged once a step lowers chi-square (2 cost / sigma^2) by less than CHI2_STEP,
        # or moves no unknown by more than STEP_OF_STD of its standard deviation
        sigma2 = 2.0 * new / n_res
        std = np.sqrt(np.maximum(sigma2 * np.diag(_inverse(_reduced(A, g, blocks, 0.0)[0])),
                                 1e-300))
        small = (2.0 * (cost - new) / sigma2 < CHI2_STEP
                 or float(np.max(np.abs(dg) / std)) < STEP_OF_STD)
        delta, locs, cost, lam = nd, nl, new, max(lam / 10.0, 1e-9)
        lin = prob.linearize(delta, locs)
        A, g, blocks = _normal(lin, P)
        if small:
            converged = True
            break
    dof = max(n_res - P - sum(lc.size for lc in locs), 1)
    cov, sigma2 = _covariance(A, g, blocks, cost, dof)
    return FitResult(unk.values(delta), unk, cov, held, converged, it,
                     prob.evaluations, cost, math.sqrt(sigma2), shots, locs,
                     [r for r, _, _ in lin])
