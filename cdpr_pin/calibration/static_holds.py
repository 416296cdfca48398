"""Static holds in a calibration log: detection and what the calibration does with them.

A static-hold experiment (issue 16; the Bologna IRMA4U self-calibration) drives the
platform through a few equilibrium poses (8, 27) and samples each a few times (10 Hz,
one sample allowed) with the platform at rest. Each hold is a segment of the log; nothing
moves within it but the slow drift of tension-controlled winches (a few mm, in the
per-row ``l_i``) and the noise. With load cells the equilibrium of every sample
(:func:`cdpr_pin.statics.wrench.residual`, the statics model) adds six rows that tie the
free coordinates to the measured tensions; the pose of every sample stays unknown.

:func:`detect` says whether every segment is at rest: the spread of the swivel angles
within a segment below :data:`SWIVEL_SPREAD` and of roll/pitch below :data:`TILT_SPREAD`
(noise of real encoders and an AHRS over 30 samples stays well below; a hand swing of the
thesis moves by tens of degrees), and the readings within a segment not smooth in time
(:func:`smoothness`: a short or small swing is smooth, noise about a rest pose is white).
``CalibrationOptions(statics=None)`` (the default) switches the equilibrium block on
exactly when the log is a static-hold log with load cells; the jackknife then resamples
whole holds (the segments), so errors that are constant within a hold (AHRS drift,
geometry errors at that pose) count once per hold. The load-cell offsets are estimated
with the equilibrium rows (``tension_offsets``); :func:`check_tension_offsets` says when
one is too large to be a bias.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from cdpr_pin.calibration.consistency import Consistency
    from cdpr_pin.experiments.logs import MeasurementLog

SWIVEL_SPREAD = math.radians(3.0)  # [rad] peak-to-peak within a hold
TILT_SPREAD = math.radians(5.0)  # [rad] peak-to-peak roll/pitch within a hold
MIN_HOLDS = 2
MIN_ROWS = 6  # rows of a segment that enter the smoothness test
MIN_PAIRS = 20  # pooled sample pairs the smoothness test needs
MAX_SMOOTHNESS = 0.5  # pooled lag-1 autocorrelation above it: motion, not noise
TENSION_OFFSET_MAX = 40.0  # [N] an estimated load-cell offset beyond it: a faulty cell


@dataclass(frozen=True)
class HoldReport:
    """Static holds of a log: whether every segment is at rest, and their sizes."""

    static: bool
    holds: int
    samples: tuple[int, ...]  # samples per segment
    swivel_spread: float  # [rad] largest peak-to-peak swivel angle within a segment
    tilt_spread: float  # [rad] largest peak-to-peak roll/pitch within a segment (nan: none)
    load_cells: bool

    @property
    def equilibrium(self) -> bool:
        """The equilibrium block applies: static holds with load cells."""
        return self.static and self.load_cells

    def describe(self) -> str:
        kind = "static holds" if self.static else "not static holds (motion within a segment)"
        return (f"{self.holds} segments, {min(self.samples)}-{max(self.samples)} samples each: "
                f"{kind}; swivel spread {math.degrees(self.swivel_spread):.2f} deg, tilt "
                f"spread {math.degrees(self.tilt_spread):.2f} deg")  # fmt: skip


def _spread(values: np.ndarray, segments: tuple[np.ndarray, ...]) -> float:
    out = 0.0
    for rows in segments:
        part = values[rows]
        if len(part) > 1:
            out = max(out, float(np.nanmax(np.ptp(part, axis=0))))
    return out


def smoothness(t: np.ndarray, values: np.ndarray, segments: tuple[np.ndarray, ...]) -> float:
    """Pooled lag-1 autocorrelation of ``values`` (N, k) within segments of at least
    :data:`MIN_ROWS` rows, each channel detrended linearly in time: ~0 for sensor noise
    about a rest pose (or a slow drift), near 1 for a swing sampled faster than it moves;
    nan without enough rows."""
    num = den = 0.0
    pairs = 0
    for rows in segments:
        if len(rows) < MIN_ROWS:
            continue
        tt = t[rows] - t[rows].mean()
        basis = np.stack([np.ones_like(tt), tt], axis=1)
        v = values[rows]
        r = v - basis @ np.linalg.lstsq(basis, v, rcond=None)[0]
        num += float(np.sum(r[1:] * r[:-1]))
        den += float(np.sum(r * r))
        pairs += (len(rows) - 1) * v.shape[1]
    return num / den if pairs >= MIN_PAIRS and den > 0 else math.nan


def detect(log: MeasurementLog) -> HoldReport:
    """The :class:`HoldReport` of ``log`` (module docstring)."""
    segments = log.segments
    sw = np.asarray(log.swivel if log.swivel is not None else log.swivel_increments, float)
    swivel = _spread(sw, segments)
    tilt = math.nan if log.roll_pitch is None else _spread(np.asarray(log.roll_pitch), segments)
    still = swivel <= SWIVEL_SPREAD and (math.isnan(tilt) or tilt <= TILT_SPREAD)
    channels = sw if log.roll_pitch is None else np.hstack([sw, log.roll_pitch])
    smooth = smoothness(np.asarray(log.t, dtype=float), channels, segments)
    still = still and not (smooth > MAX_SMOOTHNESS)  # a small swing is smooth, noise is not
    tau = log.tensions
    return HoldReport(
        static=bool(still and len(segments) >= MIN_HOLDS), holds=len(segments),
        samples=tuple(len(r) for r in segments), swivel_spread=swivel, tilt_spread=tilt,
        load_cells=tau is not None and bool(np.isfinite(tau).all(axis=1).any()),
    )  # fmt: skip


def use_equilibrium(log: MeasurementLog, requested: bool | None) -> bool:
    """Whether the calibration adds the equilibrium rows: ``requested`` if given, else
    static holds with load cells (:func:`detect`)."""
    return bool(requested) if requested is not None else detect(log).equilibrium


def check_tension_offsets(cons: Consistency, offsets: np.ndarray | None,
                          std: np.ndarray | None = None) -> Consistency:  # fmt: skip
    """``cons`` made inconsistent, with a reason per cable, when an estimated load-cell
    offset (``tension_offsets`` [N]) exceeds :data:`TENSION_OFFSET_MAX`: the real IRMA4U
    cells are off by 4-22 N (docs/static_holds.md); far more is a faulty cell (a wrong
    scale shows up as an offset of scale x mean tension, a wrong unit or wiring), not a
    bias the calibration should absorb silently."""
    if offsets is None:
        return cons
    big = np.flatnonzero(np.abs(offsets) > TENSION_OFFSET_MAX)
    if not len(big):
        return cons
    sd = np.full(len(offsets), np.nan) if std is None else std
    reasons = tuple(
        f"tau_{i + 1} offset {offsets[i]:+.1f} N (sd {sd[i]:.1f} N) estimated, beyond "
        f"{TENSION_OFFSET_MAX:g} N: a faulty load cell (units, wiring) or a scale error "
        f"(CalibrationOptions(tension_scales=True) estimates one per cell)?"
        for i in big
    )
    return replace(cons, consistent=False, reasons=reasons + tuple(cons.reasons))
