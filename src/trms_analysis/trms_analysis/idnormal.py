"""The normal equations of the identification's multiple-shooting fit
(:mod:`trms_analysis.idfit`): assembled from the linearized residuals (:func:`normal_equations`),
the segments' initial states eliminated (Schur complement, :meth:`Normal.schur`), the damped
step with the unknowns that cannot go below a floor held there (:func:`lm_step`), and the
estimate's covariance, classical and cluster-robust (:func:`covariance`), and the directions
the data leave flat (:func:`flat_directions`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import qr, solveh_banded

RANK_TOL = 1e-6                 # |R_ii| / |R_00| below this: a direction the data leave flat
HAC_LAGS = 3                    # segments over which the robust covariance correlates errors


@dataclass
class Normal:
    """The normal equations of the global unknowns (first P) and the segments' initial
    states (record by record, segment by segment): N (n, n), the gradient g (n,), and each
    segment's share of the gradient (its cluster's score, (segments, n))."""

    N: np.ndarray
    g: np.ndarray
    scores: np.ndarray
    P: int
    offsets: list
    records: np.ndarray         # per score row, its record
    band: int = 0               # the initial states' block: nonzero this far off the diagonal

    def split(self, z: np.ndarray, locs) -> tuple:
        """A step of all unknowns as (globals, per record (S, q))."""
        return z[:self.P], [z[o:o + lc.size].reshape(lc.shape)
                            for o, lc in zip(self.offsets, locs)]

    def schur(self, lam: float = 0.0) -> np.ndarray:
        """The globals' normal matrix with the initial states eliminated (damped by lam)."""
        N = damped(self.N, lam)
        P = self.P
        if N.shape[0] == P:
            return N[:P, :P]
        Bt = N[P:, :P]
        return N[:P, :P] - Bt.T @ self.solve_locals(N[P:, P:], Bt)

    def solve_locals(self, D: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``D x = b`` for the initial states' block ``D`` (damped or not): banded (each
        segment's state meets only its neighbours'), so a banded Cholesky; a dense solve where
        it is not positive definite."""
        ab = np.zeros((self.band + 1, len(D)))
        for d in range(self.band + 1):
            ab[self.band - d, d:] = np.diagonal(D, d)
        try:
            return solveh_banded(ab, b, check_finite=False)
        except np.linalg.LinAlgError:
            return solve(D, b)


def damped(N: np.ndarray, lam: float) -> np.ndarray:
    """``N`` with its diagonal scaled by ``1 + lam`` (Marquardt's damping; 0: ``N`` itself)."""
    return N + lam * np.diag(np.diag(N)) if lam else N


def solve(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``M x = b``, by least squares where ``M`` is singular."""
    try:
        return np.linalg.solve(M, b)
    except np.linalg.LinAlgError:          # a column without effect (an unknown at a bound)
        return np.linalg.lstsq(M, b, rcond=None)[0]


def normal_equations(lin: list, P: int, hold=None) -> Normal:
    """Assemble :class:`Normal` of ``P`` global unknowns from the fit's linearized blocks (per
    record: residuals, their Jacobians in the globals and the initial states, the continuity
    defects and theirs, the defects' weights and the segments they end): each segment's
    angles touch the globals and its own initial state; each continuity defect the globals
    and the initial states of the two segments it joins (its score the segment's it ends).
    ``hold``: per record (S, q) booleans, the initial states held where they are (their rows
    and columns decoupled, their gradient 0: a step leaves them, the covariance takes them
    as known)."""
    offsets, n = [], P
    for blk in lin:
        offsets.append(n)
        n += blk[2].shape[0] * blk[2].shape[2]
    N = np.zeros((n, n))
    scores = np.zeros((sum(blk[2].shape[0] for blk in lin), n))
    row = 0
    for (r, G, L, c, Gc, Lc, w, k), o in zip(lin, offsets):
        S, q = L.shape[0], L.shape[2]
        Gt, Lt = G.transpose(0, 2, 1), L.transpose(0, 2, 1)
        flat = G.reshape(S * G.shape[1], P)
        N[:P, :P] += flat.T @ flat
        B = Gt @ L                                     # (S, P, q): globals x initial state
        D = Lt @ L                                     # (S, q, q)
        gs = (Gt @ r[:, :, None])[:, :, 0]             # (S, P): each segment's share of g
        ls = (Lt @ r[:, :, None])[:, :, 0]             # (S, q)
        nxt = np.zeros((S, q))                         # a defect's share in the next start
        if len(k):
            Gct, Lct = Gc.transpose(0, 2, 1), Lc.transpose(0, 2, 1)
            flat = Gc.reshape(len(k) * q, P)
            N[:P, :P] += flat.T @ flat
            B[k] += Gct @ Lc
            B[k + 1] -= Gct * w                        # d defect / d next start = -diag(w)
            D[k] += Lct @ Lc
            D[k + 1] += np.diag(w * w)
            gs[k] += (Gct @ c[:, :, None])[:, :, 0]
            ls[k] += (Lct @ c[:, :, None])[:, :, 0]
            nxt[k] = -c * w
            E = -Lct * w                               # (this start, next start) blocks
            rows = o + k[:, None, None] * q + np.arange(q)[None, :, None]
            N[rows, rows.transpose(0, 2, 1) + q] = E
            N[rows.transpose(0, 2, 1) + q, rows] = E
        seg = np.arange(S)
        idx = o + seg[:, None] * q + np.arange(q)                  # (S, q): the locals
        N[:P, o:o + S * q] = B.transpose(1, 0, 2).reshape(P, S * q)
        N[o:o + S * q, :P] = N[:P, o:o + S * q].T
        N[idx[:, :, None], idx[:, None, :]] = D
        scores[row + seg[:, None], idx] = ls
        scores[row + seg[:-1, None], idx[1:]] = nxt[:-1]
        scores[row:row + S, :P] = gs
        row += S
    if hold is not None and any(h.any() for h in hold):
        idx = np.concatenate([o + np.flatnonzero(h.ravel()) for o, h in zip(offsets, hold)])
        diag = np.maximum(N[idx, idx], 1e-300)
        N[idx, :], N[:, idx], scores[:, idx] = 0.0, 0.0, 0.0
        N[idx, idx] = diag
    records = np.concatenate([np.full(blk[2].shape[0], i) for i, blk in enumerate(lin)])
    band = max(2 * blk[2].shape[2] - 1 for blk in lin) if lin else 0
    return Normal(N, scores.sum(axis=0), scores, P, offsets, records, band)


def lm_step(nrm: Normal, lam: float, locs, delta, floor) -> tuple:
    """The Levenberg-Marquardt step at damping ``lam`` from the globals ``delta``, none below
    ``floor``: (globals, per record (S, q)). An unknown at its floor that the step would take
    below it is held there and the step solved again without it (clipping the step instead
    leaves the others' steps the ones that assumed it moved: the fit crawls). The initial
    states are eliminated (:meth:`Normal.schur`) and found back from the globals' step."""
    N, g, P = damped(nrm.N, lam), nrm.g, nrm.P
    A, Bt, D = N[:P, :P], N[P:, :P], N[P:, P:]
    X = nrm.solve_locals(D, np.column_stack([Bt, g[P:]])) if len(D) else np.zeros((0, P + 1))
    DiBt, Dig = X[:, :P], X[:, P]
    S, rhs = A - Bt.T @ DiBt, g[:P] - Bt.T @ Dig
    held = np.zeros(P, bool)
    while True:
        keep = ~held
        zg = np.zeros(P)
        zg[keep] = -solve(S[np.ix_(keep, keep)], rhs[keep])
        below = delta + zg < floor
        now = below & ~held & (delta <= floor + 1e-12)
        if not now.any():
            break
        held |= now
    zl = -(Dig + DiBt @ zg)          # D zl = -(g_l + Bt zg)
    dg, dl = nrm.split(np.concatenate([zg, zl]), locs)
    return np.maximum(delta + dg, floor) - delta, dl


def covariance(nrm: Normal, cost: float, dof: int) -> tuple:
    """(covariance of the global unknowns, sigma^2): per unknown the larger of the
    classical ``sigma^2 (J'J)^-1`` and the cluster-robust one, the segments the clusters and
    the clusters of a record correlated up to :data:`HAC_LAGS` segments apart (Bartlett's
    weights, as Newey and West's estimator: the joined segments share their errors)."""
    sigma2 = 2.0 * cost / dof
    P = nrm.P
    Ninv = inverse(nrm.N)
    rows = nrm.scores @ Ninv[:, :P]                    # each cluster's effect on the globals
    robust = rows.T @ rows
    for lag in range(1, HAC_LAGS + 1):
        same = nrm.records[lag:] == nrm.records[:-lag]
        if not same.any():
            break
        a, b = rows[lag:][same], rows[:-lag][same]
        cross = a.T @ b
        robust += (1.0 - lag / (HAC_LAGS + 1.0)) * (cross + cross.T)
    cov = sigma2 * Ninv[:P, :P]
    classical = np.maximum(np.diag(cov), 1e-300)
    scale = np.sqrt(np.maximum(np.diag(robust), classical) / classical)
    return cov * np.outer(scale, scale), sigma2


def inverse(M: np.ndarray) -> np.ndarray:
    """``M``'s inverse, its pseudo-inverse where it is singular."""
    try:
        return np.linalg.inv(M)
    except np.linalg.LinAlgError:
        return np.linalg.pinv(M)


def flat_directions(A: np.ndarray, names: list, tol: float = RANK_TOL) -> list:
    """The unknowns a pivoted QR of the scaled normal matrix puts past its numerical rank."""
    d = np.sqrt(np.maximum(np.diag(A), 1e-300))
    As = A / np.outer(d, d)
    w, V = np.linalg.eigh(As)
    R_half = (V * np.sqrt(np.maximum(w, 0.0))).T                   # As = R_half' R_half
    _, R, piv = qr(R_half, pivoting=True, mode='economic')
    diag = np.abs(np.diag(R))
    return [names[piv[i]] for i in range(len(piv)) if diag[i] < tol * diag[0]]
