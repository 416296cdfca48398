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

Angle sensors with a drifting bias (optional): a ``heading`` (an inclinometer's or AHRS's
yaw, any zero) and, with ``tilt_bias``, the inclinometer's roll/pitch are measured as
``angle + b(t) + noise`` with a random-walk bias ``b`` per channel, one more state each
(its intensity estimated by EM too).

Cable stretch (optional): with load-cell ``tensions`` and a ``compliance`` [m/N] the model
length is ``lengths + compliance (tau - tau_ref)``; ``compliance="estimate"`` estimates one
compliance per cable by Gauss-Newton on the problem profiled over the poses (no external
truth; :class:`~cdpr_pin.dk.smooth_segment.CableStretch`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.dk import blocktri, checks
from cdpr_pin.dk.batch import BatchProblem
from cdpr_pin.dk.problem import DKProblem, measurement_arrays
from cdpr_pin.dk.series import direct_kinematics_series, segment_starts
from cdpr_pin.dk.smooth_auto import (
    TILT_DRIFT,
    UNCERTAINTY,
    long_run_factors,
    resolve_compliance,
    resolve_noise,
    resolve_tilt_bias,
    tilt_drift,
    variance_update,
)
from cdpr_pin.dk.smooth_result import DKSmoothResult
from cdpr_pin.dk.smooth_segment import CableStretch, SegmentSmoother
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.kinematics.orientation import convert_pose
from cdpr_pin.kinematics.spatial import wrap_angle

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.reporting import ProgressCallback

__all__ = ["HARDWARE_STD", "HEADING_STD", "direct_kinematics_smooth"]
_ALL: Any = None  # BatchProblem.evaluate: every sample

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


def _initial_q(Z: Any, t: Any, bounds: list, order: int, biased: list) -> Any:
    """Noise-inflated guess of q from differences of the per-sample poses (and of the
    offsets of the biased angle sensors)."""
    num, den, nb, db = np.zeros(6), 0.0, np.zeros(len(biased)), 0.0
    c = 2.0 / 3.0 if order == 1 else 11.0 / 20.0  # var of the (order+1)-th difference / q dt^..
    for a, b in bounds:
        if b - a >= order + 2:
            dt = np.diff(t[a:b])
            num += np.sum(np.diff(Z[a:b], order + 1, axis=0) ** 2, axis=0)
            den += float(np.sum(c * dt[order:] ** (2 * order + 1)))
            for i, (j, y, _) in enumerate(biased):
                nb[i] += float(np.sum(np.diff(wrap_angle(y[a:b] - Z[a:b, j])) ** 2))
            db += float(np.sum(dt))
    q = np.maximum(num / den if den else np.ones(6), 1e-12)
    floor = np.array([sd**2 for _, _, sd in biased])  # at least sd per sqrt(s): EM shrinks it
    return np.r_[q, np.maximum(nb / db if db else floor, floor)]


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
    tilt_bias: bool | str = "auto",
    tilt_std: float = HEADING_STD,
    tensions: ArrayLike | None = None,
    compliance: ArrayLike | str | None = "auto",
    reference_tension: ArrayLike | None = None,
    noise: str = "auto",
    uncertainty: str = "correlated",
    order: int = 1,
    max_iterations: int = 30,
    em_iterations: int = 30,
    progress: ProgressCallback | None = None,
    **series_options: Any,
) -> DKSmoothResult:
    """Smoothed poses of a whole series (module doc), restarted at every segment.

    ``guess`` and ``segment`` as :func:`~cdpr_pin.dk.series.direct_kinematics_series` (the
    start); ``t`` (N,) sample times [s]; ``weights`` sensor sd's (default
    :data:`HARDWARE_STD`); ``process_std`` (6,) ``sqrt(q)`` [m/s^1.5, rad/s^1.5] (the biases'
    then estimated; or also one per biased sensor, roll, pitch then heading: the bias's random
    walk [rad/s^0.5]; default: all estimated by EM, at most ``em_iterations`` rounds);
    ``heading`` (N,) [rad]: a drifting yaw measurement (the yaw of an inclinometer or AHRS,
    any zero) ``psi + b(t)`` with a random-walk bias ``b`` and white noise of sd
    ``heading_std``; ``tilt_bias`` "auto" (on with swivel angles,
    :func:`~cdpr_pin.dk.smooth_auto.resolve_tilt_bias`), "on"/True, "off"/False: the
    roll/pitch also drift (a random-walk bias each, white noise of sd ``tilt_std``);
    ``tensions`` (N, n) [N] with ``compliance`` "auto" (estimated when observable,
    :func:`~cdpr_pin.dk.smooth_auto.resolve_compliance`), "estimate", "off", or (n,) or
    scalar [m/N], and ``reference_tension`` (n,) (default: the series' mean tension, right
    when the lengths were calibrated on this series without a stretch model; 0 for
    unstretched lengths); ``noise`` "auto" or "fixed" and ``uncertainty``
    "correlated" or "white" (:mod:`~cdpr_pin.dk.smooth_auto`); ``order`` 1 (constant
    velocity) or 2 (constant acceleration). Other keywords go to the series. What was chosen
    and why: ``DKSmoothResult.choices``.
    """
    call = {k: v for k, v in locals().items() if k != "series_options"}
    n_samples, data = measurement_arrays(
        robot.n_cables, lengths=lengths, swivel=swivel, roll_pitch=roll_pitch, attitude=attitude
    )
    t = _times(t, n_samples)
    if order not in (1, 2):
        raise ConfigurationError(f"order: 1 (constant velocity) or 2 (constant acceleration), "
                                 f"got {order!r}")  # fmt: skip
    starts = list(segment_starts(segment, n_samples))
    bounds = list(zip(starts, [*starts[1:], n_samples]))
    use_tilt, tilt_why = resolve_tilt_bias(tilt_bias, data, max(b - a for a, b in bounds))
    compliance, tensions, stretch_why = resolve_compliance(compliance, tensions, data, n_samples)
    estimate_noise, noise_why = resolve_noise(noise)
    if uncertainty not in UNCERTAINTY:
        raise ConfigurationError(f"uncertainty: one of {UNCERTAINTY}, got {uncertainty!r}")
    choices = {"tilt_bias": tilt_why, "compliance": stretch_why, "noise": noise_why}
    std = {**HARDWARE_STD, **(weights or {})}
    biased = []  # (RPY angle index, measurements, white-noise sd)
    if use_tilt:
        biased += [(3, data["roll_pitch"][:, 0], tilt_std), (4, data["roll_pitch"][:, 1], tilt_std)]
    if heading is not None:
        biased.append((5, _times(heading, n_samples, "heading"), heading_std))
    stretch = CableStretch(robot.n_cables, data, tensions, compliance, reference_tension)
    per_sample = direct_kinematics_series(
        robot, guess, **stretch.data(0, n_samples), weights=std, t=t, segment=segment,
        progress=progress, **series_options,
    )  # fmt: skip
    Z0 = _filled(per_sample.zeta_rpy, per_sample.ok, bounds)
    rows = [k for k in data if not (use_tilt and k == "roll_pitch")]  # biased: own rows
    given = DKProblem(robot, **{k: data[k][0] for k in rows}, weights=std,
                      roll_pitch_mode="weighted")  # fmt: skip
    q = _initial_q(Z0, t, bounds, order, biased)
    q, q_free = _process_q(process_std, q)
    states = [_initial_states(Z0[a:b], t[a:b], order, [y[a:b] for _, y, _ in biased],
                              [j for j, _, _ in biased]) for a, b in bounds]  # fmt: skip
    var = np.ones(given.n_measurements + len(biased))  # variance factors of the given sd's
    r_free = np.r_[np.zeros(given.n_measurements, bool), np.full(len(biased), estimate_noise)]
    iterate = q_free.any() or stretch.estimate or r_free.any()
    rounds = max(1, em_iterations) if iterate else 1
    build = _Builder(robot, given, data, rows, stretch, bounds, t, order, biased)
    for rnd in range(rounds):
        template, segs, sd_b = build(var)
        out = [seg.smooth(S, q, max_iterations) for seg, S in zip(segs, states)]
        states = [o[0] for o in out]
        covs = [blocktri.selected_inverse(o[1]) if o[1] is not None else None for o in out]
        changed = stretch.update(segs, states, starts, q)
        if q_free.any():
            q_new = np.where(q_free, _em_q(segs, states, covs, q), q)
            changed = changed or bool(np.max(np.abs(np.log(q_new / q))) > 1e-2)
            q = q_new
        if r_free.any():
            var_new = np.where(r_free, _em_r(segs, states, covs, var), var)
            var_new[given.n_measurements :] = np.maximum(var_new[given.n_measurements :], 1.0)
            changed = changed or bool(np.max(np.abs(np.log(var_new / var))) > 2e-2)
            var = var_new
        if progress is not None:
            progress(rnd + 1, rounds, "smoother (EM rounds)")
        if not changed:
            break
    bias = np.concatenate([o[0][:, segs[0].m :] for o in out])
    if tilt_bias == "auto" and use_tilt:
        drift = tilt_drift(bias[:, :2], bounds, [sd for _, _, sd in sd_b[:2]])
        if drift < TILT_DRIFT:  # no drift seen: the bias would carry geometry errors
            res = direct_kinematics_smooth(**{**call, "tilt_bias": "off"}, **series_options)
            why = (f"off (auto: tried, no drift: rms {drift:.2f} white-noise sd < "
                   f"{TILT_DRIFT:g})")  # fmt: skip
            return replace(res, choices={**res.choices, "tilt_bias": why})
        choices["tilt_bias"] += f", drift rms {drift:.1f} white-noise sd"
    biases = {"heading_bias": bias[:, -1] if heading is not None else None,
              "tilt_bias": bias[:, :2] if use_tilt else None, "choices": choices,
              "bias_sensor_std": np.array([sd for _, _, sd in sd_b])}  # fmt: skip
    if uncertainty == "correlated":
        factors = long_run_factors([seg.residuals(S) for seg, S in zip(segs, states)])
        covs_u = _inflated_covariances(build(var * factors)[1], states, covs, q)
        biases["variance_inflation"] = factors
        choices["uncertainty"] = (
            f"correlated errors (sensor variances x {np.min(factors):.1f}"
            f"-{np.max(factors):.1f}, long-run variance of the residuals)"
        )
    else:
        covs_u = covs
        choices["uncertainty"] = "white sensor noise"
    return _result(robot, template, segs, out, covs, covs_u, per_sample, t, starts, q, stretch,
                   series_options, biases)  # fmt: skip


class _Builder:
    """The segment smoothers at variance factors ``var`` of the given sd's (rows, then the
    biased sensors): ``(template, segments, biased sensors with their sd)``."""

    def __init__(self, robot: Robot, given: DKProblem, data: dict, rows: list,
                 stretch: CableStretch, bounds: list, t: Any, order: int,
                 biased: list) -> None:  # fmt: skip
        self.robot, self.given, self.data, self.rows = robot, given, data, rows
        self.stretch, self.bounds, self.t = stretch, bounds, t
        self.order, self.biased = order, biased

    def __call__(self, var: Any) -> tuple:
        robot, rows, t, n = self.robot, self.rows, self.t, self.given.n_measurements
        template = _scaled(robot, self.given, var, self.data, rows)
        sd_b = [(j, y, sd * math.sqrt(v)) for (j, y, sd), v in zip(self.biased, var[n:])]
        segs = [SegmentSmoother(BatchProblem(robot, template,
                                             _select(self.stretch.data(a, b), rows)),
                                t[a:b], self.order, [(j, y[a:b], sd) for j, y, sd in sd_b])
                for a, b in self.bounds]  # fmt: skip
        return template, segs, sd_b


def _inflated_covariances(segs: list, states: list, covs: list, q: Any) -> list:
    """Smoothed covariances (selected inverse) of the Gauss-Newton Hessian at the final states
    with the inflated sensor variances of ``segs`` (None where a segment failed)."""
    out: list[Any] = []
    for seg, S, cov in zip(segs, states, covs):
        if cov is None:
            out.append(None)
            continue
        A, B, _, _ = seg.normal_equations(S, *seg.process(q))
        out.append(blocktri.selected_inverse(blocktri.factor(A, B)))
    return out


def _scaled(robot: Robot, given: DKProblem, var: Any, data: dict, rows: list) -> DKProblem:
    """The measurement template with the given sd's scaled by ``sqrt(var)`` per row."""
    if np.all(var[: given.n_measurements] == 1.0):
        return given
    weights = {b.name: b.std * np.sqrt(var[b.rows]) for b in given.blocks}
    return DKProblem(robot, **{k: data[k][0] for k in rows}, weights=weights,
                     roll_pitch_mode="weighted")  # fmt: skip


def _em_r(segs: list, states: list, covs: list, var: Any) -> Any:
    """The EM update of the variance factors (rows, then biased sensors) from every converged
    segment."""
    num, den = np.zeros(len(var)), 0
    for seg, S, cov in zip(segs, states, covs):
        if cov is not None:
            rows, extra, k = seg.measurement_statistics(S, cov[0])
            num, den = num + np.r_[rows, extra], den + k
    return variance_update(num, den, var)


def _select(data: dict, names: list) -> dict:
    return {k: data[k] for k in names}


def _em_q(segs: list, states: list, covs: list, q: Any) -> Any:
    """The EM update of the process intensities from every converged segment."""
    num, den = np.zeros(len(q)), 0
    for seg, S, cov in zip(segs, states, covs):
        if cov is not None and len(S) > 1:
            s_num, s_den = seg.process_statistics(S, *cov)
            num, den = num + s_num, den + s_den
    if not den:
        return q
    return np.maximum(num / den, 1e-14)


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


def _process_q(process_std: Any, q0: Any) -> tuple:
    """``(q, free)``: the process intensities (6 + biases,) from ``process_std`` (None: all
    estimated from ``q0``; 6 numbers: the biases' estimated; all of them, or one) and which
    are estimated by EM."""
    size, n_biased = len(q0), len(q0) - 6
    if process_std is None:
        return q0, np.ones(size, bool)
    try:
        sd = np.asarray(process_std, dtype=float)
        if sd.size == 6 and n_biased:
            sd = np.r_[sd, np.sqrt(q0[6:])]
        sd = np.broadcast_to(sd, (size,))
    except ValueError as exc:
        raise ConfigurationError(f"process_std: expected 6 or {size} numbers") from exc
    if not np.all(np.isfinite(sd)) or np.any(sd <= 0):
        raise ConfigurationError(
            f"process_std: {size} numbers > 0 [m/s^1.5 x3, rad/s^1.5 x3"
            + (f", {n_biased} biases rad/s^0.5]" if n_biased else "]")
        )
    free = np.zeros(size, bool)
    free[6:] = np.asarray(process_std, dtype=float).size == 6
    return sd**2, free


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


def _initial_states(Z: Any, t: Any, order: int, offsets: list, angles: list) -> Any:
    """States ``[zeta, rates (finite differences), biases (mean offsets of the biased
    sensors' measurements ``offsets`` of the RPY ``angles``)]``."""
    S = np.zeros((len(Z), 6 * (order + 1) + len(offsets)))
    S[:, :6] = Z
    for j in range(order):
        if len(Z) > 1:
            S[:, 6 * (j + 1) : 6 * (j + 2)] = np.gradient(S[:, 6 * j : 6 * (j + 1)], t, axis=0)
    for i, (y, j) in enumerate(zip(offsets, angles)):
        S[:, 6 * (order + 1) + i] = np.angle(np.mean(np.exp(1j * wrap_angle(y - Z[:, j]))))
    return S


def _result(robot: Robot, template: DKProblem, segs: list, out: list, covs: list,
            covs_u: list, per_sample: Any, t: Any, starts: list, q: Any, stretch: CableStretch,
            options: dict, biases: dict) -> DKSmoothResult:  # fmt: skip
    S = np.concatenate([o[0] for o in out])
    Z = S[:, :6].copy()
    Z[:, 3:] = wrap_angle(Z[:, 3:])
    std = np.concatenate(
        [
            np.full((len(o[0]), 6), np.nan)
            if c is None
            else np.sqrt(np.einsum("kii->ki", c[0][:, :6, :6]))
            for o, c in zip(out, covs_u)
        ]
    )
    rw = np.concatenate([seg.bp.evaluate(o[0][:, :6], _ALL, jacobian=False)[0]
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
        sensor_std=template.sensor_std, channels=tuple(template.channels), sensors=template.sensors,
        t=t, restarts=tuple(starts), iterations=tuple(o[2] for o in out),
        segment_status=tuple(o[4] for o in out), process_std=np.sqrt(q),
        compliance=None if stretch.c is None else stretch.c.copy(), compliance_std=stretch.std,
        failures=failures, per_sample=per_sample, **biases,
    )  # fmt: skip
