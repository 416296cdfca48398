"""Fixed-interval smoothing of a DK series: the poses of a whole log at once, for offline pose
estimation (issue 16).

Per segment (samples ``k = 0..K-1``, times ``t_k``) the state is ``s_k = [zeta_k, v_k]``
(RPY pose and its rate, 12 numbers) with a constant-velocity process model (white
acceleration of intensity ``q_j`` per coordinate):

    s_{k+1} = F_k s_k + w_k,  F_k = [[I, dt I], [0, I]],
    Q_k = [[dt^3/3, dt^2/2], [dt^2/2, dt]] (x) diag(q)

and the measurement rows of every sample are the DK residuals of the kinematics core (all six
coordinates unknown, roll/pitch weighted, :class:`~cdpr_pin.dk.batch.BatchProblem`). The
smoothed trajectory minimizes

    1/2 sum_k ||r_w(zeta_k)||^2 + 1/2 sum_k e_k^T Q_k^-1 e_k,  e_k = s_{k+1} - F_k s_k

by Gauss-Newton (Levenberg-Marquardt damping after a failed step) on the block-tridiagonal
normal equations (:mod:`cdpr_pin.dk.blocktri`); the smoothed covariance is the inverse of the
Gauss-Newton Hessian (the Rauch-Tung-Striebel smoother of the linearized problem). The start
is the warm-started series (:func:`~cdpr_pin.dk.series.direct_kinematics_series`, fixed
roll/pitch), restarted at every segment; segments are smoothed independently. Unless given
(``process_std``), ``q`` is estimated from the data by expectation-maximization (the expected
process residuals under the smoothed posterior).

Cable stretch (optional): with load-cell ``tensions`` and a ``compliance`` [m/N] the model
length is ``lengths + compliance (tau - tau_ref)``; ``compliance="estimate"`` estimates one
compliance per cable from the smoothed length residuals (no external truth).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.dk import blocktri, checks
from cdpr_pin.dk.batch import BatchProblem
from cdpr_pin.dk.problem import SENSORS, DKProblem, measurement_arrays
from cdpr_pin.dk.series import direct_kinematics_series, segment_starts
from cdpr_pin.dk.smooth_result import DKSmoothResult
from cdpr_pin.exceptions import ConfigurationError, SingularPoseError
from cdpr_pin.kinematics.orientation import convert_pose

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.reporting import ProgressCallback

__all__ = ["HARDWARE_STD", "direct_kinematics_smooth", "process_matrices"]

#: Sensor standard deviations of a real robot (IRMA4U, FreeMotion02) [m, rad]: length model
#: error (stretch and geometry) 0.5 mm, swivel 0.16 deg, inclinometer 0.4 deg; the default of
#: the smoother (the per-sample solvers keep the thesis's noise models).
HARDWARE_STD = {
    "lengths": 0.5e-3,
    "swivel": math.radians(0.16),
    "roll_pitch": math.radians(0.4),
    "attitude": math.radians(0.5),
}
_TOL = 1e-6  # Gauss-Newton: predicted decrease of the cost per sample [chi2 / 2]


def process_matrices(
    dt: NDArray[np.float64], q: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(F, Q^-1)`` (K-1, 12, 12) of the constant-velocity model (module doc) for steps
    ``dt`` (K-1,) [s] and intensities ``q`` (6,) [m^2/s^3, rad^2/s^3]."""
    n = len(dt)
    F = np.tile(np.eye(12), (n, 1, 1))
    F[:, range(6), range(6, 12)] = dt[:, None]
    det = dt**4 / 12.0
    unit = np.empty((n, 2, 2))  # inverse of [[dt^3/3, dt^2/2], [dt^2/2, dt]]
    unit[:, 0, 0], unit[:, 1, 1] = dt / det, dt**3 / 3.0 / det
    unit[:, 0, 1] = unit[:, 1, 0] = -(dt**2) / 2.0 / det
    Qi = np.einsum("kab,ij->kaibj", unit, np.diag(1.0 / q)).reshape(n, 12, 12)
    return F, Qi


class _Segment:
    """One segment: its measurement rows (BatchProblem) and process model."""

    def __init__(self, bp: BatchProblem, t: NDArray[np.float64]) -> None:
        self.bp, self.dt = bp, np.diff(t)
        if np.any(~(self.dt > 0)):
            raise ConfigurationError("t: times must increase strictly within a segment")

    def cost(self, S: NDArray[np.float64], F: Any, Qi: Any) -> float:
        rw, c = self.bp.evaluate(S[:, :6], None, jacobian=False)
        e = S[1:] - np.einsum("kij,kj->ki", F, S[:-1])
        return float(c.sum() + 0.5 * np.einsum("ki,kij,kj->", e, Qi, e))

    def normal_equations(self, S: NDArray[np.float64], F: Any, Qi: Any) -> tuple:
        """``(A, B, g, cost)`` of the Gauss-Newton step at states S (K, 12)."""
        M, c = self.bp.evaluate(S[:, :6], None)
        J, r = M[..., :6], M[..., 6]
        K = len(S)
        A, g = np.zeros((K, 12, 12)), np.zeros((K, 12))
        A[:, :6, :6] = np.einsum("kmi,kmj->kij", J, J)
        g[:, :6] = np.einsum("kmi,km->ki", J, r)
        e = S[1:] - np.einsum("kij,kj->ki", F, S[:-1])
        FtQi = np.einsum("kji,kjl->kil", F, Qi)
        A[1:] += Qi
        A[:-1] += FtQi @ F
        Qe = np.einsum("kij,kj->ki", Qi, e)
        g[1:] += Qe
        g[:-1] -= np.einsum("kij,kj->ki", FtQi, e)
        cost = float(c.sum() + 0.5 * np.einsum("ki,ki->", e, Qe))
        return A, -FtQi, g, cost

    def smooth(self, S: NDArray[np.float64], q: Any, max_iterations: int) -> tuple:
        """Gauss-Newton from S: ``(S, factor, iterations, converged, status)``."""
        F, Qi = process_matrices(self.dt, q)
        lam, K = 0.0, len(S)
        for it in range(1, max_iterations + 1):
            A, B, g, cost = self.normal_equations(S, F, Qi)
            if not math.isfinite(cost):
                return S, None, it, False, "singular pose in the trajectory"
            while True:
                Ad = A + lam * np.einsum("kii->ki", A)[:, :, None] * np.eye(12) if lam else A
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
        """EM statistics of q: ``(sum_k tr(Q_unit,k^-1 E[e_kj e_kj^T]) per coordinate j,
        K - 1)`` under the smoothed posterior."""
        F, Qi = process_matrices(self.dt, np.ones(6))
        e = S[1:] - np.einsum("kij,kj->ki", F, S[:-1])
        FC = F @ C
        E = (np.einsum("ki,kj->kij", e, e) + Sigma[1:] + F @ Sigma[:-1] @ np.swapaxes(F, 1, 2)
             - FC - np.swapaxes(FC, 1, 2))  # fmt: skip
        return np.einsum("kij,kji->ki", Qi, E).reshape(-1, 2, 6).sum(axis=(0, 1)), len(e)


def _initial_q(Z: NDArray[np.float64], t: NDArray[np.float64], starts: Any) -> Any:
    """Noise-inflated guess of q from second differences of the per-sample poses."""
    num, den = np.zeros(6), 0.0
    for a, b in zip(starts, [*starts[1:], len(Z)]):
        if b - a >= 3:
            dt = np.diff(t[a:b])
            d2 = np.diff(Z[a:b], 2, axis=0)
            num += np.sum(d2**2, axis=0)
            den += float(np.sum(2.0 / 3.0 * dt[1:] ** 3))
    return np.maximum(num / den if den else np.ones(6), 1e-12)


def direct_kinematics_smooth(
    robot: Robot,
    guess: ArrayLike,
    lengths: ArrayLike | None = None,
    swivel: ArrayLike | None = None,
    roll_pitch: ArrayLike | None = None,
    weights: Mapping[str, Any] | None = None,
    *,
    t: ArrayLike,
    attitude: ArrayLike | None = None,
    segment: ArrayLike | None = None,
    process_std: ArrayLike | None = None,
    tensions: ArrayLike | None = None,
    compliance: ArrayLike | str | None = None,
    reference_tension: ArrayLike | None = None,
    max_iterations: int = 30,
    em_iterations: int = 30,
    progress: ProgressCallback | None = None,
    **series_options: Any,
) -> DKSmoothResult:
    """Smoothed poses of a whole series (module doc), restarted at every segment.

    ``guess`` and ``segment`` as :func:`~cdpr_pin.dk.series.direct_kinematics_series` (the
    start); ``t`` (N,) sample times [s]; ``weights`` sensor sd's (default
    :data:`HARDWARE_STD`); ``process_std`` (6,) ``sqrt(q)`` [m/s^1.5, rad/s^1.5] (default:
    estimated by EM, at most ``em_iterations`` rounds); ``tensions`` (N, n) [N] with
    ``compliance`` ((n,) or scalar [m/N], or "estimate") and ``reference_tension`` (n,)
    (default: the series' mean tension, right when the lengths were calibrated on this series
    without a stretch model; 0 for unstretched lengths). Other keywords go to the series.
    """
    n_samples, data = measurement_arrays(
        robot.n_cables, lengths=lengths, swivel=swivel, roll_pitch=roll_pitch, attitude=attitude
    )
    t = _times(t, n_samples)
    std = {**HARDWARE_STD, **(weights or {})}
    stretch = _Stretch(robot.n_cables, data, tensions, compliance, reference_tension)
    per_sample = direct_kinematics_series(
        robot, guess, **stretch.data(0, n_samples), weights=std, t=t, segment=segment, progress=progress,
        **series_options,
    )  # fmt: skip
    starts = list(segment_starts(segment, n_samples))
    stops = [*starts[1:], n_samples]
    Z0 = _filled(per_sample.zeta_rpy, per_sample.ok, starts, stops)
    sensors = tuple(k for k in SENSORS if k in data)
    template = DKProblem(robot, **{k: data[k][0] for k in sensors}, weights=std,
                         roll_pitch_mode="weighted")  # fmt: skip
    fixed_q = process_std is not None
    q = _process_q(process_std) if fixed_q else _initial_q(Z0, t, starts)
    states = [_initial_states(Z0[a:b], t[a:b]) for a, b in zip(starts, stops)]
    rounds = 1 if fixed_q and not stretch.estimate else max(1, em_iterations)
    for rnd in range(rounds):
        segs = [_Segment(BatchProblem(robot, template, stretch.data(a, b)), t[a:b])
                for a, b in zip(starts, stops)]  # fmt: skip
        out = [seg.smooth(S, q, max_iterations) for seg, S in zip(segs, states)]
        states = [o[0] for o in out]
        covs = [blocktri.selected_inverse(o[1]) if o[1] is not None else None for o in out]
        changed = stretch.update(segs, states, starts)
        if not fixed_q:
            num, den = np.zeros(6), 0
            for seg, S, cov in zip(segs, states, covs):
                if cov is not None and len(S) > 1:
                    s_num, s_den = seg.process_statistics(S, *cov)
                    num, den = num + s_num, den + s_den
            q_new = np.maximum(num / (2.0 * den), 1e-14) if den else q
            changed = changed or bool(np.max(np.abs(np.log(q_new / q))) > 1e-2)
            q = q_new
        if progress is not None:
            progress(rnd + 1, rounds, "smoother (EM rounds)")
        if not changed:
            break
    return _result(robot, template, segs, out, covs, per_sample, t, starts, q, stretch,
                   series_options)  # fmt: skip


def _times(t: Any, n_samples: int) -> NDArray[np.float64]:
    try:
        arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(f"t: expected {n_samples} sample times [s]") from exc
    if arr.shape != (n_samples,) or not np.all(np.isfinite(arr)):
        raise ConfigurationError(f"t: expected {n_samples} finite sample times [s], got "
                                 f"shape {arr.shape}")  # fmt: skip
    return arr


def _process_q(process_std: Any) -> NDArray[np.float64]:
    sd = np.broadcast_to(np.asarray(process_std, dtype=float), (6,))
    if not np.all(np.isfinite(sd)) or np.any(sd <= 0):
        raise ConfigurationError("process_std: 6 numbers > 0 [m/s^1.5 x3, rad/s^1.5 x3]")
    return sd**2


def _filled(Z: Any, ok: Any, starts: list, stops: list) -> NDArray[np.float64]:
    """The per-sample poses with failed samples replaced by the nearest ok sample of their
    segment (and angles unwrapped along the segment)."""
    Z = np.array(Z, dtype=float)
    for a, b in zip(starts, stops):
        good = np.flatnonzero(ok[a:b] & np.all(np.isfinite(Z[a:b]), axis=1))
        if len(good) and len(good) < b - a:
            near = good[np.abs(np.arange(b - a)[:, None] - good[None]).argmin(axis=1)]
            Z[a:b] = Z[a:b][near]
        Z[a:b, 3:] = np.unwrap(Z[a:b, 3:], axis=0)
    return Z


def _initial_states(Z: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
    S = np.zeros((len(Z), 12))
    S[:, :6] = Z
    if len(Z) > 1:
        S[:, 6:] = np.gradient(Z, t, axis=0)
    return S


class _Stretch:
    """Cable stretch ``compliance (tau - tau_ref)`` added to the measured lengths."""

    def __init__(self, n: int, data: dict, tensions: Any, compliance: Any, ref: Any) -> None:
        self.raw, self.estimate = data, isinstance(compliance, str)
        self.c = self.dtau = None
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

    def update(self, segs: list, states: list, starts: list) -> bool:
        """Least-squares compliance from the smoothed length residuals (True if changed)."""
        if not self.estimate:
            return False
        n = len(self.c)
        r = np.concatenate([seg.bp.evaluate(S[:, :6], None, jacobian=False)[0][:, :n]
                            for seg, S in zip(segs, states)])  # fmt: skip
        sd = 1.0 / segs[0].bp.inv_std[:n]
        d = np.concatenate([self.dtau[a : a + len(S)] for a, S in zip(starts, states)])
        step = np.sum(r * sd * d, axis=0) / np.sum(d * d, axis=0)  # r_l = l(z) - l_meas - c d
        self.c = self.c + step
        return bool(np.max(np.abs(step) * np.sqrt(np.mean(d * d, axis=0)) / sd) > 1e-3)


def _result(robot: Robot, template: DKProblem, segs: list, out: list, covs: list,
            per_sample: Any, t: Any, starts: list, q: Any, stretch: _Stretch,
            options: dict) -> DKSmoothResult:  # fmt: skip
    S = np.concatenate([o[0] for o in out])
    Z = S[:, :6].copy()
    Z[:, 3:] = (Z[:, 3:] + np.pi) % (2 * np.pi) - np.pi
    std = np.concatenate([np.sqrt(np.einsum("kii->ki", c[0][:, :6, :6])) if c is not None
                          else np.full((len(o[0]), 6), np.nan) for o, c in zip(out, covs)])  # fmt: skip
    rw = np.concatenate([seg.bp.evaluate(o[0][:, :6], None, jacobian=False)[0]
                         for seg, o in zip(segs, out)])  # fmt: skip
    converged = np.concatenate([np.full(len(o[0]), o[3]) for o in out])
    alpha = options.get("consistency_alpha", 1e-6)
    consistent = np.einsum("km,km->k", rw, rw) <= checks.chi2_threshold(rw.shape[1], alpha)
    failures = {}
    for a, o in zip(starts, out):
        for k in range(a, a + len(o[0])):
            if not o[3]:
                failures[k] = f"segment starting at sample {a}: {o[4]}"
            elif not consistent[k]:
                failures[k] = "inconsistent measurements (chi-square test on the smoothed pose)"
    zeta = Z if robot.orientation.name == "rpy" else convert_pose(Z, "rpy", robot.orientation)
    return DKSmoothResult(
        zeta=zeta, zeta_rpy=Z, velocity_rpy=S[:, 6:], std=std, ok=converged & consistent,
        converged=converged, consistent=consistent, weighted_residual=rw,
        sensor_std=template.sensor_std, channels=template.channels, sensors=template.sensors,
        t=t, restarts=tuple(starts), iterations=tuple(o[2] for o in out),
        segment_status=tuple(o[4] for o in out), process_std=np.sqrt(q),
        compliance=None if stretch.c is None else stretch.c.copy(), failures=failures,
        per_sample=per_sample,
    )  # fmt: skip
