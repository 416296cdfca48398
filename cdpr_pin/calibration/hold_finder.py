"""Static holds in a continuous log: cut a log into holds by stationarity (issue 16).

A lab may log a static-hold experiment as one continuous record: one segment id for
everything, the transit between the holds included, the AHRS at its own rate (its values
repeated between fresh samples), NaN where a sensor gave nothing, irregular time stamps.
:func:`find_holds` finds the holds in such a log:

1. the noise of every stationarity channel (per-row lengths ``l_i``, swivel angles,
   roll/pitch) from its smallest first differences (the :data:`NOISE_QUANTILE` of the
   fresh, non-zero steps: robust while at least that fraction of the steps is at rest);
   the threshold of a channel is :data:`NOISE_FACTOR` times the sd of a difference, at
   least :data:`FLOORS` (a hold may drift: tension-controlled winches, a few mm) and at
   most :data:`CEILINGS`;
2. a step where a channel jumps beyond its threshold (or the segment id changes) splits
   the log into pieces; within a piece a row is still when the spread of every channel over
   a moving window of :data:`WINDOW_S` (clipped to the piece) stays below its threshold; a
   run of still rows takes in the neighbouring rows of its piece within a threshold of its
   median (the edges the window cut off);
3. runs of still rows are holds when they have :data:`MIN_ROWS` rows or more, last
   :data:`MIN_HOLD_S` (rows x the median period) and their whole
   spread stays within the limits of :mod:`.static_holds` (swivel, roll/pitch) and
   :data:`LENGTH_SPREAD` (lengths); neighbouring holds of one pose (a drift step split
   them) are merged; the other rows are transit (the lengths move) or swing
   (only the swivel angles and roll/pitch move), and are dropped;
4. within the holds, rows whose AHRS readings repeat the previous row exactly (no fresh
   sample) are dropped, as the lab does.

:func:`resolve` is what the calibration does with ``CalibrationOptions(holds=...)``:
``"segments"``: the segments as given (:func:`.static_holds.detect`); ``"off"``: never
static holds; ``"find"``: cut into holds whenever two or more are found; ``"auto"``
(default): the segments when they are static holds, else cut when the log looks like a
hold experiment (two or more holds, per-row lengths, most lengths changing between
consecutive holds, and fewer swing rows than hold rows; a free swing with locked winches
or a log that is mostly swinging is calibrated as free motion, all rows kept).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.static_holds import SWIVEL_SPREAD, TILT_SPREAD, detect
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.kinematics.spatial import wrap_angle

if TYPE_CHECKING:
    from cdpr_pin.calibration.result import CalibrationResult
    from cdpr_pin.experiments.logs import MeasurementLog

HOLD_MODES = ("auto", "find", "segments", "off")
NOISE_QUANTILE = 0.1  # of the fresh |first differences|: at-rest steps dominate it
NOISE_FACTOR = 6.0  # threshold = NOISE_FACTOR x the sd of a difference (at least FLOORS)
FLOORS = {"lengths": 1e-3, "swivel": math.radians(0.5), "tilt": math.radians(1.0)}
#: thresholds never above: a winch drift of 2 mm per hold inflates the length "noise", a
#: transit still moves the lengths by more (and the swivels and the tilt by degrees)
CEILINGS = {"lengths": 3e-3, "swivel": math.radians(3.0), "tilt": math.radians(5.0)}
LENGTH_SPREAD = 10e-3  # [m] largest length drift within a hold
WINDOW_S = 0.5  # [s] moving window of the stillness test
MAX_WINDOW_ROWS = 201
MIN_ROWS = 3  # rows of a hold (before the stale AHRS rows are dropped)
#: [s] rows x median period of a hold: 3 samples at 10 Hz; not the turning point of a swing
MIN_HOLD_S = 0.25
MIN_HOLDS = 2
MERGE_GAP = 2  # rows between two holds of one pose that are merged
_HALF_NORMAL_QUANTILE = {0.1: 0.12566, 0.25: 0.31864, 0.5: 0.67449}


@dataclass(frozen=True)
class HoldCut:
    """What :func:`resolve` did with a log: the holds found and the rows kept.

    ``rows``: indices of the kept rows in the input log; ``label``: hold of each kept row;
    ``length_shift`` / ``swivel_shift``: (n,) first length reading of the input minus that
    of the cut log [m], and minus the increment at the first kept row [rad] (incremental
    swivels): added to l0 and sigma0, they refer to the first row of the input log again.
    """

    mode: str
    applied: bool
    reason: str
    rows_in: int
    holds: int = 0
    rows: np.ndarray = field(default_factory=lambda: np.zeros(0, int), repr=False)
    label: np.ndarray = field(default_factory=lambda: np.zeros(0, int), repr=False)
    transit_rows: int = 0
    swing_rows: int = 0
    stale_rows: int = 0
    short_rows: int = 0  # rows of still runs too short or spread too wide to be holds
    thresholds: dict = field(default_factory=dict)
    length_shift: np.ndarray | None = None
    swivel_shift: np.ndarray | None = None

    @property
    def rows_dropped(self) -> int:
        return self.rows_in - len(self.rows) if self.applied else 0

    def describe(self) -> str:
        """One line for reports."""
        if not self.applied:
            return f"holds ({self.mode}): {self.reason}"
        sizes = np.bincount(self.label) if len(self.label) else np.zeros(1, int)
        return (f"holds ({self.mode}): {self.reason}; {self.holds} holds of {sizes.min()}-"
                f"{sizes.max()} rows, {len(self.rows)} of {self.rows_in} rows kept "
                f"({self.transit_rows} transit, {self.swing_rows} swing, {self.short_rows} of "
                f"them in still runs too short or drifting; {self.stale_rows} without a "
                "fresh AHRS sample "
                "dropped)")  # fmt: skip

    def to_dict(self) -> dict:
        return {"mode": self.mode, "applied": self.applied, "reason": self.reason,
                "holds": self.holds, "rows_in": self.rows_in, "rows_kept": len(self.rows)
                if self.applied else self.rows_in, "rows_dropped": self.rows_dropped,
                "transit_rows": self.transit_rows, "swing_rows": self.swing_rows,
                "stale_rows": self.stale_rows, "short_rows": self.short_rows,
                "thresholds": dict(self.thresholds), "describe": self.describe()}  # fmt: skip


def _channels(log: MeasurementLog) -> dict[str, np.ndarray]:
    sw = log.swivel if log.swivel is not None else log.swivel_increments
    out = {"swivel": np.asarray(sw, dtype=float)}
    if log.lengths is not None:
        out["lengths"] = np.asarray(log.lengths, dtype=float)
    elif log.length_changes is not None:
        out["lengths"] = np.asarray(log.length_changes, dtype=float)
    if log.roll_pitch is not None:
        out["tilt"] = np.asarray(log.roll_pitch, dtype=float)
    return out


def noise_thresholds(channels: dict[str, np.ndarray]) -> dict[str, float]:
    """Threshold of every channel group (module docstring, step 1) [m or rad]."""
    q = _HALF_NORMAL_QUANTILE[NOISE_QUANTILE]
    out = {}
    for name, x in channels.items():
        d = np.abs(np.diff(x, axis=0))
        d = d[np.isfinite(d) & (d > 0)]
        sd_diff = float(np.quantile(d, NOISE_QUANTILE)) / q if len(d) >= 10 else 0.0
        out[name] = min(max(NOISE_FACTOR * sd_diff, FLOORS[name]), CEILINGS[name])
    return out


def _window_spread(x: np.ndarray, piece: np.ndarray, half: int) -> np.ndarray:
    """(N,) largest peak-to-peak over columns of ``x`` in rows r-half..r+half of r's piece
    (NaN ignored)."""
    N = len(x)
    hi = np.where(np.isfinite(x), x, -np.inf)
    lo = np.where(np.isfinite(x), x, np.inf)
    top, bottom = hi.copy(), lo.copy()
    for o in range(1, half + 1):
        for sign in (1, -1):
            src = np.arange(N) + sign * o
            ok = (src >= 0) & (src < N)
            ok[ok] &= piece[src[ok]] == piece[ok]
            idx = np.flatnonzero(ok)
            top[idx] = np.maximum(top[idx], hi[src[idx]])
            bottom[idx] = np.minimum(bottom[idx], lo[src[idx]])
    spread = np.where(np.isfinite(top - bottom), top - bottom, 0.0)
    return spread.max(axis=1)


def _runs(mask: np.ndarray, piece: np.ndarray) -> list[np.ndarray]:
    """Maximal runs of consecutive True rows of ``mask`` within one piece."""
    idx = np.flatnonzero(mask)
    if not len(idx):
        return []
    breaks = np.flatnonzero((np.diff(idx) > 1) | (np.diff(piece[idx]) != 0)) + 1
    return list(np.split(idx, breaks))


def _stale(log: MeasurementLog) -> np.ndarray:
    """(N,) rows whose roll and pitch repeat the previous row's exactly, the yaw too or
    missing (no fresh AHRS sample)."""
    stale = np.zeros(log.n_samples, dtype=bool)
    if log.roll_pitch is None or log.n_samples < 2:
        return stale
    rp = np.asarray(log.roll_pitch)
    stale[1:] = np.all(rp[1:] == rp[:-1], axis=1)
    if log.yaw is not None:
        yaw = np.asarray(log.yaw)
        stale[1:] &= (yaw[1:] == yaw[:-1]) | np.isnan(yaw[1:])
    return stale


@dataclass(frozen=True)
class _Stillness:
    holds: list[np.ndarray]
    still: np.ndarray  # (N,) rows in a still window
    length_motion: np.ndarray  # (N,) the lengths move about the row
    thresholds: dict[str, float]
    rejected: int  # rows of still runs that are not holds (too short, too wide)


def _stillness(log: MeasurementLog) -> _Stillness:
    chans = _channels(log)
    thr = noise_thresholds(chans)
    N = log.n_samples
    jump = np.zeros(max(N - 1, 0), dtype=bool)
    for k, x in chans.items():  # a NaN reading compares with nothing (the others do)
        jump |= (np.nan_to_num(np.abs(np.diff(x, axis=0))) > thr[k]).any(axis=1)
    jump |= np.diff(log.segment) != 0
    piece = np.concatenate([[0], np.cumsum(jump)]) if N else np.zeros(0, int)
    steps = np.diff(np.asarray(log.t, dtype=float))
    dt = float(np.median(steps)) if len(steps) else 1.0
    half = int(min(MAX_WINDOW_ROWS, max(3, round(WINDOW_S / max(dt, 1e-9)))) // 2)
    still = np.ones(N, dtype=bool)
    for k, x in chans.items():
        still &= _window_spread(x, piece, half) <= thr[k]
    one = np.zeros(N, dtype=int)  # the length motion ignores the pieces (jumps count)
    length_motion = np.zeros(N, dtype=bool)
    if "lengths" in chans:
        length_motion = _window_spread(chans["lengths"], one, max(half, 1)) > thr["lengths"]
    holds, rejected = [], 0
    for rows in _runs(still, piece):
        rows = _extend(rows, chans, thr, piece)
        if len(rows) < MIN_ROWS or len(rows) * dt < MIN_HOLD_S:
            rejected += len(rows) if len(rows) > 1 else 0  # one row: a piece of a transit
            continue
        ok = _within_spread(chans, rows)
        if ok:
            holds.append(rows)
        else:
            rejected += len(rows)
    return _Stillness(_merged(holds, chans, log.segment), still, length_motion, thr, rejected)


def _within_spread(chans: dict[str, np.ndarray], rows: np.ndarray) -> bool:
    """The spread of ``rows`` within :data:`.static_holds.SWIVEL_SPREAD`, ``TILT_SPREAD``
    and :data:`LENGTH_SPREAD` (NaN ignored)."""
    limits = {"swivel": SWIVEL_SPREAD, "tilt": TILT_SPREAD, "lengths": LENGTH_SPREAD}
    for k, x in chans.items():
        part = x[rows]
        finite = np.isfinite(part).any(axis=0)
        if finite.any():
            spread = np.nanmax(part[:, finite], axis=0) - np.nanmin(part[:, finite], axis=0)
            if spread.max() > limits[k]:
                return False
    return True


def _merged(holds: list[np.ndarray], chans: dict[str, np.ndarray],
            segment: np.ndarray) -> list[np.ndarray]:  # fmt: skip
    """Consecutive holds of a segment at most :data:`MERGE_GAP` rows apart merged when the
    rows from one to the other are within the spread of one hold (a drift step split the
    piece: no transit between them)."""
    out: list[np.ndarray] = []
    for rows in holds:
        prev = out[-1] if out else None
        if prev is not None:
            if (rows[0] - prev[-1] <= MERGE_GAP + 1
                    and segment[prev[0]] == segment[rows[-1]]):  # fmt: skip
                union = np.arange(prev[0], max(prev[-1], rows[-1]) + 1)
                if _within_spread(chans, union):
                    out[-1] = union
                    continue
            rows = rows[rows > prev[-1]]  # the edges taken back may overlap: one hold a row
            if len(rows) < MIN_ROWS:
                continue
        out.append(rows)
    return out


def _extend(
    rows: np.ndarray, chans: dict[str, np.ndarray], thr: dict[str, float], piece: np.ndarray
) -> np.ndarray:
    """``rows`` with the neighbouring rows of its piece whose readings are all within a
    threshold of the run's median (the edges the moving window cut off)."""
    with warnings.catch_warnings():  # a cable without a reading in the run: no centre
        warnings.simplefilter("ignore", RuntimeWarning)
        centre = {k: np.nanmedian(x[rows], axis=0) for k, x in chans.items()}

    def close(r: int) -> bool:
        if not (0 <= r < len(piece)) or piece[r] != piece[rows[0]]:
            return False
        return all(bool(np.all(np.nan_to_num(np.abs(x[r] - centre[k])) <= thr[k]))
                   for k, x in chans.items())  # fmt: skip

    lo, hi = int(rows[0]), int(rows[-1])
    while close(lo - 1):
        lo -= 1
    while close(hi + 1):
        hi += 1
    return np.arange(lo, hi + 1)


def find_holds(log: MeasurementLog, mode: str = "find") -> HoldCut:
    """The holds of ``log`` (module docstring, steps 1-4), whatever its segments; the
    :class:`HoldCut` is ``applied`` when at least :data:`MIN_HOLDS` holds are found (and,
    with ``mode="auto"``, the log looks like a hold experiment)."""
    st = _stillness(log)
    N = log.n_samples
    in_hold = np.zeros(N, dtype=bool)
    label = np.full(N, -1)
    for k, rows in enumerate(st.holds):
        in_hold[rows], label[rows] = True, k
    moving = ~in_hold
    transit = int(np.sum(moving & st.length_motion))
    swing = int(np.sum(moving & ~st.length_motion))
    thresholds = {(k + "_m" if k == "lengths" else k + "_deg"):
                  (v if k == "lengths" else math.degrees(v))
                  for k, v in st.thresholds.items()}  # fmt: skip
    base = HoldCut(mode, False, "", N, holds=len(st.holds), transit_rows=transit,
                   swing_rows=swing, short_rows=st.rejected, thresholds=thresholds)  # fmt: skip
    if len(st.holds) < MIN_HOLDS:
        return replace(base, reason=f"{len(st.holds)} still stretch(es) found: not a hold log")
    if mode == "auto":
        why = _not_holds(log, st, in_hold, swing)
        if why:
            return replace(base, reason=why)
    stale = _stale(log) & in_hold
    keep = in_hold & ~stale
    # a hold without a fresh AHRS row is dropped with its stale rows
    kept_labels = np.unique(label[keep])
    rows = np.flatnonzero(keep)
    relabel = {int(old): new for new, old in enumerate(kept_labels)}
    new_label = np.array([relabel[int(x)] for x in label[rows]], dtype=int)
    reason = f"{len(kept_labels)} holds found in {len(log.segments)} segment(s)"
    return replace(base, applied=True, reason=reason, rows=rows, label=new_label,
                   stale_rows=int(stale.sum()), holds=len(kept_labels))  # fmt: skip


def _not_holds(log: MeasurementLog, st: _Stillness, in_hold: np.ndarray, swing: int) -> str:
    """Why ``log`` does not look like a hold experiment ("" when it does)."""
    if log.lengths is None:
        return (f"{len(st.holds)} still stretches, but no per-row lengths l_i (the transit "
                "between holds is not measured): calibrated as logged")  # fmt: skip
    with warnings.catch_warnings():  # a cable without a reading in a hold: no centre
        warnings.simplefilter("ignore", RuntimeWarning)
        centres = np.array([np.nanmedian(log.lengths[r], axis=0) for r in st.holds])
    moved = np.nanmax(np.abs(np.diff(centres, axis=0)), axis=1) > st.thresholds["lengths"]
    if np.mean(moved) < 0.5:
        return (f"{len(st.holds)} still stretches, but the lengths do not change between "
                "them (locked winches: a free swing): calibrated as free motion")  # fmt: skip
    if swing > int(in_hold.sum()):
        return (f"{len(st.holds)} still stretches ({int(in_hold.sum())} rows), but {swing} "
                "rows swing with constant lengths: calibrated as free motion, all rows "
                "kept")  # fmt: skip
    return ""


def cut_log(log: MeasurementLog, cut: HoldCut) -> MeasurementLog:
    """The kept rows of ``log``, one segment per hold."""
    sub = log.subset(cut.rows)
    rebased = {k: getattr(sub, k) - getattr(sub, k)[0] for k in ("length_changes",
               "swivel_increments") if getattr(sub, k) is not None}  # fmt: skip
    return replace(sub, segment=cut.label.copy(), dl_relative_to_first=True, **rebased)


def _first_reading(x: np.ndarray) -> np.ndarray:
    finite = np.isfinite(x)
    return x[np.argmax(finite, axis=0), np.arange(x.shape[1])]


def _shifts(log: MeasurementLog, cut: HoldCut) -> tuple[np.ndarray, np.ndarray | None]:
    if log.lengths is not None:
        L = np.asarray(log.lengths, dtype=float)
        length = _first_reading(L) - _first_reading(L[cut.rows])
    elif log.length_changes is not None:
        length = log.length_changes[0] - log.length_changes[cut.rows[0]]
    else:
        length = np.zeros(log.n_cables)
    swivel = None
    if log.swivel_increments is not None:
        swivel = log.swivel_increments[0] - log.swivel_increments[cut.rows[0]]
    return length, swivel


def resolve(log: MeasurementLog, mode: str) -> tuple[MeasurementLog, HoldCut, bool]:
    """(the log to calibrate, the :class:`HoldCut`, whether it is a static-hold log) for
    ``CalibrationOptions(holds=mode)`` (module docstring)."""
    if mode not in HOLD_MODES:
        raise ConfigurationError(f"holds must be one of {HOLD_MODES}, not {mode!r}")
    N = log.n_samples
    if mode == "off":
        return log, HoldCut(mode, False, "static holds switched off: free motion", N), False
    report = detect(log)
    if mode == "segments" or (mode == "auto" and report.static):
        why = "the segments are static holds" if report.static else report.describe()
        return log, HoldCut(mode, False, why, N, holds=report.holds), report.static
    cut = find_holds(log, mode)
    if not cut.applied:
        return log, cut, False
    length, swivel = _shifts(log, cut)
    cut = replace(cut, length_shift=length, swivel_shift=swivel)
    return cut_log(log, cut), cut, True


def restore(result: CalibrationResult, cut: HoldCut) -> CalibrationResult:
    """``result`` of the cut log referred to the input log: l0 (and sigma0) at the input's
    first row (:attr:`HoldCut.length_shift`), the cut in ``extra["holds"]`` and the input
    rows of the poses in ``extra["hold_rows"]``."""
    extra = {**result.extra, "holds": cut.to_dict()}
    if not cut.applied or cut.length_shift is None:
        return replace(result, extra=extra)
    extra["hold_rows"] = cut.rows.copy()
    sigma0 = result.sigma0
    if sigma0 is not None and cut.swivel_shift is not None:
        sigma0 = wrap_angle(sigma0 + cut.swivel_shift)
    return replace(result, initial_lengths=result.initial_lengths + cut.length_shift,
                   sigma0=sigma0, extra=extra)  # fmt: skip
