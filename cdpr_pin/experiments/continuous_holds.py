"""A static-hold log as one continuous record (issue 16): transit rows between the holds,
one segment id, an AHRS slower than the log (its values repeated), missing readings and
irregular time stamps; what :mod:`cdpr_pin.calibration.hold_finder` has to undo.

:func:`continuous_log` takes a log with one segment per hold (e.g. from
:func:`cdpr_pin.experiments.static_holds.simulate_static_holds`) and inserts, between
consecutive holds, transit rows at the log's rate: every channel ramps linearly from the
last reading of a hold to the first of the next (the winches move the platform), roll and
pitch sway by ``sway`` [rad] (a half sine) and every reading gets its noise; an optional
lead-in transit starts the log away from the first hold. Within the holds, after every
``stale_every``-th row, a row with fresh swivel, length and load-cell readings but the AHRS
values of the previous row is inserted (no fresh AHRS sample); in the transit the AHRS
repeats every second value. ``nan_fraction`` of the ``l_i``, ``tau_i`` and ``yaw`` cells
become NaN (in the holds too, the returned hold log gets the same NaN).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from cdpr_pin.experiments.logs import MeasurementLog

DEG = math.pi / 180.0


def _cols(log: MeasurementLog) -> dict[str, np.ndarray]:
    out = {"sw": log.swivel if log.swivel is not None else log.swivel_increments}
    for name, arr in (("l", log.lengths), ("tau", log.tensions), ("dl", log.length_changes)):
        if arr is not None:
            out[name] = np.asarray(arr, dtype=float)
    if log.roll_pitch is not None:
        out["rp"] = np.asarray(log.roll_pitch, dtype=float)
    if log.yaw is not None:
        out["yaw"] = np.unwrap(np.nan_to_num(np.asarray(log.yaw, dtype=float)))[:, None]
    return {k: np.array(v, dtype=float).reshape(log.n_samples, -1) for k, v in out.items()}


def _ramp(a: dict, b: dict, count: int, sway: float, rng: np.random.Generator,
          smooth: bool = False) -> dict:  # fmt: skip
    """``count`` transit rows from readings ``a`` to ``b`` (dicts of (k,) arrays); linear,
    or ``smooth`` (a cosine: starts and stops at rest)."""
    u = (np.arange(1, count + 1) / (count + 1))[:, None]
    if smooth:
        u = 0.5 * (1.0 - np.cos(np.pi * u))
    noise = {"sw": 0.16 * DEG, "l": 2e-5, "tau": 1.0, "rp": 0.4 * DEG, "yaw": 1.0 * DEG}
    out = {}
    for k in a:
        out[k] = a[k] + u * (b[k] - a[k])
        if k in noise:
            out[k] = out[k] + rng.normal(0.0, noise[k], out[k].shape)
    if "rp" in out:
        out["rp"] = out["rp"] + sway * np.sin(np.pi * u) * rng.choice([-1.0, 1.0], 2)
    if "dl" in out:
        out["dl"] = np.broadcast_to(a["dl"], out["dl"].shape).copy()
    return out


def _stale_rows(rows: dict, every: int, rng: np.random.Generator) -> tuple[dict, np.ndarray]:
    """The hold rows with a stale-AHRS row after every ``every``-th one; (rows, is_original)."""
    n = len(rows["sw"])
    take, original = [], []
    for i in range(n):
        take.append(i)
        original.append(True)
        if every and (i + 1) % every == 0:
            take.append(i)
            original.append(False)
    idx = np.array(take)
    out = {k: v[idx].copy() for k, v in rows.items()}
    new = ~np.array(original)
    out["sw"][new] += rng.normal(0.0, 0.16 * DEG, out["sw"][new].shape)
    if "tau" in out:
        out["tau"][new] += rng.normal(0.0, 1.0, out["tau"][new].shape)
    return out, np.array(original)


def continuous_log(holds: MeasurementLog, seed: int = 0, transit_s: float = 3.0,
                   rate: float = 10.0, sway: float = 2.0 * DEG, stale_every: int = 2,
                   nan_fraction: float = 0.03, jitter: float = 0.2,
                   lead_in_s: float = 0.0, smooth: bool = False,
                   ) -> tuple[MeasurementLog, MeasurementLog, np.ndarray]:  # fmt: skip
    """(continuous log, the hold log with the same NaN, rows of the continuous log that are
    the hold log's rows) (module docstring). ``jitter``: time stamps moved by up to this
    fraction of the period; ``lead_in_s``: a transit before the first hold; ``smooth``:
    transits that start and stop at rest (cosine), else at constant speed."""
    rng = np.random.default_rng(seed)
    cols = _cols(holds)
    if nan_fraction > 0:
        for k in ("l", "tau", "yaw"):
            if k in cols:
                cols[k][rng.random(cols[k].shape) < nan_fraction] = np.nan
    segs = holds.segments
    t_all = np.asarray(holds.t, dtype=float)
    pieces, times, original, in_hold = [], [], [], []
    count = round(transit_s * rate)
    if lead_in_s > 0:
        first = {k: v[segs[0][0]] for k, v in cols.items()}
        start = {k: v.copy() for k, v in first.items()}
        for k, step in (("l", 0.05), ("sw", 5 * DEG), ("dl", 0.0)):
            if k in start:
                start[k] = start[k] + step
        m = round(lead_in_s * rate)
        lead = _ramp(start, first, m - 1, sway, rng)
        pieces.append({k: np.vstack([start[k][None], lead[k]]) for k in start})
        times.append(t_all[segs[0][0]] - (m - np.arange(m)) / rate)
        original.append(np.zeros(m, dtype=bool))
        in_hold.append(np.zeros(m, dtype=bool))
    for j, rows in enumerate(segs):
        hold, orig = _stale_rows({k: v[rows] for k, v in cols.items()}, stale_every, rng)
        th = t_all[rows]
        step = np.diff(th).min() if len(th) > 1 else 1.0 / rate
        idx = np.cumsum(orig) - 1  # the original row each row follows
        hold_t = th[idx] + np.where(orig, 0.0, 0.5 * step)
        pieces.append(hold)
        times.append(hold_t)
        original.append(orig)
        in_hold.append(np.ones(len(orig), dtype=bool))
        if j + 1 < len(segs):
            nxt = segs[j + 1][0]
            a = {k: v[rows[-1]] for k, v in cols.items()}
            b = {k: v[nxt] for k, v in cols.items()}
            gap = t_all[nxt] - t_all[rows[-1]]
            m = max(1, min(count, int(gap * rate) - 1))
            pieces.append(_ramp(a, b, m, sway, rng, smooth))
            times.append(t_all[rows[-1]] + gap * np.arange(1, m + 1) / (m + 1))
            original.append(np.zeros(m, dtype=bool))
            in_hold.append(np.zeros(m, dtype=bool))
    table = {k: np.vstack([p[k] for p in pieces]) for k in cols}
    is_hold = np.concatenate(original)
    transit = ~np.concatenate(in_hold)
    t = np.concatenate(times)
    period = 1.0 / rate
    t = t + np.where(transit, rng.uniform(-jitter, jitter, len(t)) * period, 0.0)
    for k in ("rp", "yaw"):  # the AHRS at half the rate in the transit
        if k in table:
            idx = np.flatnonzero(transit)[1::2]
            table[k][idx] = table[k][idx - 1]
    for k in ("l", "tau", "yaw"):
        if k in table:
            extra = transit[:, None] & (rng.random(table[k].shape) < nan_fraction)
            table[k][extra] = np.nan
    log = _as_log(holds, table, t, np.zeros(len(t), dtype=int))
    hold_log = _as_log(holds, {k: v for k, v in cols.items()}, t_all, holds.segment)
    return log, hold_log, np.flatnonzero(is_hold)


def _as_log(like: MeasurementLog, table: dict, t: np.ndarray,
            segment: np.ndarray) -> MeasurementLog:  # fmt: skip
    sw = table["sw"]
    yaw = None
    if "yaw" in table:
        yaw = np.angle(np.exp(1j * table["yaw"][:, 0]))
        yaw[np.isnan(table["yaw"][:, 0])] = np.nan
    dl = table.get("dl")
    if dl is not None:
        dl = np.broadcast_to(dl[0], dl.shape).copy() if len(set(segment.tolist())) == 1 else dl
    return replace(like, t=t, segment=segment,
                   swivel=sw if like.swivel is not None else None,
                   swivel_increments=sw - sw[0] if like.swivel_increments is not None else None,
                   lengths=table.get("l"), tensions=table.get("tau"), length_changes=dl,
                   roll_pitch=table.get("rp"), yaw=yaw, line_numbers=None, source="")  # fmt: skip
