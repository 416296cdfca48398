"""Never silently wrong: is the fit consistent with the sensor model? (issue 10)

Checks at the final solution, with the standardized residuals ``t = r_w / sqrt(1 - h)``
(unit variance under the model; h the leverage, :func:`~.noise.leverages`):

1. **misfit**: ``chi2 = |r_w|^2`` (data and priors) against its degrees of freedom (rows
   minus unknowns); rejected when ``chi2 / dof`` > :data:`CHI2_RATIO_MAX` (4: residuals
   twice their stated sd on average). After the noise re-estimation the re-estimated
   channels have ``chi2_j ~ R_j`` by construction, so this catches the fixed ones;
2. **channel scale**: a channel whose sd, re-estimated (or, if held, implied by its
   residuals ``sqrt(chi2_j / R_j) sd_j``) is more than :data:`SD_RATIO_MAX` (5) times its
   sensor model's nominal sd, or than the median of its siblings (the other channels of the
   same sensor type), e.g. ``dsigma_2 residuals 12 x its sensor sd (6.1 deg against
   0.5 deg): stuck or faulty encoder?``;
3. **outliers**: readings whose standardized residual exceeds :data:`OUTLIER_Z` (8) times
   the channel's robust scale (1.4826 x the median absolute standardized residual) and whose
   residual exceeds :data:`OUTLIER_NOMINAL` (10) nominal sd: spikes, not the heavy tails of
   a real sensor. The ``dl_i`` channels have one reading per segment, too few for a robust
   scale: their scale is the larger of the fitted and the nominal sd.

4. **segments**: a segment whose chi2 per redundant row exceeds :data:`CHI2_RATIO_MAX` and
   :data:`SEGMENT_RATIO` (5) times that of the median segment is named with the channel
   contributing most (a wrong ``dl_i`` over one segment, a reused segment id).

When any check fails the data are *inconsistent*: the result is not ``ok``, its status and
a :class:`CalibrationWarning` name the most suspicious channels, and the CLI exits with
status 3. The reported sd already include the misfit scale (``scaled`` covariance). A
channel flagged by check 2 while its siblings are fine is *clearly faulty*: the calibration
re-estimates without it (``auto_exclude``), and outliers are masked and re-estimated, so
that the reported values are the best the remaining data give; the result stays flagged.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.noise import leverages, prior_cable, prior_segment
from cdpr_pin.calibration.schur import Linearization
from cdpr_pin.warnings import CdprWarning

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

CHI2_RATIO_MAX = 4.0
SD_RATIO_MAX = 5.0
OUTLIER_Z = 8.0
OUTLIER_NOMINAL = 10.0  # an outlier is also beyond 10 nominal sd of its sensor
MAD_SCALE = 1.4826
SEGMENT_RATIO = 5.0  # a segment's chi2/redundancy against the median segment
HINTS = {"swivel": "stuck or faulty encoder?",
         "lengths": "slipping cable, faulty winch encoder or wrong segment labels?",
         "length_changes": "stuck or faulty winch encoder?",
         "inclinometer": "inclinometer mount, lag or units?", "yaw": "AHRS drift or units?",
         "equilibrium": "load cells or the platform's mass and COG?"}  # fmt: skip
UNIT = {"lengths": (1e3, "mm"), "length_changes": (1e3, "mm"), "swivel": (np.degrees(1), "deg"),
        "inclinometer": (np.degrees(1), "deg"), "yaw": (np.degrees(1), "deg"),
        "equilibrium": (1.0, "N")}  # fmt: skip


class CalibrationWarning(CdprWarning):
    """The calibration data are inconsistent with the model (a channel is named)."""


@dataclass(frozen=True)
class ChannelCheck:
    """Per-channel consistency figures (one sensor channel: a row type or dl_i)."""

    name: str
    group: str
    rows: int
    sd: float  # sd used in the final fit [SI]
    nominal_sd: float  # the sensor model's value [SI]
    implied_sd: float  # sqrt(sum r^2 / redundancy) [SI]
    sd_ratio: float  # implied / nominal
    sibling_ratio: float  # implied / median implied of the same group
    max_z: float  # largest |standardized residual| / robust scale
    outliers: int  # readings beyond OUTLIER_Z
    flags: tuple[str, ...]  # "scale", "siblings", "outliers"
    worst: str = ""  # where its largest residual is (dl_i: "segment k", 0-based)


@dataclass(frozen=True)
class Consistency:
    """Outcome of the checks (module docstring)."""

    consistent: bool
    chi2: float
    dof: float
    channels: tuple[ChannelCheck, ...]
    reasons: tuple[str, ...]  # most suspicious first
    faulty: tuple[str, ...]  # channels clearly faulty (flagged while their siblings are fine)
    outlier_rows: np.ndarray  # (k, 2) (sample, row type) of the outliers

    @property
    def chi2_ratio(self) -> float:
        return self.chi2 / self.dof

    @property
    def flagged(self) -> tuple[str, ...]:
        """Names of the channels any check flags, the most suspicious first."""

        def score(c: ChannelCheck) -> float:
            return max(np.nan_to_num(c.sd_ratio), np.nan_to_num(c.sibling_ratio),
                       c.max_z / OUTLIER_Z if c.outliers else 0.0)  # fmt: skip

        bad = sorted((c for c in self.channels if c.flags), key=lambda c: -score(c))
        return tuple(c.name + (f" ({c.worst})" if c.worst else "") for c in bad)

    def to_dict(self) -> dict:
        return {"consistent": self.consistent, "chi2": self.chi2, "dof": self.dof,
                "chi2_ratio": self.chi2_ratio, "reasons": list(self.reasons),
                "flagged": list(self.flagged),
                "faulty": list(self.faulty),
                "channels": {c.name: {"rows": c.rows, "sd": c.sd, "nominal_sd": c.nominal_sd,
                                      "sd_ratio": c.sd_ratio, "max_z": c.max_z,
                                      "outliers": c.outliers, "flags": list(c.flags)}
                             for c in self.channels}}  # fmt: skip


def _robust_z(t: np.ndarray, valid: np.ndarray, r: np.ndarray, nominal: np.ndarray) -> np.ndarray:
    """|t| / robust scale per column, 0 where the reading is within OUTLIER_NOMINAL nominal
    sd (heavy tails of real sensors are not spikes)."""
    z = np.zeros_like(t)
    for j in range(t.shape[1]):
        use = valid[:, j]
        if not use.any():
            continue
        a = np.abs(t[use, j])
        scale = MAD_SCALE * float(np.median(a))
        zj = a / scale if scale > 0 else np.zeros_like(a)
        zj[np.abs(r[use, j]) <= OUTLIER_NOMINAL * nominal[j]] = 0.0
        z[use, j] = zj
    return z


def _channel(name: str, group: str, rows: int, sd: float, nominal: float, ssq: float,
             red: float, z: np.ndarray, sibling_sd: float) -> ChannelCheck:  # fmt: skip
    implied = float(np.sqrt(ssq / red)) if red > 0.5 else float("nan")
    ratio = implied / nominal if np.isfinite(implied) else float("nan")
    sib = implied / sibling_sd if sibling_sd and np.isfinite(implied) else float("nan")
    zmax = float(np.nanmax(z, initial=0.0))
    count = int(np.nansum(z > OUTLIER_Z))
    flags = tuple(f for f, on in (("scale", ratio > SD_RATIO_MAX), ("siblings", sib > SD_RATIO_MAX),
                                  ("outliers", count > 0)) if on)  # fmt: skip
    return ChannelCheck(name, group, rows, sd, nominal, implied, ratio, sib, zmax, count, flags)


def check(lin: Linearization, valid: np.ndarray, names: Sequence[str], groups: np.ndarray,
          sd: np.ndarray, nominal: np.ndarray, dof: float, dl_sd: np.ndarray | None = None,
          dl_nominal: np.ndarray | None = None, floor: ArrayLike | None = None,
          dl_floor: ArrayLike | None = None,
          segment: np.ndarray | None = None) -> Consistency:  # fmt: skip
    """Run the checks of the module docstring; ``sd``/``nominal``/``floor`` (m,) per row
    type (an implied sd below the floor counts as the floor: exact data are consistent);
    ``segment`` (N,) segment index of every sample (check 4)."""
    h, h_prior = leverages(lin)
    rw = lin.r_weighted
    t = rw / np.sqrt(np.maximum(1.0 - h, 1e-6))
    z = _robust_z(t, valid, np.nan_to_num(lin.r), nominal)
    red = np.sum(valid * (1.0 - h), axis=0)
    ssq = np.sum(valid * np.nan_to_num(lin.r) ** 2, axis=0)
    count = np.sum(valid, axis=0)
    floor = np.zeros(len(names)) if floor is None else np.asarray(floor, dtype=float)
    implied = np.maximum(np.sqrt(ssq / np.maximum(red, 1e-12)), floor)
    ssq = np.maximum(ssq, floor**2 * red)
    channels = []
    for j, (name, group) in enumerate(zip(names, groups)):
        if not count[j]:
            continue
        same = (groups == group) & (count > 0) & (np.arange(len(names)) != j)
        sib = float(np.median(implied[same] / nominal[same] * nominal[j])) if same.any() else 0.0
        channels.append(_channel(name, group, int(count[j]), float(sd[j]), float(nominal[j]),
                                 ssq[j], red[j], z[:, j], sib))  # fmt: skip
    channels += _prior_channels(lin, h_prior, dl_sd, dl_nominal, dl_floor)
    chi2 = 2.0 * lin.cost
    reasons, faulty = _reasons(channels, chi2, dof)
    seg_channels, seg_reasons = _segments(segment, rw, valid, h, names)
    channels += seg_channels
    reasons = seg_reasons + reasons
    rows = np.argwhere(valid & (z > OUTLIER_Z))
    return Consistency(not reasons, chi2, dof, tuple(channels), tuple(reasons), tuple(faulty),
                       rows)  # fmt: skip


def _segments(segment: np.ndarray | None, rw: np.ndarray, valid: np.ndarray, h: np.ndarray,
              names: Sequence[str]) -> tuple[list[ChannelCheck], list[str]]:  # fmt: skip
    """Check 4: segments whose chi2 / redundancy exceeds CHI2_RATIO_MAX and SEGMENT_RATIO
    times the median over the segments, with the channel that contributes most."""
    if segment is None or int(segment.max(initial=0)) < 2:
        return [], []
    S = int(segment.max()) + 1
    q = valid * np.nan_to_num(rw) ** 2
    r = valid * (1.0 - h)
    chi2 = np.array([np.bincount(segment, q[:, j], S) for j in range(q.shape[1])]).T  # (S, m)
    red = np.bincount(segment, r.sum(1), S)
    ratio = chi2.sum(1) / np.maximum(red, 1e-12)
    typical = float(np.median(ratio[red > 1]))
    out, reasons = [], []
    for k in np.flatnonzero((ratio > CHI2_RATIO_MAX) & (ratio > SEGMENT_RATIO * typical)):
        worst = names[int(np.argmax(chi2[k]))]
        flags = ("segment",)
        out.append(
            ChannelCheck(
                f"segment {k}",
                "segment",
                int(valid[segment == k].any(1).sum()),
                float("nan"),
                float("nan"),
                float("nan"),
                float(ratio[k]),
                float(ratio[k] / typical),
                0.0,
                0,
                flags,
                f"mostly {worst}",
            )
        )
        reasons.append((ratio[k], f"segment {k} (0-based): chi2/redundancy {ratio[k]:.3g} "
                                  f"against {typical:.3g} in a typical segment, mostly {worst}: "
                                  "wrong dl_i or segment label, a slipping cable?"))  # fmt: skip
    reasons.sort(key=lambda x: -x[0])
    return out, [t for _, t in reasons]


def _prior_channels(lin: Linearization, h_prior: np.ndarray, dl_sd: np.ndarray | None,
                    dl_nominal: np.ndarray | None,
                    dl_floor: ArrayLike | None = None) -> list[ChannelCheck]:  # fmt: skip
    """dl_i channels: the segment-change priors (outliers against the nominal sd)."""
    res, _, pw, names = lin.prior
    if dl_sd is None or not len(names):
        return []
    cable = np.array([prior_cable(nm) if nm.startswith("dl_") else -1 for nm in names])
    segment = np.array([prior_segment(nm) if nm.startswith("dl_") else -1 for nm in names])
    r_unw = np.where(cable >= 0, res / np.where(pw > 0, pw, 1.0), 0.0)
    n = len(dl_sd)
    red = np.array([np.sum(1.0 - h_prior[cable == i]) for i in range(n)])
    fl = np.zeros(n) if dl_floor is None else np.asarray(dl_floor, dtype=float)
    ssq = np.array([np.sum(r_unw[cable == i] ** 2) for i in range(n)])
    ssq = np.maximum(ssq, fl**2 * red)
    implied = np.sqrt(ssq / np.maximum(red, 1e-12)) / dl_nominal
    out = []
    for i in range(n):
        rows = cable == i
        if not rows.any():
            continue
        others = np.delete(implied, i)
        others = others[np.isfinite(others) & (np.delete(red, i) > 0.5)]
        sib = float(np.median(others) * dl_nominal[i]) if len(others) else 0.0
        r_i = np.abs(r_unw[rows])
        z = r_i / max(float(dl_sd[i]), float(dl_nominal[i]))  # one reading per segment
        z[r_i <= OUTLIER_NOMINAL * dl_nominal[i]] = 0.0
        worst = int(segment[rows][np.argmax(r_i)])
        out.append(replace(_channel(f"dl_{i + 1}", "length_changes", int(rows.sum()),
                                    float(dl_sd[i]), float(dl_nominal[i]), ssq[i], red[i], z,
                                    sib), worst=f"segment {worst}"))  # fmt: skip
    return out


def _fmt(value: float, group: str) -> str:
    scale, unit = UNIT.get(group, (1.0, ""))
    return f"{value * scale:.3g} {unit}".strip()


def _reasons(
    channels: Sequence[ChannelCheck], chi2: float, dof: float
) -> tuple[list[str], list[str]]:
    reasons, faulty = [], []
    by_group: dict[str, list[ChannelCheck]] = {}
    for c in channels:
        by_group.setdefault(c.group, []).append(c)
    scored = []
    for c in channels:
        if "scale" in c.flags or "siblings" in c.flags:
            ratio = max(np.nan_to_num(c.sd_ratio), np.nan_to_num(c.sibling_ratio))
            where = f", largest in {c.worst}" if c.worst else ""
            text = (
                f"{c.name} residuals {ratio:.3g} x its sensor sd ({_fmt(c.implied_sd, c.group)}"
                f" against {_fmt(c.nominal_sd, c.group)}{where}): {HINTS[c.group]}"
            )
            scored.append((ratio, text))
            siblings = by_group[c.group]
            bad = [s for s in siblings if "scale" in s.flags or "siblings" in s.flags]
            if len(siblings) > 1 and 2 * len(bad) < len(siblings) + 1 and "siblings" in c.flags:
                faulty.append(c.name)
        if "outliers" in c.flags:
            where = f" in {c.worst}" if c.worst else ""
            text = (f"{c.name}: {c.outliers} readings beyond {OUTLIER_Z:g} robust sd (up to "
                    f"{c.max_z:.3g}{where}): spikes or glitches?")  # fmt: skip
            scored.append((c.max_z / OUTLIER_Z, text))
    if chi2 / dof > CHI2_RATIO_MAX:
        scored.append(
            (
                chi2 / dof,
                f"misfit chi2/dof = {chi2 / dof:.3g} (> {CHI2_RATIO_MAX:g}): "
                "the sensor model's sd are too small for these data",
            )
        )
    scored.sort(key=lambda s: -s[0])
    reasons = [text for _, text in scored]
    return reasons, faulty
