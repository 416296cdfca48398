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
from cdpr_pin.kinematics.spatial import wrap_angle

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.reporting import ProgressCallback

__all__ = ["HARDWARE_STD", "HEADING_STD", "direct_kinematics_smooth", "process_matrices"]

#: Sensor standard deviations of a real robot (IRMA4U, FreeMotion02) [m, rad]: length model
#: error (stretch and geometry) 0.5 mm, swivel 0.16 deg, inclinometer 0.4 deg; the default of
#: the smoother (the per-sample solvers keep the thesis's noise models).
HARDWARE_STD = {
    "lengths": 0.5e-3,
    "swivel": math.radians(0.16),
    "roll_pitch": math.radians(0.4),
    "attitude": math.radians(0.5),
}
#: White-noise sd of a heading (inclinometer/AHRS yaw) about its drifting bias [rad].
HEADING_STD = math.radians(0.1)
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


class _Segment:
    """One segment: its measurement rows (BatchProblem, optional heading with a drifting
    bias) and process model; state ``[zeta, rates, (bias)]``."""

    def __init__(self, bp: BatchProblem, t: Any, order: int, heading: Any = None,
                 heading_std: float = 1.0) -> None:  # fmt: skip
        self.bp, self.dt, self.order = bp, np.diff(t), order
        self.heading, self.w_h = heading, 1.0 / heading_std
        self.d = 6 * (order + 1) + (heading is not None)
        if np.any(~(self.dt > 0)):
            raise ConfigurationError("t: times must increase strictly within a segment")

    def process(self, q: Any) -> tuple:
        """``(F, Q^-1)`` of the state (the pose model plus a random-walk heading bias)."""
        F, Qi = process_matrices(self.dt, q[:6], self.order)
        if self.heading is None:
            return F, Qi
        n, m = len(self.dt), self.d
        Fb, Qb = np.zeros((n, m, m)), np.zeros((n, m, m))
        Fb[:, :-1, :-1], Qb[:, :-1, :-1] = F, Qi
        Fb[:, -1, -1], Qb[:, -1, -1] = 1.0, 1.0 / (q[6] * self.dt)
        return Fb, Qb

    def _heading_residual(self, S: Any) -> Any:
        return self.w_h * wrap_angle(S[:, 5] + S[:, -1] - self.heading)

    def cost(self, S: NDArray[np.float64], F: Any, Qi: Any) -> float:
        rw, c = self.bp.evaluate(S[:, :6], None, jacobian=False)
        e = S[1:] - np.einsum("kij,kj->ki", F, S[:-1])
        extra = 0.0 if self.heading is None else 0.5 * float(np.sum(self._heading_residual(S) ** 2))
        return float(c.sum() + 0.5 * np.einsum("ki,kij,kj->", e, Qi, e)) + extra

    def normal_equations(self, S: NDArray[np.float64], F: Any, Qi: Any) -> tuple:
        """``(A, B, g, cost)`` of the Gauss-Newton step at states S (K, d)."""
        M, c = self.bp.evaluate(S[:, :6], None)
        J, r = M[..., :6], M[..., 6]
        K = len(S)
        A, g = np.zeros((K, self.d, self.d)), np.zeros((K, self.d))
        A[:, :6, :6] = np.einsum("kmi,kmj->kij", J, J)
        g[:, :6] = np.einsum("kmi,km->ki", J, r)
        cost = float(c.sum())
        if self.heading is not None:  # r_h = (psi + b - h) / sd: rows at yaw and bias
            rh, idx = self._heading_residual(S), np.ix_(range(K), [5, -1], [5, -1])
            A[idx] += self.w_h**2
            g[:, 5] += self.w_h * rh
            g[:, -1] += self.w_h * rh
            cost += 0.5 * float(rh @ rh)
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
        """EM statistics of q (7,): ``E[e_j^T Q_unit^-1 e_j]`` summed over the steps, per
        pose coordinate j (and the bias), divided by the dimension of ``e_j``; and K - 1."""
        F, Qi = self.process(np.ones(7))
        e = S[1:] - np.einsum("kij,kj->ki", F, S[:-1])
        FC = F @ C
        E = (np.einsum("ki,kj->kij", e, e) + Sigma[1:] + F @ Sigma[:-1] @ np.swapaxes(F, 1, 2)
             - FC - np.swapaxes(FC, 1, 2))  # fmt: skip
        per = np.einsum("kij,kji->ki", Qi, E)
        m = 6 * (self.order + 1)
        pose = per[:, :m].reshape(-1, self.order + 1, 6).sum(axis=(0, 1)) / (self.order + 1)
        bias = per[:, m:].sum(axis=0)
        return np.r_[pose, bias if len(bias) else [0.0]], len(e)


def _initial_q(Z: Any, t: Any, bounds: list, order: int, head: Any) -> Any:
    """Noise-inflated guess of q from differences of the per-sample poses (and heading)."""
    num, den, nb, db = np.zeros(6), 0.0, 0.0, 0.0
    c = 2.0 / 3.0 if order == 1 else 11.0 / 20.0  # var of the (order+1)-th difference / q dt^..
    for a, b in bounds:
        if b - a >= order + 2:
            dt = np.diff(t[a:b])
            num += np.sum(np.diff(Z[a:b], order + 1, axis=0) ** 2, axis=0)
            den += float(np.sum(c * dt[order:] ** (2 * order + 1)))
            if head is not None:
                nb += float(np.sum(np.diff(wrap_angle(head[a:b] - Z[a:b, 5])) ** 2))
                db += float(np.sum(dt))
    q = np.maximum(num / den if den else np.ones(6), 1e-12)
    return q if head is None else np.r_[q, max(nb / db if db else 1e-6, 1e-12)]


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
    heading: ArrayLike | None = None,
    heading_std: float = HEADING_STD,
    tensions: ArrayLike | None = None,
    compliance: ArrayLike | str | None = None,
    reference_tension: ArrayLike | None = None,
    order: int = 1,
    max_iterations: int = 30,
    em_iterations: int = 30,
    progress: ProgressCallback | None = None,
    **series_options: Any,
) -> DKSmoothResult:
    """Smoothed poses of a whole series (module doc), restarted at every segment.

    ``guess`` and ``segment`` as :func:`~cdpr_pin.dk.series.direct_kinematics_series` (the
    start); ``t`` (N,) sample times [s]; ``weights`` sensor sd's (default
    :data:`HARDWARE_STD`); ``process_std`` (6,) ``sqrt(q)`` [m/s^1.5, rad/s^1.5] (or 7 with a
    heading: the bias's random walk [rad/s^0.5]; default: estimated by EM, at most
    ``em_iterations`` rounds); ``heading`` (N,) [rad]: a drifting yaw measurement (the yaw
    of an inclinometer or AHRS, any zero) ``psi + b(t)`` with a random-walk bias ``b`` and
    white noise of sd ``heading_std``; ``tensions`` (N, n) [N] with ``compliance`` ((n,) or
    scalar [m/N], or "estimate") and ``reference_tension`` (n,) (default: the series' mean
    tension, right when the lengths were calibrated on this series without a stretch model;
    0 for unstretched lengths); ``order`` 1 (constant velocity) or 2 (constant
    acceleration). Other keywords go to the series.
    """
    n_samples, data = measurement_arrays(
        robot.n_cables, lengths=lengths, swivel=swivel, roll_pitch=roll_pitch, attitude=attitude
    )
    t = _times(t, n_samples)
    if order not in (1, 2):
        raise ConfigurationError(f"order: 1 (constant velocity) or 2 (constant acceleration), "
                                 f"got {order!r}")  # fmt: skip
    head = None if heading is None else _times(heading, n_samples, "heading")
    std = {**HARDWARE_STD, **(weights or {})}
    stretch = _Stretch(robot.n_cables, data, tensions, compliance, reference_tension)
    per_sample = direct_kinematics_series(
        robot, guess, **stretch.data(0, n_samples), weights=std, t=t, segment=segment,
        progress=progress, **series_options,
    )  # fmt: skip
    starts = list(segment_starts(segment, n_samples))
    bounds = list(zip(starts, [*starts[1:], n_samples]))
    Z0 = _filled(per_sample.zeta_rpy, per_sample.ok, bounds)
    template = DKProblem(robot, **{k: v[0] for k, v in data.items()}, weights=std,
                         roll_pitch_mode="weighted")  # fmt: skip
    fixed_q = process_std is not None
    q = _process_q(process_std, head is not None) if fixed_q else _initial_q(Z0, t, bounds,
                                                                             order, head)  # fmt: skip
    states = [_initial_states(Z0[a:b], t[a:b], order, head) for a, b in bounds]
    rounds = 1 if fixed_q and not stretch.estimate else max(1, em_iterations)
    for rnd in range(rounds):
        segs = [_Segment(BatchProblem(robot, template, stretch.data(a, b)), t[a:b], order,
                         None if head is None else head[a:b], heading_std)
                for a, b in bounds]  # fmt: skip
        out = [seg.smooth(S, q, max_iterations) for seg, S in zip(segs, states)]
        states = [o[0] for o in out]
        covs = [blocktri.selected_inverse(o[1]) if o[1] is not None else None for o in out]
        changed = stretch.update(segs, states, starts, q)
        if not fixed_q:
            q_new = _em_q(segs, states, covs, q)
            changed = changed or bool(np.max(np.abs(np.log(q_new / q))) > 1e-2)
            q = q_new
        if progress is not None:
            progress(rnd + 1, rounds, "smoother (EM rounds)")
        if not changed:
            break
    res = _result(robot, template, segs, out, covs, per_sample, t, starts, q, stretch,
                  series_options)  # fmt: skip
    if head is not None:
        res.__dict__["heading_bias"] = np.concatenate([o[0][:, -1] for o in out])
    return res


def _em_q(segs: list, states: list, covs: list, q: Any) -> Any:
    """The EM update of the process intensities from every converged segment."""
    num, den = np.zeros(7), 0
    for seg, S, cov in zip(segs, states, covs):
        if cov is not None and len(S) > 1:
            s_num, s_den = seg.process_statistics(S, *cov)
            num, den = num + s_num, den + s_den
    if not den:
        return q
    return np.maximum(num[: len(q)] / den, 1e-14)


def _times(t: Any, n_samples: int, name: str = "t") -> NDArray[np.float64]:
    """A finite (N,) array (sample times [s], heading [rad])."""
    try:
        arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(f"{name}: expected {n_samples} numbers") from exc
    if arr.shape != (n_samples,) or not np.all(np.isfinite(arr)):
        raise ConfigurationError(f"{name}: expected {n_samples} finite numbers, got shape "
                                 f"{arr.shape}")  # fmt: skip
    return arr


def _process_q(process_std: Any, heading: bool) -> NDArray[np.float64]:
    size = 7 if heading else 6
    try:
        sd = np.broadcast_to(np.asarray(process_std, dtype=float), (size,))
    except ValueError as exc:
        raise ConfigurationError(f"process_std: expected {size} numbers") from exc
    if not np.all(np.isfinite(sd)) or np.any(sd <= 0):
        raise ConfigurationError(f"process_std: {size} numbers > 0 [m/s^1.5 x3, rad/s^1.5 x3"
                                 + (", heading bias rad/s^0.5]" if heading else "]"))
    return sd**2


def _filled(Z: Any, ok: Any, bounds: list) -> NDArray[np.float64]:
    """The per-sample poses with failed samples replaced by the nearest ok sample of their
    segment (and angles unwrapped along the segment)."""
    Z = np.array(Z, dtype=float)
    for a, b in bounds:
        good = np.flatnonzero(ok[a:b] & np.all(np.isfinite(Z[a:b]), axis=1))
        if len(good) and len(good) < b - a:
            near = good[np.abs(np.arange(b - a)[:, None] - good[None]).argmin(axis=1)]
            Z[a:b] = Z[a:b][near]
        Z[a:b, 3:] = np.unwrap(Z[a:b, 3:], axis=0)
    return Z


def _initial_states(Z: Any, t: Any, order: int, head: Any) -> Any:
    """States ``[zeta, rates (finite differences), (bias: the mean heading offset)]``."""
    S = np.zeros((len(Z), 6 * (order + 1) + (head is not None)))
    S[:, :6] = Z
    for j in range(order):
        if len(Z) > 1:
            S[:, 6 * (j + 1) : 6 * (j + 2)] = np.gradient(S[:, 6 * j : 6 * (j + 1)], t, axis=0)
    if head is not None:
        off = wrap_angle(head - Z[:, 5])
        S[:, -1] = np.angle(np.mean(np.exp(1j * off)))
    return S


class _Stretch:
    """Cable stretch ``compliance (tau - tau_ref)`` added to the measured lengths."""

    def __init__(self, n: int, data: dict, tensions: Any, compliance: Any, ref: Any) -> None:
        self.raw, self.estimate = data, isinstance(compliance, str)
        self.c = self.dtau = self.std = None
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
            M, _ = seg.bp.evaluate(S[:, :6], None)
            D = -self.dtau[a : a + len(S)] / sd  # d r_w,l_i / d c_i, (K, n)
            Hsc = np.zeros((len(S), seg.d, n))
            Hsc[:, :6] = np.swapaxes(M[:, :n, :6], 1, 2) * D[:, None, :]
            X = blocktri.banded_solve(A, B, Hsc)
            H += np.diag(np.sum(D * D, axis=0)) - np.einsum("kdi,kdj->ij", Hsc, X)
            grad += np.sum(D * M[:, :n, 6], axis=0) - np.einsum("kdi,kd->i", X, g)
        step = -np.linalg.solve(H, grad)
        self.c, self.std = self.c + step, np.sqrt(np.diag(np.linalg.inv(H)))
        return bool(np.max(np.abs(step) * np.sqrt(np.mean(self.dtau**2, axis=0)) / sd) > 1e-3)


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
        zeta=zeta, zeta_rpy=Z, velocity_rpy=S[:, 6:12], std=std, ok=converged & consistent,
        converged=converged, consistent=consistent, weighted_residual=rw,
        sensor_std=template.sensor_std, channels=template.channels, sensors=template.sensors,
        t=t, restarts=tuple(starts), iterations=tuple(o[2] for o in out),
        segment_status=tuple(o[4] for o in out), process_std=np.sqrt(q),
        compliance=None if stretch.c is None else stretch.c.copy(), compliance_std=stretch.std,
        failures=failures,
        per_sample=per_sample,
    )  # fmt: skip
