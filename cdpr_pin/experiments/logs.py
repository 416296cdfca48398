"""Measurement logs: the CSV format of docs/log_format.md, read and written with checks.

One row per sample, SI units. Required: ``t`` [s] (strictly increasing, any spacing:
gaps, dropped rows and jitter are allowed), ``segment`` (integer id; the winches hold the
cable lengths within a segment; a segment may have any number of rows, one included: a
static hold), and one swivel group, ``sigma_1..sigma_n`` [rad] absolute angles OR
``dsigma_1..dsigma_n`` [rad] increments since the first row. Optional: ``dl_1..dl_n`` [m]
length change of the segment relative to the first segment (constant within a segment, 0
in the first one), ``l_1..l_n`` [m] absolute cable lengths per row (may drift within a
segment), ``tau_1..tau_n`` [N] load-cell tensions, ``roll``, ``pitch`` [rad] inclinometer
(RPY sense) and ``yaw`` [rad] (AHRS, with roll and pitch). ``l_i``, ``tau_i`` and ``yaw``
may be empty or ``nan`` where the sensor gave no reading; a row with an empty ``roll`` or
``pitch`` is dropped with a :class:`LogWarning`; every other value must be finite. Lines
starting with ``#`` are comments; the first other line is the header; unknown columns are
ignored with a :class:`LogWarning`.

Values are checked for plausibility in SI units (angles within +-2 pi, roll/pitch within
+-pi/2, lengths within 1 km), so a log in degrees or millimetres fails at once;
:func:`check_log_for_robot` adds the checks that need the robot (cable count, length scale).
"""

from __future__ import annotations

import csv
import re
import warnings
from dataclasses import dataclass, field, fields, replace
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cdpr_pin.exceptions import LogFormatError
from cdpr_pin.experiments.log_checks import check_values, timing_runs
from cdpr_pin.outputs import write_json, write_text
from cdpr_pin.tables import sidecar_path

GROUPS = ("sigma", "dsigma", "dl", "l", "tau")  # per-cable columns <group>_<i>
SCALARS = ("t", "segment", "roll", "pitch", "yaw")
LOG_FORMAT = "cdpr_pin.log/1"
GAP_FACTOR = 1.5  # a step longer than GAP_FACTOR x the segment's median step is a gap


class LogWarning(UserWarning):
    """Non-fatal log problem (e.g. unknown columns that are ignored)."""


@dataclass(frozen=True)
class MeasurementLog:
    """Samples of one experiment; arrays have one row per sample (N rows), SI units.

    ``lengths``, ``tensions`` and ``yaw`` may hold NaN (no reading at that row); the other
    arrays are finite. ``source`` and ``line_numbers`` (file line of each row) only serve
    error messages. ``dl_relative_to_first`` is False for a :meth:`subset` that starts after
    the first segment (its ``dl_i`` stay relative to the original first segment); else
    ``dl_i`` must be 0 in the first segment.
    """

    t: np.ndarray  # (N,) [s]
    segment: np.ndarray  # (N,) int
    swivel: np.ndarray | None = None  # (N, n) absolute sigma [rad]
    swivel_increments: np.ndarray | None = None  # (N, n) sigma - sigma(row 0) [rad]
    length_changes: np.ndarray | None = None  # (N, n) l - l(first segment) [m]
    roll_pitch: np.ndarray | None = None  # (N, 2) [rad]
    comments: tuple[str, ...] = field(default_factory=tuple)
    lengths: np.ndarray | None = None  # (N, n) absolute cable lengths l_i [m], NaN allowed
    tensions: np.ndarray | None = None  # (N, n) load-cell tensions tau_i [N], NaN allowed
    yaw: np.ndarray | None = None  # (N,) AHRS yaw [rad] (RPY sense), NaN allowed
    source: str = field(default="", compare=False)
    line_numbers: np.ndarray | None = field(default=None, compare=False, repr=False)
    dl_relative_to_first: bool = field(default=True, compare=False, repr=False)

    def __post_init__(self) -> None:
        _validate(self)

    @property
    def n_samples(self) -> int:
        return len(self.t)

    @property
    def n_cables(self) -> int:
        swivel = self.swivel if self.swivel is not None else self.swivel_increments
        return swivel.shape[1]  # type: ignore[union-attr]

    @property
    def channels(self) -> tuple[str, ...]:
        """Names of the channel groups present (``sigma``, ``dl``, ``roll_pitch``, ...)."""
        have = {"sigma": self.swivel, "dsigma": self.swivel_increments,
                "dl": self.length_changes, "l": self.lengths, "tau": self.tensions,
                "roll_pitch": self.roll_pitch, "yaw": self.yaw}  # fmt: skip
        return tuple(name for name, arr in have.items() if arr is not None)

    @property
    def segments(self) -> tuple[np.ndarray, ...]:
        """Row indices of each segment, in order of first appearance."""
        ids = list(dict.fromkeys(self.segment.tolist()))
        return tuple(np.flatnonzero(self.segment == s) for s in ids)

    def segment_length_changes(self) -> np.ndarray:
        """(n_segments, n) measured length change of each segment w.r.t. segment 0 [m]."""
        if self.length_changes is None:
            raise LogFormatError(f"{self._where()}the log has no dl_i columns")
        return np.array([self.length_changes[rows[0]] for rows in self.segments])

    def subset(self, rows: ArrayLike | slice) -> MeasurementLog:
        """The log restricted to sample indices ``rows`` (e.g. one segment)."""
        changes: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                changes[f.name] = value[rows]  # type: ignore[index]
        first = self.segment[0] if self.n_samples else None
        starts_first = len(changes["t"]) > 0 and changes["segment"][0] == first
        changes["dl_relative_to_first"] = self.dl_relative_to_first and bool(starts_first)
        return replace(self, **changes)

    @property
    def sample_period(self) -> float:
        """Median sampling period within segments [s] (NaN without two rows in a segment)."""
        steps = np.diff(self.t)[self.segment[1:] == self.segment[:-1]]
        return float(np.median(steps)) if len(steps) else float("nan")

    def uniform_runs(self, gap_factor: float = GAP_FACTOR) -> tuple[np.ndarray, ...]:
        """Row indices of the runs without gaps: each segment is cut where a step exceeds
        ``gap_factor`` times the segment's median step (dropped rows, pauses)."""
        return timing_runs(self.t, self.segments, gap_factor)

    def timing(self, gap_factor: float = GAP_FACTOR) -> dict:
        """Sampling summary: median period [s], the largest relative deviation of a step
        from its run's median (jitter), the number of gaps and of runs."""
        runs = self.uniform_runs(gap_factor)
        jitter = 0.0
        for rows in runs:
            if len(rows) > 2:
                steps = np.diff(self.t[rows])
                jitter = max(jitter, float(np.max(np.abs(steps / np.median(steps) - 1.0))))
        return {"period_s": self.sample_period, "jitter": jitter,
                "gaps": len(runs) - len(self.segments), "runs": len(runs)}  # fmt: skip

    def split_at_gaps(self, gap_factor: float = GAP_FACTOR) -> MeasurementLog:
        """The same samples with one segment per gap-free run (segment ids 0, 1, ...).

        For methods that need uniform sampling (backward differences of the velocity
        equations): a run inherits its segment's ``dl_i``, so the lengths stay right.
        """
        segment = np.empty(self.n_samples, dtype=int)
        for k, rows in enumerate(self.uniform_runs(gap_factor)):
            segment[rows] = k
        return replace(self, segment=segment)

    def rows_with(self, *channels: str) -> np.ndarray:
        """Indices of the rows where every named optional channel (``l``, ``tau``,
        ``yaw``) has a reading."""
        arrays = {"l": self.lengths, "tau": self.tensions, "yaw": self.yaw}
        ok = np.ones(self.n_samples, dtype=bool)
        for name in channels:
            if name not in arrays or arrays[name] is None:
                raise LogFormatError(f"{self._where()}the log has no {name!r} channel")
            arr = arrays[name]
            ok &= np.isfinite(arr).reshape(self.n_samples, -1).all(axis=1)  # type: ignore[arg-type]
        return np.flatnonzero(ok)

    def _where(self) -> str:
        return f"{self.source}: " if self.source else ""


def _as_float(arr: Any, name: str, where: str, ndim: int) -> Any:
    try:
        out = np.asarray(arr, dtype=float)
    except (TypeError, ValueError):
        raise LogFormatError(f"{where}{name}: expected numbers, got {type(arr).__name__}") from None
    if out.ndim != ndim:
        raise LogFormatError(f"{where}{name}: expected {ndim} dimensions, got shape {out.shape}")
    return out


def _validate(log: MeasurementLog) -> None:
    where = log._where()
    if (log.swivel is None) == (log.swivel_increments is None):
        raise LogFormatError(
            f"{where}give exactly one swivel group: sigma_i (absolute) or dsigma_i (increments)"
        )
    shapes = {"t": 1, "segment": 1, "swivel": 2, "swivel_increments": 2, "length_changes": 2,
              "roll_pitch": 2, "lengths": 2, "tensions": 2, "yaw": 1}  # fmt: skip
    arrays = {}
    for name, ndim in shapes.items():
        value = getattr(log, name)
        if value is not None:
            arrays[name] = _as_float(value, name, where, ndim)
    n = len(arrays["t"])
    n_cables = (arrays.get("swivel", arrays.get("swivel_increments"))).shape[1]  # type: ignore[union-attr]
    for name, arr in arrays.items():
        if len(arr) != n:
            raise LogFormatError(f"{where}{name}: {len(arr)} rows, expected {n} (one per t)")
        width = {"roll_pitch": 2}.get(name, n_cables)
        if arr.ndim == 2 and arr.shape[1] != width:
            raise LogFormatError(f"{where}{name}: {arr.shape[1]} columns, expected {width}")
    if log.yaw is not None and log.roll_pitch is None:
        raise LogFormatError(f"{where}yaw needs the roll and pitch columns (RPY angles)")
    if log.line_numbers is not None and len(log.line_numbers) != n:
        raise LogFormatError(f"{where}line_numbers: {len(log.line_numbers)} rows, expected {n}")
    segment = arrays["segment"]
    ids = list(dict.fromkeys(segment.tolist()))
    segments = tuple(np.flatnonzero(segment == s) for s in ids)
    check_values(arrays, segments, _locator(log), log.dl_relative_to_first)
    for name, arr in arrays.items():  # store arrays (lists are accepted as input)
        if not isinstance(getattr(log, name), np.ndarray) or name == "segment":
            object.__setattr__(log, name, arr.astype(int) if name == "segment" else arr)


def _locator(log: MeasurementLog) -> Any:
    where, lines = log._where(), log.line_numbers

    def at(row: int) -> str:
        place = f"line {int(lines[row])}" if lines is not None else f"sample {row}"
        return f"{where}{place}"

    return at


# -- CSV ------------------------------------------------------------------------------------
_COLUMN = re.compile(r"(sigma|dsigma|dl|l|tau)_(\d+)")
_NAN_OK = {"l", "tau", "yaw", "roll", "pitch"}  # may be empty / nan (roll/pitch: row dropped)


def _columns(header: list[str], where: str) -> tuple[Any, ...]:
    """Map the header to {group: {cable: column}}, {scalar: column} and unknown names."""
    if len(set(header)) != len(header):
        dup = sorted({h for h in header if header.count(h) > 1})
        raise LogFormatError(f"{where}: duplicated columns {dup}")
    groups: dict[str, dict[int, int]] = {g: {} for g in GROUPS}
    scalars, extra = {}, []
    for col, name in enumerate(header):
        match = _COLUMN.fullmatch(name)
        if match:
            groups[match.group(1)][int(match.group(2))] = col
        elif name in SCALARS:
            scalars[name] = col
        else:
            extra.append(name)
    return groups, scalars, extra


def _parse(rows: Any, header: list[str], where: str) -> np.ndarray:
    groups = [m.group(1) if (m := _COLUMN.fullmatch(h)) else h for h in header]
    nan_ok = [g in _NAN_OK for g in groups]
    data = np.empty((len(rows), len(header)))
    for r, (line_no, row) in enumerate(rows):
        if len(row) != len(header):
            raise LogFormatError(
                f"{where}:{line_no}: {len(row)} values, the header has {len(header)}"
            )
        for c, value in enumerate(row):
            if value in ("", "nan", "NaN", "NAN") and nan_ok[c]:
                data[r, c] = np.nan
                continue
            try:
                data[r, c] = float(value)
            except ValueError:
                data[r, c] = np.nan
            if not np.isfinite(data[r, c]):
                allowed = "a number" + (" or empty/nan" if nan_ok[c] else " (NaN not allowed)")
                raise LogFormatError(
                    f"{where}:{line_no}: column {header[c]!r}: expected {allowed}, got {value!r}"
                )
    return data


def _without_tilt(data: Any, rows: list, scalars: dict, path: Path) -> tuple[Any, list]:
    """The rows with a roll and pitch reading; the others (an AHRS slower than the log,
    given as empty cells) are dropped with a :class:`LogWarning`."""
    if "roll" not in scalars:
        return data, rows
    missing = ~np.isfinite(data[:, [scalars["roll"], scalars["pitch"]]]).all(axis=1)
    if not missing.any():
        return data, rows
    if missing.all():
        raise LogFormatError(f"{path}: roll/pitch have no reading (all empty/nan)")
    first = rows[int(np.argmax(missing))][0]
    warnings.warn(f"{path}: {int(missing.sum())} rows without a roll/pitch reading dropped "
                  f"(first at line {first})", LogWarning, stacklevel=3)  # fmt: skip
    return data[~missing], [r for r, m in zip(rows, missing) if not m]


def _group(data: Any, cols: dict[int, int], name: str, where: str) -> Any:
    if not cols:
        return None
    if sorted(cols) != list(range(1, len(cols) + 1)):
        raise LogFormatError(f"{where}: {name}_i columns must be numbered 1..n, got {sorted(cols)}")
    return data[:, [cols[i] for i in range(1, len(cols) + 1)]]


def _read_lines(path: Path) -> list[str]:
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise LogFormatError(f"cannot read {path}: {exc}") from exc
    try:
        return raw.decode("utf-8-sig").splitlines()
    except UnicodeDecodeError as exc:
        raise LogFormatError(
            f"{path}: not UTF-8 text (byte {exc.start}); a log is a UTF-8 (or ASCII) CSV file"
        ) from None


def _sidecar_comments(path: Path) -> list[str]:
    import json

    meta = sidecar_path(path)
    if not meta.is_file():
        return []
    try:
        data = json.loads(meta.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise LogFormatError(f"{meta}: unreadable log sidecar: {exc}") from exc
    if not isinstance(data, dict) or data.get("format") != LOG_FORMAT:
        return []  # the sidecar of something else: not ours to read
    comments = data.get("comments", [])
    if not isinstance(comments, list):
        raise LogFormatError(f"{meta}: 'comments' must be a list of strings")
    return [str(c) for c in comments]


def read_log(path: str | Path) -> MeasurementLog:
    """Read a CSV log; raise :class:`LogFormatError` naming the file, line and column."""
    path = Path(path)
    comments, rows, header, header_line = _sidecar_comments(path), [], None, 0
    for line_no, line in enumerate(_read_lines(path), start=1):
        if line.startswith("#"):
            comments.append(line[1:].strip())
        elif line.strip():
            row = [v.strip() for v in next(csv.reader([line]))]
            if header is None:
                header, header_line = row, line_no
            else:
                rows.append((line_no, row))
    if header is None:
        raise LogFormatError(f"{path}: no header line (expected e.g. t,segment,sigma_1,...)")
    if not rows:
        raise LogFormatError(f"{path}: no data rows after the header (line {header_line})")
    groups, scalars, extra = _columns(header, str(path))
    for required in ("t", "segment"):
        if required not in scalars:
            raise LogFormatError(f"{path}: missing column {required!r} (header line {header_line})")
    if not groups["sigma"] and not groups["dsigma"]:
        raise LogFormatError(f"{path}: needs sigma_1..sigma_n or dsigma_1..dsigma_n columns")
    if ("roll" in scalars) != ("pitch" in scalars):
        raise LogFormatError(f"{path}: give both 'roll' and 'pitch' or neither")
    if extra:
        warnings.warn(f"{path}: ignoring unknown columns {extra}", LogWarning, stacklevel=2)
    data = _parse(rows, header, str(path))
    data, rows = _without_tilt(data, rows, scalars, path)
    segment = data[:, scalars["segment"]]
    bad = np.flatnonzero(segment != np.round(segment))
    if bad.size:
        raise LogFormatError(
            f"{path}:{rows[bad[0]][0]}: 'segment' must hold integers, got {segment[bad[0]]!r}"
        )
    col = scalars.get
    return MeasurementLog(
        t=data[:, col("t")],
        segment=segment.astype(int),
        swivel=_group(data, groups["sigma"], "sigma", str(path)),
        swivel_increments=_group(data, groups["dsigma"], "dsigma", str(path)),
        length_changes=_group(data, groups["dl"], "dl", str(path)),
        roll_pitch=data[:, [col("roll"), col("pitch")]] if "roll" in scalars else None,
        lengths=_group(data, groups["l"], "l", str(path)),
        tensions=_group(data, groups["tau"], "tau", str(path)),
        yaw=data[:, col("yaw")] if "yaw" in scalars else None,
        comments=tuple(comments),
        source=str(path),
        line_numbers=np.array([r[0] for r in rows]),
    )


def as_log(value: MeasurementLog | str | Path, where: str = "log") -> MeasurementLog:
    """A :class:`MeasurementLog` from a log or the path of a CSV log (else LogFormatError)."""
    if isinstance(value, MeasurementLog):
        return value
    if isinstance(value, (str, PathLike)):
        return read_log(value)
    raise LogFormatError(
        f"{where}: expected a MeasurementLog or the path of a CSV log, got "
        f"{type(value).__name__} {value!r:.60}"
    )


def _log_columns(log: MeasurementLog) -> tuple[list[str], list[np.ndarray]]:
    n = log.n_cables
    names, blocks = ["t", "segment"], [log.t[:, None], log.segment[:, None]]
    for prefix, arr in (("sigma", log.swivel), ("dsigma", log.swivel_increments),
                        ("dl", log.length_changes), ("l", log.lengths),
                        ("tau", log.tensions)):  # fmt: skip
        if arr is not None:
            names += [f"{prefix}_{i + 1}" for i in range(n)]
            blocks.append(arr)
    if log.roll_pitch is not None:
        names += ["roll", "pitch"]
        blocks.append(log.roll_pitch)
    if log.yaw is not None:
        names.append("yaw")
        blocks.append(log.yaw[:, None])
    return names, blocks


def write_log(path: str | Path, log: MeasurementLog) -> Path:
    """Write ``log`` in the format read by :func:`read_log`, atomically, at full precision.

    The header is the first line (pandas and numpy read the file as is); the comments go
    to the sidecar ``<stem>.meta.json`` (read back by :func:`read_log`).
    """
    path = Path(path)
    names, blocks = _log_columns(log)
    table = np.hstack([np.asarray(b, dtype=float) for b in blocks])
    lines = [",".join(names)]
    for row in table:
        cells = [repr(float(row[0])), str(int(row[1]))]
        cells += ["nan" if not np.isfinite(x) else repr(float(x)) for x in row[2:]]
        lines.append(",".join(cells))
    write_text(path, "\n".join(lines) + "\n")
    write_json(sidecar_path(path), {"format": LOG_FORMAT, "table": path.name,
                                    "comments": list(log.comments)})  # fmt: skip
    return path
