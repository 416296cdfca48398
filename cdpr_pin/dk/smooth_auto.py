"""The automatic choices of the smoother (:mod:`cdpr_pin.dk.smoother`, issue 16): which
nuisance states are observable in a log, the noise of its drifting sensors and the
correlation of its errors.

- Inclinometer tilt bias (``tilt_bias="auto"``): on when roll/pitch and swivel angles are
  measured (the swivel angles with the lengths fix the platform's attitude, so a drifting
  roll/pitch offset is observable) and a segment has at least :data:`MIN_BIAS_SAMPLES`.
  The drift must also be seen: the smoother runs with the bias, and when its rms drift about
  the segment means is below :data:`TILT_DRIFT` times the inclinometer's white-noise sd (roll
  and pitch) it runs again without. A bias constant over a segment is not evidence of a
  drifting inclinometer: it cannot be told from a geometry (length offset) error, which it
  would then carry into the attitude.
- Cable compliance (``compliance="auto"``): estimated when lengths and load-cell tensions are
  given, the log has at least :data:`MIN_STRETCH_SAMPLES` and every tension varies (sd at
  least :data:`MIN_TENSION_SD`).
- Uncertainty (``uncertainty="correlated"``): real sensor errors are correlated in time
  (model error, stretch, drift), which the white-noise model of the smoother averages away;
  the variance of every channel is inflated by its long-run variance factor
  ``F = 1 + 2 sum_k w_k gamma_k / gamma_0`` (Bartlett weights ``w_k = 1 - k / (L + 1)``,
  Newey-West bandwidth ``L = ceil(4 (N / 100)^(2/9))``, ``gamma_k`` the lag-k autocovariance of
  the smoothed weighted residuals about zero, within segments) and the covariance is that of
  the Gauss-Newton Hessian with the inflated variances.
- Sensor noise: ``noise="auto"`` (default) estimates the white-noise sd of the angle sensors
  with a drifting bias (tilt bias, heading: a local-level model, white noise and drift are
  separable) by expectation-maximization (``sd^2 <- mean_k E[r_k^2]`` under the smoothed
  posterior), not below the given ``tilt_std`` / ``heading_std`` (the sensor's resolution),
  and keeps the given sd's of the lengths and swivel angles: re-estimated the same way their
  correlated errors are absorbed by the poses and the sd's shrink (FreeMotion02: 0.05 mm,
  2.7 mm median error).

Each choice is returned with its reason (``DKSmoothResult.choices``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cdpr_pin.exceptions import ConfigurationError

__all__ = [
    "MIN_BIAS_SAMPLES",
    "MIN_STRETCH_SAMPLES",
    "MIN_TENSION_SD",
    "NOISE_MODES",
    "TILT_DRIFT",
    "UNCERTAINTY",
    "long_run_factors",
    "resolve_compliance",
    "resolve_noise",
    "resolve_tilt_bias",
    "tilt_drift",
    "variance_update",
]

#: Fewest samples of the longest segment for a random-walk tilt bias (shorter: white noise
#: and drift cannot be told apart).
MIN_BIAS_SAMPLES = 50
#: Fewest samples of a log for the compliance estimate, and the smallest sd of every
#: cable's tension over the log [N] (a constant tension is a length offset, not a stretch).
MIN_STRETCH_SAMPLES = 50
MIN_TENSION_SD = 1.0
#: Smallest rms drift of the smoothed tilt bias about its segment means, in units of the
#: inclinometer's white-noise sd, for which the bias is kept (FreeMotion02: 3-5; simulated
#: logs without drift: below 0.3; a 0.6 deg drift over 4 s: 1).
TILT_DRIFT = 0.5
NOISE_MODES = ("auto", "fixed")
UNCERTAINTY = ("correlated", "white")
#: Variance components: the estimated sd stays within this factor of the given one.
NOISE_RANGE = 1e-2


def resolve_tilt_bias(tilt_bias: Any, data: dict, longest_segment: int) -> tuple[bool, str]:
    """``(use, reason)`` for ``tilt_bias`` True/"on", False/"off" or "auto" (module doc)."""
    if tilt_bias in (True, "on"):
        if "roll_pitch" not in data:
            raise ConfigurationError("tilt_bias needs roll_pitch")
        return True, "on (requested)"
    if tilt_bias in (False, "off", None):
        return False, "off (requested)"
    if tilt_bias != "auto":
        raise ConfigurationError(f"tilt_bias: 'auto', 'on' or 'off', got {tilt_bias!r}")
    if "roll_pitch" not in data:
        return False, "off (auto: no roll/pitch)"
    if "swivel" not in data:
        return False, "off (auto: no swivel angles, the tilt bias is not observable)"
    if longest_segment < MIN_BIAS_SAMPLES:
        return False, (f"off (auto: segments shorter than {MIN_BIAS_SAMPLES} samples, drift "
                       "and noise not separable)")  # fmt: skip
    return True, "on (auto: swivel angles observe roll/pitch)"


def tilt_drift(bias: Any, bounds: list, white_std: Any) -> float:
    """The larger over roll and pitch of the rms drift of the smoothed tilt biases ``bias``
    (N, 2) about their segment means, in units of the white-noise sd ``white_std`` (2,) of
    the inclinometer."""
    drift = np.concatenate([bias[a:b] - bias[a:b].mean(axis=0) for a, b in bounds])
    return float(np.max(np.sqrt(np.mean(drift**2, axis=0)) / np.asarray(white_std)))


def resolve_compliance(
    compliance: Any, tensions: Any, data: dict, n_samples: int
) -> tuple[Any, Any, str]:
    """``(compliance, tensions, reason)`` as :class:`~cdpr_pin.dk.smooth_segment.CableStretch`
    takes them: ``compliance`` "auto" (module doc), "off" (or None: tensions ignored),
    "estimate" or numbers [m/N]."""
    if isinstance(compliance, str) and compliance == "off":
        return None, None, "off (requested)"
    if compliance is None and tensions is not None:
        return None, None, "off (requested)"
    if not (isinstance(compliance, str) and compliance == "auto"):
        if compliance is None:
            return None, None, "off (no tensions)"
        if isinstance(compliance, str) and compliance == "estimate":
            return compliance, tensions, "estimated (requested)"
        return compliance, tensions, "given"
    if tensions is None:
        return None, None, "off (auto: no tensions)"
    if "lengths" not in data:
        return None, None, "off (auto: no lengths)"
    tau = np.asarray(tensions, dtype=float)
    if tau.shape != data["lengths"].shape:
        raise ConfigurationError(f"tensions: expected finite {data['lengths'].shape} [N]")
    if not np.all(np.isfinite(tau)):
        return None, None, "off (auto: incomplete tensions)"
    if n_samples < MIN_STRETCH_SAMPLES:
        return None, None, f"off (auto: fewer than {MIN_STRETCH_SAMPLES} samples)"
    if np.min(np.std(tau, axis=0)) < MIN_TENSION_SD:
        return None, None, (f"off (auto: a tension varies by less than {MIN_TENSION_SD:g} N "
                            "sd, the stretch is not observable)")  # fmt: skip
    return "estimate", tau, "estimated (auto: lengths and tensions)"


def resolve_noise(noise: str) -> tuple[bool, str]:
    """``(estimate, reason)`` for ``noise`` (:data:`NOISE_MODES`): "auto" the white-noise sd of
    the biased angle sensors estimated, "fixed" the given sd's."""
    if noise not in NOISE_MODES:
        raise ConfigurationError(f"noise: one of {NOISE_MODES}, got {noise!r}")
    if noise == "fixed":
        return False, "fixed (the given sd's)"
    return True, "the given sd's; white noise of the drifting angle sensors estimated"


def variance_update(num: Any, den: int, current: Any) -> Any:
    """New variance factors (relative to the given sd's) from the EM sums ``num`` (m,) of
    ``E[r_w^2]`` over ``den`` samples weighted at the ``current`` factors; the sd kept within
    :data:`NOISE_RANGE` of the given sd's."""
    if not den:
        return current
    return np.clip(current * np.asarray(num) / den, NOISE_RANGE**2, 1.0 / NOISE_RANGE**2)


def long_run_factors(residuals: list) -> Any:
    """Long-run variance factors (c,) (module doc, >= 1) of the weighted residuals
    ``residuals`` (one (K, c) array per segment)."""
    n = sum(len(r) for r in residuals)
    lags = math.ceil(4.0 * (n / 100.0) ** (2.0 / 9.0))
    c = residuals[0].shape[1]
    gamma, count = np.zeros((lags + 1, c)), np.zeros(lags + 1)
    for r in residuals:
        r = np.where(np.isfinite(r), r, 0.0)
        for k in range(min(lags + 1, len(r))):
            gamma[k] += np.einsum("ki,ki->i", r[: len(r) - k], r[k:])
            count[k] += len(r) - k
    ok = count > 0
    g = gamma[ok] / count[ok, None]
    w = 1.0 - np.arange(len(g)) / (lags + 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = (g[0] + 2.0 * np.einsum("k,ki->i", w[1:], g[1:])) / g[0]
    return np.where(np.isfinite(f), np.maximum(f, 1.0), 1.0)
