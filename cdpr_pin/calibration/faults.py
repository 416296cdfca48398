"""Sensor faults injected into a measurement log (issue 10's fault-injection study).

Each function returns a copy of the log with one fault, in channels a real robot logs:

* :func:`stuck_swivel`: one swivel encoder stops counting (its column constant);
* :func:`stuck_winch`: one winch encoder stops counting (its dl_i column 0);
* :func:`offset_segment`: one dl_i off by ``offset`` (0.5 m) over one segment;
* :func:`reused_segment`: two swings logged under one segment id (and one dl_i value);
* :func:`swivel_spikes`: a fraction of one swivel column replaced by spikes of 5-20 deg;
* :func:`nonzero_first_segment`: raw winch readings logged instead of changes (one dl_i
  column offset, so it is not 0 in segment 0): not a log at all, the
  :class:`~cdpr_pin.experiments.logs.MeasurementLog` refuses it (LogFormatError naming
  the column and the segment; ``cdpr calibrate`` exits 2).

:data:`FAULTS` maps their names to the functions (a log and a seeded numpy Generator in,
the faulty log out).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.experiments.logs import MeasurementLog


def _swivel_field(log: MeasurementLog) -> str:
    return "swivel" if log.swivel is not None else "swivel_increments"


def stuck_swivel(
    log: MeasurementLog, rng: np.random.Generator, cable: int | None = None
) -> MeasurementLog:
    """Swivel encoder ``cable`` (random) reads its first value for ever."""
    name = _swivel_field(log)
    arr = np.array(getattr(log, name), dtype=float)
    i = int(rng.integers(log.n_cables)) if cable is None else cable
    arr[:, i] = arr[0, i]
    return replace(log, **{name: arr})


def stuck_winch(
    log: MeasurementLog, rng: np.random.Generator, cable: int | None = None
) -> MeasurementLog:
    """Winch encoder ``cable`` (random) never counts: its dl_i stay 0."""
    if log.length_changes is None:
        raise ConfigurationError("stuck_winch needs a log with dl_i columns")
    dl = np.array(log.length_changes, dtype=float)
    dl[:, int(rng.integers(log.n_cables)) if cable is None else cable] = 0.0
    return replace(log, length_changes=dl)


def offset_segment(
    log: MeasurementLog, rng: np.random.Generator, offset: float = 0.5, cable: int | None = None
) -> MeasurementLog:
    """dl_i of one cable off by ``offset`` [m] over one segment (not the first)."""
    if log.length_changes is None or len(log.segments) < 2:
        raise ConfigurationError("offset_segment needs dl_i and at least two segments")
    dl = np.array(log.length_changes, dtype=float)
    rows = log.segments[int(rng.integers(1, len(log.segments)))]
    dl[rows, int(rng.integers(log.n_cables)) if cable is None else cable] += offset
    return replace(log, length_changes=dl)


def reused_segment(log: MeasurementLog, rng: np.random.Generator) -> MeasurementLog:
    """The swing after a random segment is logged under that segment's id and dl_i."""
    segs = log.segments
    if len(segs) < 3:
        raise ConfigurationError("reused_segment needs at least three segments")
    k = int(rng.integers(1, len(segs) - 1))
    seg = np.array(log.segment)
    seg[segs[k + 1]] = seg[segs[k][0]]
    out = {"segment": seg}
    if log.length_changes is not None:
        dl = np.array(log.length_changes, dtype=float)
        dl[segs[k + 1]] = dl[segs[k][0]]
        out["length_changes"] = dl
    return replace(log, **out)


def swivel_spikes(
    log: MeasurementLog, rng: np.random.Generator, fraction: float = 0.02, cable: int | None = None
) -> MeasurementLog:
    """``fraction`` of one swivel column replaced by spikes of +-(5..20) deg."""
    name = _swivel_field(log)
    arr = np.array(getattr(log, name), dtype=float)
    i = int(rng.integers(log.n_cables)) if cable is None else cable
    rows = rng.choice(log.n_samples, max(1, int(fraction * log.n_samples)), replace=False)
    rows = rows[rows > 0]  # an incremental counter starts at 0
    arr[rows, i] += rng.choice([-1.0, 1.0], len(rows)) * np.radians(rng.uniform(5, 20, len(rows)))
    return replace(log, **{name: arr})


def nonzero_first_segment(
    log: MeasurementLog, rng: np.random.Generator, offset: float = 0.05, cable: int | None = None
) -> MeasurementLog:
    """dl_i of one cable offset by ``offset`` [m] in every row: not 0 in segment 0."""
    if log.length_changes is None:
        raise ConfigurationError("nonzero_first_segment needs a log with dl_i columns")
    dl = np.array(log.length_changes, dtype=float)
    dl[:, int(rng.integers(log.n_cables)) if cable is None else cable] += offset
    return replace(log, length_changes=dl)


FAULTS = {
    "stuck_swivel": stuck_swivel,
    "stuck_winch": stuck_winch,
    "offset_segment": offset_segment,
    "reused_segment": reused_segment,
    "swivel_spikes": swivel_spikes,
}
#: faults that no MeasurementLog can hold (its validation raises LogFormatError)
REFUSED = {"nonzero_first_segment": nonzero_first_segment}


def inject(log: MeasurementLog, fault: str, seed: int = 0) -> MeasurementLog:
    """The log with the named fault (:data:`FAULTS`), reproducibly from ``seed``."""
    known = FAULTS | REFUSED
    if fault not in known:
        raise ConfigurationError(f"unknown fault {fault!r}; use one of {sorted(known)}")
    return known[fault](log, np.random.default_rng(seed))
