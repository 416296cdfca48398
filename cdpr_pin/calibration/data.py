"""The per-row measurement arrays of a calibration, taken from a :class:`MeasurementLog`.

Every sample k has one block of residual rows (:class:`RowLayout`): n length rows, n swivel
rows, roll, pitch, yaw and, with the statics block, 6 equilibrium rows. Nothing couples two
samples, so segments of any length (one sample included: a static hold), per-row length
readings that drift, dropped rows and gaps are the same problem.

Length readings, per row, relative to the first reading (``length_changes``):

* ``l_i`` columns (per-row readings of the winch encoders, may drift within a hold): the
  changes ``l_i - l_i(first reading)``; the constant offset of the readings is what the
  calibration estimates, so ``l0`` is the true length at the first reading;
* else ``dl_i`` columns (one value per segment): the measured change of each segment,
  either taken as exact or, by default, the prior of a per-segment unknown (thesis winch
  encoders count with an error while the winches move between swings);
* else one segment with locked winches: no change.

A row whose reading is missing (NaN) or excluded, or whose cable is slack (load cell below
``slack_tension``), has weight 0 (``valid`` False).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.sensors import SensorModel
from cdpr_pin.exceptions import ConfigurationError, LogFormatError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from cdpr_pin.experiments.logs import MeasurementLog
    from cdpr_pin.model.robot import Robot

SWIVEL_KINDS = ("absolute", "incremental")


@dataclass(frozen=True)
class RowLayout:
    """Row slices of one sample's residual block (n cables; statics optional)."""

    n: int
    statics: bool = False

    @property
    def lengths(self) -> slice:
        return slice(0, self.n)

    @property
    def swivel(self) -> slice:
        return slice(self.n, 2 * self.n)

    @property
    def roll_pitch(self) -> slice:
        return slice(2 * self.n, 2 * self.n + 2)

    @property
    def yaw(self) -> int:
        return 2 * self.n + 2

    @property
    def equilibrium(self) -> slice:
        start = 2 * self.n + 3
        return slice(start, start + (6 if self.statics else 0))

    @property
    def m(self) -> int:
        return 2 * self.n + 3 + (6 if self.statics else 0)

    def groups(self) -> np.ndarray:
        """(m,) sensor group of each row (names of :mod:`.sensors`)."""
        g = ["lengths"] * self.n + ["swivel"] * self.n + ["inclinometer"] * 2 + ["yaw"]
        return np.array(g + ["equilibrium"] * (6 if self.statics else 0))


@dataclass(frozen=True, eq=False)
class CalibrationData:
    """Measurement arrays of one log (N rows, n cables, S segments), SI units."""

    t: np.ndarray  # (N,) [s]
    segment: np.ndarray  # (N,) 0..S-1 in order of first appearance
    run: np.ndarray  # (N,) gap-free runs of consecutive rows of one segment
    swivel: np.ndarray  # (N, n) absolute angles or increments since row 0 [rad]
    swivel_kind: str
    length_changes: np.ndarray  # (N, n) reading - first reading [m], NaN: none
    length_source: str  # "l", "dl" or "none"
    first_lengths: np.ndarray | None  # (n,) l_i at their first reading [m] (l source)
    segment_dl: np.ndarray | None  # (S, n) measured segment changes (dl source)
    roll_pitch: np.ndarray | None  # (N, 2) [rad]
    yaw: np.ndarray | None  # (N,) [rad], NaN: none
    tensions: np.ndarray | None  # (N, n) [N], NaN: none
    valid: np.ndarray  # (N, m) bool
    rows: RowLayout
    names: tuple[str, ...]  # (m,) channel name of each row type
    source: str = ""

    @property
    def n_samples(self) -> int:
        return len(self.t)

    @property
    def n_cables(self) -> int:
        return self.swivel.shape[1]

    @property
    def n_segments(self) -> int:
        return int(self.segment.max()) + 1 if len(self.segment) else 0

    @property
    def has_series(self) -> bool:
        """Some run has several rows (a swing, not only static holds of one sample)."""
        return bool(np.any(np.bincount(self.run) >= 3))

    def subset(self, rows: ArrayLike) -> CalibrationData:
        """The rows ``rows`` (indices); readings keep their references (l0, sigma0 unchanged)."""
        rows = np.asarray(rows)
        pick = {k: (None if getattr(self, k) is None else getattr(self, k)[rows])
                for k in ("t", "segment", "run", "swivel", "length_changes", "roll_pitch",
                          "yaw", "tensions", "valid")}  # fmt: skip
        return replace(self, **pick)

    def with_valid(self, valid: ArrayLike) -> CalibrationData:
        return replace(self, valid=np.asarray(valid, dtype=bool))


def channel_names(rows: RowLayout, swivel_column: str) -> tuple[str, ...]:
    n = rows.n
    names = [f"l_{i + 1}" for i in range(n)] + [f"{swivel_column}_{i + 1}" for i in range(n)]
    names += ["roll", "pitch", "yaw"]
    if rows.statics:
        names += ["force_x", "force_y", "force_z", "moment_x", "moment_y", "moment_z"]
    return tuple(names)


def _swivel(log: MeasurementLog, kind: str | None) -> tuple[np.ndarray, str, str]:
    if kind is None:
        kind = "absolute" if log.swivel is not None else "incremental"
    if kind not in SWIVEL_KINDS:
        raise ConfigurationError(f"swivel must be one of {SWIVEL_KINDS}, not {kind!r}")
    if kind == "absolute":
        if log.swivel is None:
            raise LogFormatError(
                f"{_where(log)}absolute-swivel calibration needs sigma_i columns "
                "(the log has dsigma_i increments)"
            )
        return np.asarray(log.swivel, dtype=float), kind, "sigma"
    if log.swivel_increments is not None:
        return np.asarray(log.swivel_increments, dtype=float), kind, "dsigma"
    return log.swivel - log.swivel[0], kind, "sigma"  # absolute encoders give increments too


def _where(log: MeasurementLog) -> str:
    return f"{log.source}: " if getattr(log, "source", "") else ""


def _lengths(
    log: MeasurementLog, segment: np.ndarray, n_segments: int
) -> tuple[np.ndarray, str, np.ndarray | None, np.ndarray | None]:
    n = log.n_cables
    if log.lengths is not None:
        L = np.asarray(log.lengths, dtype=float)
        finite = np.isfinite(L)
        if not finite.any(axis=0).all():
            cable = int(np.argmin(finite.any(axis=0)))
            raise LogFormatError(f"{_where(log)}l_{cable + 1} has no reading (all empty/nan)")
        first = L[np.argmax(finite, axis=0), np.arange(n)]
        return L - first, "l", first, None
    if log.length_changes is not None:
        dl = np.asarray(log.length_changes, dtype=float)
        seg_dl = np.array([dl[np.argmax(segment == s)] for s in range(n_segments)])
        return dl - seg_dl[0], "dl", None, seg_dl - seg_dl[0]
    if n_segments > 1:
        raise LogFormatError(
            f"{_where(log)}a log with several segments needs the winch readings: dl_i (one "
            "value per segment) or l_i (per row) columns"
        )
    return np.zeros((log.n_samples, n)), "none", None, None


def _runs(log: MeasurementLog, segment: np.ndarray) -> np.ndarray:
    run = np.empty(log.n_samples, dtype=int)
    for k, rows in enumerate(log.uniform_runs()):
        run[rows] = k
    return run


def build_data(log: MeasurementLog, swivel: str | None = None,
               sensors: SensorModel | None = None, statics: bool = False,
               exclude: Sequence[str] = (), use_inclinometer: bool = True,
               use_yaw: bool = True) -> CalibrationData:  # fmt: skip
    """The :class:`CalibrationData` of ``log``.

    swivel : "absolute", "incremental" or None (absolute if the log has sigma_i).
    statics : add the equilibrium rows (needs tau_i).
    exclude : channel names (``dsigma_2``, ``l_1``, ``roll``, ``yaw``, ``tau_3``, or the
        groups ``swivel``, ``lengths``, ``inclinometer``) whose rows are not used.
    """
    sensors = sensors or SensorModel()
    if log.n_samples < 1:
        raise LogFormatError(f"{_where(log)}the log has no samples")
    ids = list(dict.fromkeys(log.segment.tolist()))
    segment = np.array([ids.index(s) for s in log.segment.tolist()], dtype=int)
    sw, kind, column = _swivel(log, swivel)
    dl, source, first, seg_dl = _lengths(log, segment, len(ids))
    rp = np.asarray(log.roll_pitch, dtype=float) if use_inclinometer else None
    if log.roll_pitch is None:
        rp = None
    yaw = None if (log.yaw is None or rp is None or not use_yaw) else np.asarray(log.yaw, float)
    tau = None if log.tensions is None else np.asarray(log.tensions, dtype=float)
    if statics and tau is None:
        raise LogFormatError(f"{_where(log)}the statics block needs load-cell columns tau_i")
    rows = RowLayout(log.n_cables, bool(statics))
    names = channel_names(rows, column)
    data = CalibrationData(
        t=np.asarray(log.t, dtype=float), segment=segment, run=_runs(log, segment), swivel=sw,
        swivel_kind=kind, length_changes=dl, length_source=source, first_lengths=first,
        segment_dl=seg_dl, roll_pitch=rp, yaw=yaw, tensions=tau,
        valid=np.ones((log.n_samples, rows.m), dtype=bool), rows=rows, names=names,
        source=getattr(log, "source", ""),
    )  # fmt: skip
    data = _apply_biases(data, sensors)
    return data.with_valid(validity(data, sensors, exclude))


def _apply_biases(data: CalibrationData, sensors: SensorModel) -> CalibrationData:
    """Readings minus the known biases of the sensor model."""
    rows, names = data.rows, data.names
    sw = data.swivel - np.array([sensors.channel("swivel", names[j]).bias for j in
                                 range(rows.swivel.start, rows.swivel.stop)])  # fmt: skip
    if data.swivel_kind == "incremental":
        sw = sw - sw[0]  # increments keep 0 at row 0
    out = {"swivel": sw}
    if data.roll_pitch is not None:
        bias = [sensors.channel("inclinometer", k).bias for k in ("roll", "pitch")]
        out["roll_pitch"] = data.roll_pitch - np.array(bias)
    if data.yaw is not None:
        out["yaw"] = data.yaw - sensors.channel("yaw", "yaw").bias
    return replace(data, **out)


def excluded_rows(names: Sequence[str], rows: RowLayout, exclude: Sequence[str]) -> np.ndarray:
    """(m,) True for the row types named (or grouped) in ``exclude``; tau_i: see validity."""
    groups = rows.groups()
    out = np.zeros(rows.m, dtype=bool)
    aliases = {
        "inclinometer": "inclinometer",
        "roll_pitch": "inclinometer",
        "swivel": "swivel",
        "lengths": "lengths",
        "equilibrium": "equilibrium",
        "statics": "equilibrium",
    }
    for name in exclude:
        if name in aliases:
            out |= groups == aliases[name]
        elif name in names:
            out[names.index(name)] = True
        elif not (name.startswith("tau_") or name.startswith("dl_")):
            raise ConfigurationError(
                f"exclude: unknown channel {name!r}; this log has {list(names)} (and tau_i, dl_i)"
            )
    return out


def validity(
    data: CalibrationData, sensors: SensorModel, exclude: Sequence[str] = ()
) -> np.ndarray:
    """(N, m) usable rows: readings present, cable not slack, channel not excluded."""
    rows, N, _n = data.rows, data.n_samples, data.n_cables
    valid = np.ones((N, rows.m), dtype=bool)
    valid[:, rows.lengths] = np.isfinite(data.length_changes)
    if data.roll_pitch is None:
        valid[:, rows.roll_pitch] = False
    if data.yaw is None:
        valid[:, rows.yaw] = False
    else:
        valid[:, rows.yaw] = np.isfinite(data.yaw)
    tau = data.tensions
    ignored_tau = {int(x.split("_")[1]) - 1 for x in exclude if x.startswith("tau_")}
    if tau is not None:
        slack = np.nan_to_num(tau, nan=np.inf) < sensors.slack_tension
        slack[:, sorted(ignored_tau)] = False
        valid[:, rows.lengths] &= ~slack
        valid[:, rows.swivel] &= ~slack
        if rows.statics:
            valid[:, rows.equilibrium] = np.isfinite(tau).all(axis=1)[:, None]
    valid[:, excluded_rows(data.names, rows, exclude)] = False
    return valid


def n_cables_check(data: CalibrationData, robot: Robot) -> None:
    if data.n_cables != robot.n_cables:
        raise LogFormatError(
            f"{data.source + ': ' if data.source else ''}the log has {data.n_cables} cables, "
            f"robot {robot.name!r} has {robot.n_cables}"
        )
