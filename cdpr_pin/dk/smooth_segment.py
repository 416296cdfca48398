"""The pieces of the fixed-interval smoother (:mod:`cdpr_pin.dk.smoother`): the
constant-velocity / constant-acceleration process model, one segment's Gauss-Newton smoother
on the block-tridiagonal normal equations, and the cable-stretch model with its compliance
estimated on the problem profiled over the poses.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cdpr_pin.dk import blocktri
from cdpr_pin.dk.batch import BatchProblem
from cdpr_pin.exceptions import ConfigurationError, SingularPoseError
from cdpr_pin.kinematics.spatial import wrap_angle

__all__ = ["CableStretch", "SegmentSmoother", "process_matrices"]

_ALL: Any = None  # BatchProblem.evaluate: every sample of the segment
_TOL = 1e-6  # Gauss-Newton: predicted decrease of the cost per sample [chi2 / 2]


def process_matrices(
    dt: NDArray[np.float64], q: NDArray[np.float64], order: int = 1
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(F, Q^-1)`` (K-1, d, d), ``d = 6 (order + 1)``, of the constant-velocity (``order``
    1) or constant-acceleration (2) model (module doc) for steps ``dt`` (K-1,) [s] and
    intensities ``q`` (6,) of the white velocity-rate (resp. acceleration-rate) noise."""
    n, m = len(dt), order + 1
    i, j = np.indices((m, m))
    p = (j - i)[None]  # F_ij = dt^(j-i) / (j-i)!  (j >= i)
    fact = np.vectorize(math.factorial)
    Fu = np.where(p >= 0, dt[:, None, None] ** np.maximum(p, 0) / fact(np.maximum(p, 0)), 0.0)
    e = (2 * order + 1 - i - j)[None]  # Q_ij = dt^e / (e (order-i)! (order-j)!)
    Qu = dt[:, None, None] ** e / (e * fact(order - i) * fact(order - j))
    F = np.einsum("kab,ij->kaibj", Fu, np.eye(6)).reshape(n, 6 * m, 6 * m)
    Qi = np.einsum("kab,ij->kaibj", np.linalg.inv(Qu), np.diag(1.0 / q))
    return F, Qi.reshape(n, 6 * m, 6 * m)


class SegmentSmoother:
    """One segment: its measurement rows (BatchProblem, plus direct angle sensors with a
    drifting bias) and process model; state ``[zeta, rates, biases]``.

    ``biased``: ``[(j, meas (K,), sd)]``: the RPY angle ``j`` (3, 4, 5) measured as
    ``zeta_j + b + noise`` with a random-walk bias ``b`` (e.g. the heading of an inclinometer
    or AHRS, an inclinometer's drifting roll/pitch)."""

    def __init__(self, bp: BatchProblem, t: Any, order: int, biased: list) -> None:
        self.bp, self.dt, self.order, self.biased = bp, np.diff(t), order, biased
        self.m = 6 * (order + 1)
        self.d = self.m + len(biased)
        if np.any(~(self.dt > 0)):
            raise ConfigurationError("t: times must increase strictly within a segment")

    def process(self, q: Any) -> tuple:
        """``(F, Q^-1)`` of the state (the pose model plus random-walk biases)."""
        F, Qi = process_matrices(self.dt, q[:6], self.order)
        if not self.biased:
            return F, Qi
        n, m = len(self.dt), self.m
        Fb, Qb = np.zeros((n, self.d, self.d)), np.zeros((n, self.d, self.d))
        Fb[:, :m, :m], Qb[:, :m, :m] = F, Qi
        for i in range(len(self.biased)):
            Fb[:, m + i, m + i], Qb[:, m + i, m + i] = 1.0, 1.0 / (q[6 + i] * self.dt)
        return Fb, Qb

    def _biased_residuals(self, S: Any) -> list:
        return [wrap_angle(S[:, j] + S[:, self.m + i] - y) / sd
                for i, (j, y, sd) in enumerate(self.biased)]  # fmt: skip

    def cost(self, S: NDArray[np.float64], F: Any, Qi: Any) -> float:
        c = self.bp.evaluate(S[:, :6], _ALL, jacobian=False)[1]
        e = S[1:] - np.einsum("kij,kj->ki", F, S[:-1])
        extra = 0.5 * sum(float(r @ r) for r in self._biased_residuals(S))
        return float(c.sum() + 0.5 * np.einsum("ki,kij,kj->", e, Qi, e)) + extra

    def normal_equations(self, S: NDArray[np.float64], F: Any, Qi: Any) -> tuple:
        """``(A, B, g, cost)`` of the Gauss-Newton step at states S (K, d)."""
        M, c = self.bp.evaluate(S[:, :6], _ALL)
        J, r = M[..., :6], M[..., 6]
        K = len(S)
        A, g = np.zeros((K, self.d, self.d)), np.zeros((K, self.d))
        A[:, :6, :6] = np.einsum("kmi,kmj->kij", J, J)
        g[:, :6] = np.einsum("kmi,km->ki", J, r)
        cost = float(c.sum())
        for i, ((j, _, sd), rb) in enumerate(zip(self.biased, self._biased_residuals(S))):
            cols = [j, self.m + i]  # r_b = (zeta_j + b - y) / sd: rows at the angle and bias
            A[np.ix_(range(K), cols, cols)] += 1.0 / sd**2
            g[:, cols] += (rb / sd)[:, None]
            cost += 0.5 * float(rb @ rb)
        e = S[1:] - np.einsum("kij,kj->ki", F, S[:-1])
        FtQi = np.einsum("kji,kjl->kil", F, Qi)
        A[1:] += Qi
        A[:-1] += FtQi @ F
        Qe = np.einsum("kij,kj->ki", Qi, e)
        g[1:] += Qe
        g[:-1] -= np.einsum("kij,kj->ki", FtQi, e)
        return A, -FtQi, g, cost + 0.5 * float(np.einsum("ki,ki->", e, Qe))

    def smooth(self, S: NDArray[np.float64], q: Any, max_iterations: int) -> tuple:
        """Gauss-Newton from S: ``(S, factor, iterations, converged, status)``."""
        F, Qi = self.process(q)
        lam, K = 0.0, len(S)
        for it in range(1, max_iterations + 1):
            A, B, g, cost = self.normal_equations(S, F, Qi)
            if not math.isfinite(cost):
                return S, None, it, False, "singular pose in the trajectory"
            while True:
                Ad = A + lam * np.einsum("kii->ki", A)[:, :, None] * np.eye(self.d) if lam else A
                try:
                    dS = -blocktri.banded_solve(Ad, B, g)
                except SingularPoseError as exc:
                    return S, None, it, False, str(exc)
                dec = -float(np.einsum("ki,ki->", g, dS))
                new = self.cost(S + dS, F, Qi)
                if new <= cost or dec <= _TOL * K:
                    break
                lam = max(1e-6, 10.0 * lam)
                if lam > 1e6:
                    return S, None, it, False, "no descent step (Levenberg-Marquardt damping)"
            S = S + dS
            lam = 0.1 * lam if lam > 1e-6 else 0.0
            if dec <= _TOL * K:
                f = blocktri.factor(self.normal_equations(S, F, Qi)[0], B)
                return S, f, it, True, "converged"
        return S, None, max_iterations, False, f"not converged after {max_iterations} iterations"

    def process_statistics(self, S: Any, Sigma: Any, C: Any) -> tuple:
        """EM statistics of q (6 + biases,): ``E[e_j^T Q_unit^-1 e_j]`` summed over the steps,
        per pose coordinate j (and bias), divided by the dimension of ``e_j``; and K - 1."""
        F, Qi = self.process(np.ones(6 + len(self.biased)))
        e = S[1:] - np.einsum("kij,kj->ki", F, S[:-1])
        FC = F @ C
        E = (np.einsum("ki,kj->kij", e, e) + Sigma[1:] + F @ Sigma[:-1] @ np.swapaxes(F, 1, 2)
             - FC - np.swapaxes(FC, 1, 2))  # fmt: skip
        per = np.einsum("kij,kji->ki", Qi, E)
        m = self.m
        pose = per[:, :m].reshape(-1, self.order + 1, 6).sum(axis=(0, 1)) / (self.order + 1)
        return np.r_[pose, per[:, m:].sum(axis=0)], len(e)

    def residuals(self, S: Any) -> NDArray[np.float64]:
        """Weighted residuals (K, m + biased sensors) at states S."""
        rw = self.bp.evaluate(S[:, :6], _ALL, jacobian=False)[0]
        return np.column_stack([rw, *self._biased_residuals(S)])

    def measurement_statistics(self, S: Any, Sigma: Any) -> tuple:
        """EM statistics of the sensor variances: ``E[r_w^2]`` under the smoothed posterior
        (linearized: ``r_w^2 + diag(J_w Sigma J_w^T)``) summed over the samples, per
        measurement row (m,) and per biased sensor; and K."""
        M, _ = self.bp.evaluate(S[:, :6], _ALL)
        J, r = M[..., :6], M[..., 6]
        rows = r**2 + np.einsum("kmi,kij,kmj->km", J, Sigma[:, :6, :6], J)
        extra = []
        for i, ((j, _, sd), rb) in enumerate(zip(self.biased, self._biased_residuals(S))):
            b = self.m + i
            var = Sigma[:, j, j] + Sigma[:, b, b] + 2.0 * Sigma[:, j, b]
            extra.append(float(np.sum(rb**2 + var / sd**2)))
        return rows.sum(axis=0), np.array(extra), len(S)


class CableStretch:
    """Cable stretch ``compliance (tau - tau_ref)`` added to the measured lengths."""

    def __init__(self, n: int, data: dict, tensions: Any, compliance: Any, ref: Any) -> None:
        self.raw, self.estimate = data, isinstance(compliance, str)
        self.c: Any = None
        self.dtau: Any = None
        self.std: Any = None
        if compliance is None and tensions is None:
            return
        if "lengths" not in data or tensions is None or compliance is None:
            raise ConfigurationError("cable stretch needs lengths, tensions and compliance")
        if self.estimate and compliance != "estimate":
            raise ConfigurationError(f"compliance: a number [m/N] or 'estimate', got "
                                     f"{compliance!r}")  # fmt: skip
        tau = np.asarray(tensions, dtype=float)
        if tau.shape != data["lengths"].shape or not np.all(np.isfinite(tau)):
            raise ConfigurationError(f"tensions: expected finite {data['lengths'].shape} [N]")
        ref = tau.mean(axis=0) if ref is None else np.broadcast_to(np.asarray(ref, float), (n,))
        self.dtau = tau - ref
        self.c = np.zeros(n) if self.estimate else np.broadcast_to(
            np.asarray(compliance, dtype=float), (n,)).copy()  # fmt: skip

    def data(self, a: int, b: int) -> dict:
        out = {k: v[a:b] for k, v in self.raw.items()}
        if self.c is not None:
            out["lengths"] = out["lengths"] + self.c * self.dtau[a:b]
        return out

    def update(self, segs: list, states: list, starts: list, q: Any) -> bool:
        """One Gauss-Newton step of the compliance on the problem profiled over the poses
        (smoothed at the current compliance: Schur complement of the pose block); True if it
        changed by more than 1e-3 sd of the length channels."""
        if not self.estimate:
            return False
        n = len(self.c)
        sd = 1.0 / segs[0].bp.inv_std[:n]
        H, grad = np.zeros((n, n)), np.zeros(n)
        for seg, S, a in zip(segs, states, starts):
            A, B, g, _ = seg.normal_equations(S, *seg.process(q))
            M, _ = seg.bp.evaluate(S[:, :6], _ALL)
            D = -self.dtau[a : a + len(S)] / sd  # d r_w,l_i / d c_i, (K, n)
            Hsc = np.zeros((len(S), seg.d, n))
            Hsc[:, :6] = np.swapaxes(M[:, :n, :6], 1, 2) * D[:, None, :]
            X = blocktri.banded_solve(A, B, Hsc)
            H += np.diag(np.sum(D * D, axis=0)) - np.einsum("kdi,kdj->ij", Hsc, X)
            grad += np.sum(D * M[:, :n, 6], axis=0) - np.einsum("kdi,kd->i", X, g)
        step = -np.linalg.solve(H, grad)
        self.c, self.std = self.c + step, np.sqrt(np.diag(np.linalg.inv(H)))
        return bool(np.max(np.abs(step) * np.sqrt(np.mean(self.dtau**2, axis=0)) / sd) > 1e-3)
