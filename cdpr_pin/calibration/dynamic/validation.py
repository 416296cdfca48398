"""Is the dynamic model adequate for the data? Chi-square, whiteness, swing frequencies.

* chi-square: ``chi2 / dof`` is about 1 when the residual weights are the sensor noise. The
  kinematic fit of the same channels is the reference the data can reach (it fits every
  sample's pose freely, so only sensor noise remains): its ``chi2 / dof_kin`` (``dof_kin =
  N (c - f) - globals``, c channels and f free pose coordinates per sample) measures the
  actual noise level, and the ratio ``F`` of the two is about 1 for an adequate dynamic
  model (a variance-ratio test, robust to misstated noise levels);
* whiteness: Ljung-Box statistic of the residuals of every swing and channel over lags
  1..10; unmodelled dynamics leave slowly varying (coloured) residuals;
* swing frequencies and decay per segment (:func:`segment_modes`): damped-sinusoid fits of
  the measured and of the predicted signals.

The fit is **inadequate** when its rms residual (in units of the assumed noise sd) exceeds
:data:`RMS_FLOOR` and either ``F > 1 + F_SIGMAS sqrt(2 / dof + 2 / dof_kin)`` (without a
kinematic reference ``chi2 / dof`` against ``1 + F_SIGMAS sqrt(2 / dof)``) or the median
Ljung-Box p-value is below :data:`WHITENESS_P`; model errors far below the sensor noise (e.g.
on noise-free logs) never fail the check.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy import stats
from scipy.optimize import least_squares

from cdpr_pin.exceptions import CdprError
from cdpr_pin.kinematics.spatial import wrap_angle
from cdpr_pin.simulation import dominant_frequencies

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from cdpr_pin.calibration.dynamic.problem import SwingData
    from cdpr_pin.calibration.dynamic.residuals import DynamicModel, Linearization
    from cdpr_pin.calibration.dynamic.start import Start

F_SIGMAS = 5.0
RMS_FLOOR = 0.5  # [noise sd] residuals below half the assumed noise never fail the check
WHITENESS_P = 1e-3
LAGS = 10


@dataclass(frozen=True)
class Adequacy:
    """Model-adequacy diagnostics of a dynamic fit (module docstring)."""

    rms: float  # rms weighted residual [noise sd]
    chi2_per_dof: float
    dof: int
    kinematic_chi2_per_dof: float | None  # the reference, None without a kinematic fit
    F: float  # chi2/dof over the reference (or chi2/dof itself without one)
    F_limit: float
    ljung_box_median_p: float
    adequate: bool
    reason: str  # "ok" or why not

    def to_dict(self) -> dict:
        return asdict(self)


def ljung_box(x: ArrayLike, lags: int = LAGS) -> tuple[float, float]:
    """Ljung-Box statistic Q and its p-value (chi-square, ``lags`` dof) of a series (T,)."""
    x = np.asarray(x, dtype=float) - np.mean(x)
    T, denom = len(x), float((x * x).sum())
    if T <= lags + 1 or denom == 0:
        return 0.0, 1.0
    rho = np.array([(x[k:] * x[:-k]).sum() / denom for k in range(1, lags + 1)])
    Q = T * (T + 2) * np.sum(rho**2 / (T - np.arange(1, lags + 1)))
    return float(Q), float(stats.chi2.sf(Q, lags))


def kinematic_chi2(model: DynamicModel, start: Start) -> tuple[float, int] | None:
    """(chi2 / dof_kin, dof_kin) of the kinematic fit ``start`` on the dynamic fit's
    channels, or None (no kinematic fit, or an accelerometer-type inclinometer, which the
    kinematic model cannot predict)."""
    d, opt, robot, noise = model.data, model.options, model.robot, model.noise
    if start.result is None or opt.inclinometer == "accelerometer":
        return None
    parts = []
    for k, rows in enumerate(d.rows):
        poses, ch = start.poses[rows], []
        if opt.swivel != "none":
            ds = robot.inverse_kinematics_batch(poses).swivel - d.swivel[k, : len(rows)]
            if opt.swivel == "incremental":
                ds = ds - start.sigma0
            ch.append(wrap_angle(ds) / noise.swivel_sd)
        if opt.inclinometer == "ideal":
            ch.append((poses[:, 3:5] - d.roll_pitch[k, : len(rows)]) / noise.inclinometer_sd)
        parts.append(np.concatenate(ch, axis=1))
    r = np.concatenate(parts)
    dof = r.shape[0] * (r.shape[1] - model.layout.n_free) - model.layout.n_globals
    return (float((r**2).sum() / dof), int(dof)) if dof > 0 else None


def adequacy(model: DynamicModel, lin: Linearization, start: Start) -> Adequacy:
    """Chi-square, whiteness and the verdict of the fit ``lin`` (module docstring)."""
    d, c = model.data, len(model.channels)
    r = lin.r.reshape(d.n_swings, -1, c)
    valid = r[d.mask(r.shape[1])]
    rms = float(np.sqrt(np.mean(valid**2)))
    dof = max(valid.size - model.layout.n_unknowns, 1)
    chi2_dof = float((valid**2).sum()) / dof
    pvals = [
        ljung_box(r[k, : min(d.n_samples[k], r.shape[1]), j])[1]
        for k in range(d.n_swings)
        for j in range(c)
    ]
    median_p = float(np.median(pvals))
    kin = kinematic_chi2(model, start)
    if kin is None:
        F, limit = chi2_dof, 1.0 + F_SIGMAS * np.sqrt(2.0 / dof)
    else:
        F, limit = chi2_dof / kin[0], 1.0 + F_SIGMAS * np.sqrt(2.0 / dof + 2.0 / kin[1])
    reasons = []
    if not np.isfinite(rms):
        reasons.append("non-finite residuals (the simulated motion left the valid region)")
    if F > limit and rms > RMS_FLOOR:
        ref = "kinematic fit" if kin is not None else "assumed noise"
        reasons.append(f"chi2/dof {chi2_dof:.3g} is {F:.3g} x that of the {ref} (> {limit:.3g})")
    if median_p < WHITENESS_P and rms > RMS_FLOOR:
        reasons.append(f"residuals not white (median Ljung-Box p = {median_p:.2g})")
    return Adequacy(
        rms=rms,
        chi2_per_dof=chi2_dof,
        dof=int(dof),
        kinematic_chi2_per_dof=None if kin is None else kin[0],
        F=float(F),
        F_limit=float(limit),
        ljung_box_median_p=median_p,
        adequate=not reasons,
        reason="; ".join(reasons) if reasons else "ok",
    )


def _damped(params: np.ndarray, t: np.ndarray, y: np.ndarray, count: int) -> np.ndarray:
    f, a = params[:count], params[count:]
    basis = [np.ones_like(t)]
    for fk, ak in zip(f, a):
        env = np.exp(-ak * t)
        basis += [env * np.cos(2 * np.pi * fk * t), env * np.sin(2 * np.pi * fk * t)]
    B = np.array(basis).T
    coef, *_ = np.linalg.lstsq(B, y, rcond=None)
    return (B @ coef - y).ravel()


def swing_modes(
    t: np.ndarray,
    signals: np.ndarray,
    count: int = 2,
    guess: np.ndarray | None = None,
    width: float | None = None,
) -> np.ndarray:
    """Frequencies [Hz] and decay rates [1/s] (count, 2) of ``count`` damped sinusoids shared
    by the channels of ``signals`` (T, c) (variable projection; start: ``guess`` or
    :func:`~cdpr_pin.simulation.dominant_frequencies`; with ``width`` [Hz] the frequencies
    stay within ``guess +- width``)."""
    t = np.asarray(t, dtype=float) - t[0]
    y = np.asarray(signals, dtype=float).reshape(len(t), -1)
    f0 = dominant_frequencies(t, y, count) if guess is None else np.asarray(guess, dtype=float)
    bounds = (-np.inf, np.inf)
    if width is not None:
        inf = np.full(count, np.inf)
        bounds = (np.concatenate([f0 - width, -inf]), np.concatenate([f0 + width, inf]))
    fit = least_squares(
        _damped,
        np.concatenate([f0, np.full(count, 0.05)]),
        args=(t, y, count),
        x_scale=np.concatenate([np.full(count, 0.01), np.full(count, 0.05)]),
        bounds=bounds,
    )
    order = np.argsort(fit.x[:count])
    return np.column_stack([fit.x[:count][order], fit.x[count:][order]])


@dataclass(frozen=True)
class SegmentModes:
    """Per swing (segment) the frequencies [Hz] and decay rates [1/s] of the swing modes,
    fitted to the predicted and to the measured signals of ``channel``: arrays (K, count, 2)
    (column 0 frequency, column 1 decay rate; NaN where a fit failed). ``resolution`` (K,)
    [Hz] is half the Fourier resolution ``1 / T`` of each record: the measured fit starts
    from the predicted frequencies and stays within it, and modes closer than it to another
    mode cannot be told apart by a record that short (``resolved`` False)."""

    channel: str
    measured: np.ndarray
    predicted: np.ndarray
    resolution: np.ndarray

    @property
    def frequency_error(self) -> np.ndarray:
        """Predicted minus measured frequencies (K, count) [Hz]."""
        return self.predicted[..., 0] - self.measured[..., 0]

    @property
    def resolved(self) -> np.ndarray:
        """(K, count) True where a predicted mode is farther than ``resolution`` from the
        swing's other modes."""
        f = self.predicted[..., 0]
        gap = np.abs(f[:, :, None] - f[:, None, :]) + np.diag(np.full(f.shape[1], np.inf))
        return gap.min(axis=2) > self.resolution[:, None]


def segment_modes(data: SwingData, predicted: dict, count: int = 2) -> SegmentModes:
    """:class:`SegmentModes` of the inclinometer channels (or the swivel angles without
    inclinometer) from the swings ``data`` and the predicted signals {group: (K, S, c)}."""
    channel = "tilt" if "tilt" in predicted else "swivel"
    measured = data.roll_pitch if channel == "tilt" else data.swivel
    shape = (data.n_swings, count, 2)
    out_m, out_p = np.full(shape, np.nan), np.full(shape, np.nan)
    resolution = 0.5 / ((data.n_samples - 1) * data.dt)
    for k in range(data.n_swings):
        n = int(data.n_samples[k])
        t = np.arange(n) * data.dt
        try:
            out_p[k] = swing_modes(t, predicted[channel][k, :n], count)
            out_m[k] = swing_modes(t, measured[k, :n], count, out_p[k, :, 0], resolution[k])
        except (CdprError, ValueError, np.linalg.LinAlgError):
            continue  # too short or too flat a swing: NaN
    name = "inclinometer" if channel == "tilt" else "swivel"
    return SegmentModes(name, out_m, out_p, resolution)
