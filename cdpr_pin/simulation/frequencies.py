"""Dominant frequencies of sampled oscillations: FFT peaks refined by a sinusoid fit."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from cdpr_pin.exceptions import ConfigurationError, ConvergenceError


def _fft_peaks(
    t: NDArray[np.float64], signals: NDArray[np.float64], count: int, pad: int = 16
) -> np.ndarray:
    dt = t[1] - t[0]
    x = signals - signals.mean(axis=0)
    window = np.hanning(len(t))[:, None]
    n_fft = pad * len(t)
    power = (np.abs(np.fft.rfft(x * window, n=n_fft, axis=0)) ** 2).sum(axis=1)
    freqs = np.fft.rfftfreq(n_fft, dt)
    is_peak = (power[1:-1] > power[:-2]) & (power[1:-1] >= power[2:])
    idx = np.flatnonzero(is_peak) + 1
    order = idx[np.argsort(power[idx])[::-1]]
    return np.sort(freqs[order[:count]])


def _residual(params: Any, t: NDArray[np.float64], signals: NDArray[np.float64], count: int) -> Any:
    freqs = params[:count]
    phase = 2.0 * np.pi * t[:, None] * freqs[None, :]
    basis = np.concatenate([np.cos(phase), np.sin(phase), np.ones((len(t), 1))], axis=1)
    coef, *_ = np.linalg.lstsq(basis, signals, rcond=None)
    return (basis @ coef - signals).ravel()


def dominant_frequencies(t: ArrayLike, signals: ArrayLike, count: int) -> NDArray[np.float64]:
    """The ``count`` strongest frequencies [Hz] of ``signals`` (N,) or (N, k), ascending.

    Peaks of a zero-padded, Hann-windowed FFT (summed over channels) start a variable
    projection least-squares fit of ``count`` sinusoids plus an offset shared by all channels;
    the fit resolves frequencies far below the FFT bin ``1 / T``.
    """
    t = np.asarray(t, dtype=float)
    signals = np.asarray(signals, dtype=float).reshape(len(t), -1)
    if len(t) < 8 or np.any(np.abs(np.diff(t, 2)) > 1e-9 * (t[-1] - t[0])):
        raise ConfigurationError("need at least 8 uniformly spaced samples")
    guess = _fft_peaks(t, signals, count)
    if len(guess) < count:
        raise ConvergenceError(f"found {len(guess)} spectral peaks, asked for {count}")
    fit = least_squares(_residual, guess, args=(t, signals, count), x_scale=0.01)
    if not fit.success:
        raise ConvergenceError(f"sinusoid fit failed: {fit.message}", {"guess": guess})
    return np.sort(fit.x)
