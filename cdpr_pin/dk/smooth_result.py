"""Result of the fixed-interval smoother (:func:`cdpr_pin.dk.smoother.direct_kinematics_smooth`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from cdpr_pin.dk.result import DKError, DKSeriesResult, SeriesResiduals

__all__ = ["DKSmoothResult"]


@dataclass(frozen=True)
class DKSmoothResult(SeriesResiduals):
    """Smoothed poses of a series, one row per sample (N).

    ``std`` (N, 6): RPY standard deviations from the smoothed covariance (the inverse of the
    Gauss-Newton Hessian of the whole segment, with the sensor variances inflated for
    correlated errors unless ``uncertainty="white"``); ``velocity_rpy`` (N, 6) the smoothed rates;
    ``restarts`` the first sample of every segment, ``iterations`` and ``segment_status`` per
    segment; ``process_std`` (6,) ``sqrt(q)`` of the constant-velocity model [m/s^1.5,
    rad/s^1.5] (given or estimated); ``compliance`` (n,) [m/N] the stretch model used (None:
    none), with ``compliance_std`` when estimated (white-noise model: optimistic on real
    data); ``heading_bias`` the smoothed bias of a heading input; ``per_sample`` the
    warm-started series the smoother started from; ``failures`` {sample: reason} for every
    sample that is not ok. ``sensor_std`` (m,) the sd's of the measurement rows and
    ``bias_sensor_std`` those of the biased angle sensors (roll, pitch, heading), estimated
    unless ``noise="fixed"``; ``choices`` what the smoother used and why (``tilt_bias``,
    ``compliance``, ``noise``, ``uncertainty``: "on (auto: ...)", "off (auto: no tensions)",
    ...); ``variance_inflation`` the factors of the sensor variances behind ``std`` (rows,
    then biased sensors; ``uncertainty="correlated"``, None with "white").
    """

    zeta: np.ndarray  # (N, 6) robot parametrization
    zeta_rpy: np.ndarray  # (N, 6)
    velocity_rpy: np.ndarray  # (N, 6) [m/s, rad/s]
    std: np.ndarray  # (N, 6) [m, rad]
    ok: np.ndarray  # (N,) bool
    converged: np.ndarray  # (N,) bool (the sample's segment converged)
    consistent: np.ndarray  # (N,) bool (chi-square test of the smoothed residual)
    weighted_residual: np.ndarray  # (N, m)
    sensor_std: np.ndarray  # (m,)
    channels: tuple[str, ...]
    sensors: tuple[str, ...]
    t: np.ndarray
    restarts: tuple[int, ...]
    iterations: tuple[int, ...]
    segment_status: tuple[str, ...]
    process_std: np.ndarray
    compliance: np.ndarray | None
    failures: Mapping[int, str]
    per_sample: DKSeriesResult
    compliance_std: np.ndarray | None = None  # (n,) [m/N] sd of an estimated compliance
    heading_bias: np.ndarray | None = None  # (N,) [rad] the smoothed bias of a heading input
    tilt_bias: np.ndarray | None = None  # (N, 2) [rad] the smoothed roll/pitch biases
    choices: Mapping[str, str] = field(default_factory=dict)  # tilt_bias, compliance, noise
    bias_sensor_std: np.ndarray | None = None  # white-noise sd of the biased angle sensors
    variance_inflation: np.ndarray | None = None  # (m + biased,) long-run variance factors

    def raise_if_failed(self, where: str = "smoother") -> None:
        """:class:`~cdpr_pin.dk.result.DKError` naming the first failed sample, unless all ok."""
        if self.n_failed:
            k = min(self.failures)
            raise DKError(
                f"{where}: {self.n_failed} samples not ok; sample {k}: {self.failures[k]}",
                diagnostics=self,
            )
