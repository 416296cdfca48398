"""Measurement logs: the CSV format of docs/log_format.md, read and written with checks.

One row per sample. Columns: ``t`` [s]; ``segment`` (integer index of the swing; cable
lengths are constant within a segment); ``sigma_1..sigma_n`` [rad] absolute swivel angles
OR ``dsigma_1..dsigma_n`` [rad] swivel increments since the first row; optional
``dl_1..dl_n`` [m], the measured cable-length change of the segment relative to segment 0
(0 in segment 0); optional ``roll``, ``pitch`` [rad]. Lines starting with ``#`` are
comments; one header line names the columns; extra columns are ignored with a warning.
"""

from __future__ import annotations

import csv
import io
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cdpr_pin.exceptions import LogFormatError

GROUPS = ("sigma", "dsigma", "dl")


class LogWarning(UserWarning):
    """Non-fatal log problem (e.g. unknown columns that are ignored)."""


@dataclass(frozen=True)
class MeasurementLog:
    """Samples of one experiment; arrays have one row per sample (N rows)."""

    t: np.ndarray  # (N,) [s]
    segment: np.ndarray  # (N,) int
    swivel: np.ndarray | None = None  # (N, n) absolute sigma [rad]
    swivel_increments: np.ndarray | None = None  # (N, n) sigma - sigma(row 0) [rad]
    length_changes: np.ndarray | None = None  # (N, n) l - l(segment 0) [m]
    roll_pitch: np.ndarray | None = None  # (N, 2) [rad]
    comments: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self):
        _validate(self)

    @property
    def n_samples(self) -> int:
        return len(self.t)

    @property
    def n_cables(self) -> int:
        swivel = self.swivel if self.swivel is not None else self.swivel_increments
        return swivel.shape[1]

    @property
    def segments(self) -> tuple[np.ndarray, ...]:
        """Row indices of each segment, in order of first appearance."""
        ids = list(dict.fromkeys(self.segment.tolist()))
        return tuple(np.flatnonzero(self.segment == s) for s in ids)

    def segment_length_changes(self) -> np.ndarray:
        """(n_segments, n) measured length change of each segment w.r.t. segment 0 [m]."""
        if self.length_changes is None:
            raise LogFormatError("the log has no dl_i columns")
        return np.array([self.length_changes[rows[0]] for rows in self.segments])

    def subset(self, rows) -> MeasurementLog:
        """The log restricted to sample indices ``rows`` (e.g. one segment)."""
        pick = lambda a: None if a is None else a[rows]  # noqa: E731
        return MeasurementLog(
            t=self.t[rows],
            segment=self.segment[rows],
            swivel=pick(self.swivel),
            swivel_increments=pick(self.swivel_increments),
            length_changes=pick(self.length_changes),
            roll_pitch=pick(self.roll_pitch),
            comments=self.comments,
        )

    @property
    def sample_period(self) -> float:
        """Median sampling period [s]."""
        return float(np.median(np.diff(self.t))) if self.n_samples > 1 else float("nan")


def _validate(log: MeasurementLog) -> None:
    n = len(log.t)
    if (log.swivel is None) == (log.swivel_increments is None):
        raise LogFormatError("give exactly one of absolute swivel angles or swivel increments")
    arrays = {
        "t": log.t,
        "segment": log.segment,
        "sigma": log.swivel,
        "dsigma": log.swivel_increments,
        "dl": log.length_changes,
        "roll/pitch": log.roll_pitch,
    }
    n_cables = None
    for name, arr in arrays.items():
        if arr is None:
            continue
        if len(arr) != n:
            raise LogFormatError(f"{name}: {len(arr)} rows, expected {n}")
        bad = np.argwhere(~np.isfinite(np.asarray(arr, dtype=float)))
        if bad.size:
            raise LogFormatError(f"{name}: NaN or missing value at sample {bad[0][0]}")
        if name in ("sigma", "dsigma", "dl"):
            if n_cables is not None and arr.shape[1] != n_cables:
                raise LogFormatError(f"{name}: {arr.shape[1]} cables, others have {n_cables}")
            n_cables = arr.shape[1]
    if n and np.any(np.diff(log.t) <= 0):
        raise LogFormatError(f"t must increase strictly (row {np.argmax(np.diff(log.t) <= 0) + 1})")
    if log.length_changes is not None:
        for rows in log.segments:
            if np.ptp(log.length_changes[rows], axis=0).max() > 0:
                raise LogFormatError(f"dl varies within segment {log.segment[rows[0]]}")


def _columns(header: list[str]):
    """Map the header to {group: [column indices by cable]} and the scalar columns."""
    groups: dict[str, dict[int, int]] = {g: {} for g in GROUPS}
    scalars, extra = {}, []
    for col, name in enumerate(header):
        match = re.fullmatch(r"(sigma|dsigma|dl)_(\d+)", name)
        if match:
            groups[match.group(1)][int(match.group(2))] = col
        elif name in ("t", "segment", "roll", "pitch"):
            scalars[name] = col
        else:
            extra.append(name)
    return groups, scalars, extra


def _group_array(data, cols: dict[int, int], name: str):
    if not cols:
        return None
    if sorted(cols) != list(range(1, len(cols) + 1)):
        raise LogFormatError(f"{name}_i columns must be numbered 1..n, got {sorted(cols)}")
    return data[:, [cols[i] for i in range(1, len(cols) + 1)]]


def _parse_rows(rows, header, path) -> np.ndarray:
    data = np.empty((len(rows), len(header)))
    for r, (line_no, row) in enumerate(rows):
        if len(row) != len(header):
            raise LogFormatError(f"{path}:{line_no}: {len(row)} values, header has {len(header)}")
        for c, value in enumerate(row):
            try:
                data[r, c] = float(value)
            except ValueError:
                raise LogFormatError(
                    f"{path}:{line_no}: column {header[c]!r}: not a number: {value!r}"
                ) from None
            if not np.isfinite(data[r, c]):
                raise LogFormatError(f"{path}:{line_no}: column {header[c]!r}: NaN or missing")
    return data


def read_log(path) -> MeasurementLog:
    """Read a CSV log; raise :class:`LogFormatError` naming the line and column at fault."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise LogFormatError(f"cannot read {path}: {exc}") from exc
    comments, rows, header = [], [], None
    for line_no, line in enumerate(text.splitlines(), start=1):
        if line.startswith("#"):
            comments.append(line[1:].strip())
        elif line.strip():
            row = next(csv.reader([line]))
            row = [v.strip() for v in row]
            if header is None:
                header = row
            else:
                rows.append((line_no, row))
    if header is None:
        raise LogFormatError(f"{path}: no header line")
    groups, scalars, extra = _columns(header)
    for required in ("t", "segment"):
        if required not in scalars:
            raise LogFormatError(f"{path}: missing column {required!r}")
    if ("roll" in scalars) != ("pitch" in scalars):
        raise LogFormatError(f"{path}: give both 'roll' and 'pitch' or neither")
    if extra:
        warnings.warn(f"{path}: ignoring unknown columns {extra}", LogWarning, stacklevel=2)
    data = _parse_rows(rows, header, path)
    segment = data[:, scalars["segment"]]
    if np.any(segment != np.round(segment)):
        raise LogFormatError(f"{path}: 'segment' must hold integers")
    rp = None
    if "roll" in scalars:
        rp = data[:, [scalars["roll"], scalars["pitch"]]]
    return MeasurementLog(
        t=data[:, scalars["t"]],
        segment=segment.astype(int),
        swivel=_group_array(data, groups["sigma"], "sigma"),
        swivel_increments=_group_array(data, groups["dsigma"], "dsigma"),
        length_changes=_group_array(data, groups["dl"], "dl"),
        roll_pitch=rp,
        comments=tuple(comments),
    )


def write_log(path, log: MeasurementLog) -> None:
    """Write ``log`` in the CSV format read by :func:`read_log` (full float precision)."""
    n = log.n_cables
    names, blocks = ["t", "segment"], [log.t[:, None], log.segment[:, None]]
    for prefix, arr in (
        ("sigma", log.swivel),
        ("dsigma", log.swivel_increments),
        ("dl", log.length_changes),
    ):
        if arr is not None:
            names += [f"{prefix}_{i + 1}" for i in range(n)]
            blocks.append(arr)
    if log.roll_pitch is not None:
        names += ["roll", "pitch"]
        blocks.append(log.roll_pitch)
    table = np.hstack([np.asarray(b, dtype=float) for b in blocks])
    out = io.StringIO()
    for comment in log.comments:
        out.write(f"# {comment}\n")
    out.write(",".join(names) + "\n")
    for row in table:
        out.write(f"{row[0]:.6f},{int(row[1])}," + ",".join(f"{x:.17g}" for x in row[2:]) + "\n")
    Path(path).write_text(out.getvalue())
