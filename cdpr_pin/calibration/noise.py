"""Variance components of the sensor channels, re-estimated from the residuals.

After a weighted solve, the simplified Foerstner/Helmert estimator gives per variance group
j (one or several row types sharing one sd)

    sd_j^2 = sum_(k, rows of j) r^2 / R_j,     R_j = sum_(k, rows of j) (1 - h)

with r the unweighted residuals and h the leverage (diagonal of the hat matrix) of a row.
With the poses eliminated, for row i of sample k (weighted rows a, b~ of A_k, B~_k):

    h = a^T H_k^-1 a + b~^T (S^-1)_(cols_k) b~,        prior rows: h = w^2 (S^-1)_cc .

``R_j`` is the redundancy of the group: how many of its rows are not absorbed by the poses
and the globals. Solve and re-estimate alternate until every sd changes by less than 2 %.

Redundancy safeguard: a group is re-estimated only when its redundancy fraction
``R_j / n_j`` is at least :data:`MIN_REDUNDANCY` (0.2) and ``R_j >= 2`` (length rows: 0.01
and 50 rows, :data:`MIN_REDUNDANCY_GROUP`). On a swinging
UACDPR the inclinometer rows are almost the only information on two pose directions
(fraction 0.01-0.03 on the IRMA4U free swings): their sd is not estimable from such a log,
and re-estimating it anyway runs away (the poses absorb the length and swivel model errors
into the inclinometer). Such a group keeps its start value and is reported "not estimable
from this log".

Ceiling: a re-estimated sd never exceeds ``ceiling`` (the calibration passes
:data:`~.consistency.SD_RATIO_MAX` times the sensor model's nominal sd, the level at which the
consistency check rejects the channel anyway). A faulty channel (a stuck encoder) would
otherwise lose its weight round after round while the fit wanders off, and the rounds would
run to their limit (60 s instead of 10 s on a stuck winch encoder).

Pooling: the channels of a sensor group in :data:`POOLED_GROUPS` (the swivel encoders, one
make) share one component ``sum r^2 / sum R`` while every one of them is estimable and below
its ceiling; a channel beyond it (a faulty encoder) keeps the per-channel components, so that
the consistency check can name it. On the IRMA4U free swings per-encoder components
(0.13-0.21 deg) absorb per-cable model error and move l0 along its weak direction by 6 mm.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.schur import Linearization

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

MIN_REDUNDANCY = 0.2
#: per sensor group: the length rows are a model (constant length, stretch) whose
#: information enters through l0; on a robot whose lengths fix the pose their redundancy
#: fraction is small (0.01-0.05 on the thesis robot) but hundreds of rows are redundant
MIN_REDUNDANCY_GROUP = {"lengths": 0.01}
MIN_REDUNDANT_ROWS = 2.0
MIN_REDUNDANT_ROWS_GROUP = {"lengths": 50.0}
#: sensor groups whose channels are pooled into one variance component when they are all
#: plausible (module docstring): the swivel encoders of a robot are one make
POOLED_GROUPS = ("swivel",)
TOLERANCE = 0.02  # relative change of every sd that ends the rounds
MAX_ROUNDS = 8


def default_groups(names: Sequence[str], groups: Sequence[str]) -> np.ndarray:
    """(m,) variance-group label of each row type: one per length and swivel channel, one
    shared by roll and pitch, one for yaw, one each for the equilibrium forces and moments."""
    labels, out = {}, []
    for name, group in zip(names, groups):
        key = {"inclinometer": "roll_pitch"}.get(group, name)
        if group == "equilibrium":
            key = name.split("_")[0]
        out.append(labels.setdefault(key, len(labels)))
    return np.array(out)


def inverse_or_pinv(S: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.inv(S)
    except np.linalg.LinAlgError:
        return np.linalg.pinv(S)


def leverages(lin: Linearization, S_inv: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Leverages (N, m) of the data rows and (k,) of the prior rows."""
    S_inv = inverse_or_pinv(lin.S) if S_inv is None else S_inv
    A = lin.A
    h_pose = np.einsum("kmi,kij,kmj->km", A, lin.H_inv, A)
    G = lin.size
    ext = np.zeros((G + 1, G + 1))
    ext[:G, :G] = S_inv
    cols = lin.columns
    Sk = ext[cols[:, :, None], cols[:, None, :]]  # (N, q, q)
    Bt = lin.B_reduced
    h_glob = np.einsum("kmi,kij,kmj->km", Bt, Sk, Bt)
    _, pcols, pw, _ = lin.prior
    h_prior = pw * pw * np.diag(S_inv)[pcols] if len(pcols) else np.zeros(0)
    return np.clip(h_pose + h_glob, 0.0, 1.0), np.clip(h_prior, 0.0, 1.0)


@dataclass(frozen=True)
class Update:
    """One re-estimation: new sd (m,), redundancy fractions (m,), estimable flags (m,), and
    the same for the segment-change prior channels (n,) (empty without them)."""

    sd: np.ndarray
    redundancy: np.ndarray
    estimable: np.ndarray
    dl_sd: np.ndarray
    dl_redundancy: np.ndarray
    dl_estimable: np.ndarray


def prior_cable(name: str) -> int:
    """Cable index (0-based) of a segment-change prior row ``dl_<i>[s<k>]``."""
    return int(name[3:].split("[")[0]) - 1


def prior_segment(name: str) -> int:
    """Segment index (0-based, order of first appearance) of a prior row ``dl_<i>[s<k>]``."""
    return int(name.split("[s")[1].rstrip("]"))


def _group_sums(values: np.ndarray, labels: np.ndarray, size: int) -> np.ndarray:
    return np.bincount(labels, weights=values, minlength=size)


def reestimate(
    lin: Linearization,
    valid: np.ndarray,
    sd: np.ndarray,
    floor: np.ndarray,
    estimate: np.ndarray,
    groups: np.ndarray,
    dl_sd: np.ndarray | None = None,
    dl_floor: np.ndarray | None = None,
    dl_estimate: np.ndarray | bool | None = None,
    n_cables: int = 0,
    sensor_groups: Sequence[str] | np.ndarray | None = None,
    ceiling: np.ndarray | None = None,
    dl_ceiling: np.ndarray | None = None,
) -> Update:
    """New sd's (module docstring); groups whose flag ``estimate`` is False, or that are not
    redundant enough, keep their sd. ``sensor_groups`` (m,) sensor group names set the
    thresholds (:data:`MIN_REDUNDANCY_GROUP`); ``ceiling`` (m,) / ``dl_ceiling`` (n,) cap the
    new sd's (module docstring)."""
    h, h_prior = leverages(lin)
    mask = valid.astype(float)
    red_rows = np.sum(mask * (1.0 - h), axis=0)
    ssq_rows = np.sum(mask * np.nan_to_num(lin.r) ** 2, axis=0)
    count_rows = np.sum(mask, axis=0)
    G = int(groups.max()) + 1
    red, ssq, count = (_group_sums(v, groups, G) for v in (red_rows, ssq_rows, count_rows))
    new_g = np.sqrt(ssq / np.maximum(red, 1e-12))
    frac_g = red / np.maximum(count, 1e-12)
    kind = np.array(["" for _ in range(G)], dtype=object)
    if sensor_groups is not None:
        kind[groups] = np.asarray(sensor_groups, dtype=object)
    min_frac = np.array([MIN_REDUNDANCY_GROUP.get(k, MIN_REDUNDANCY) for k in kind])
    min_rows = np.array([MIN_REDUNDANT_ROWS_GROUP.get(k, MIN_REDUNDANT_ROWS) for k in kind])
    ok_g = (frac_g >= min_frac) & (red >= min_rows)
    ok = ok_g[groups]
    if sensor_groups is not None:
        new_g = _pooled(new_g, ok_g, red, ssq, groups, np.asarray(sensor_groups), estimate,
                        ceiling)  # fmt: skip
    new = np.where(ok & estimate, np.maximum(new_g[groups], floor), sd)
    if ceiling is not None:
        new = np.minimum(new, np.maximum(ceiling, sd))
    dl_new, dl_frac, dl_ok = _reestimate_prior(lin, h_prior, dl_sd, dl_floor, dl_estimate,
                                               n_cables)  # fmt: skip
    if dl_ceiling is not None and len(dl_new) == len(dl_ceiling):
        dl_new = np.minimum(dl_new, np.maximum(dl_ceiling, dl_sd))
    return Update(new, frac_g[groups], ok, dl_new, dl_frac, dl_ok)


def _pooled(new_g: np.ndarray, ok_g: np.ndarray, red: np.ndarray, ssq: np.ndarray,
            groups: np.ndarray, sensor_groups: np.ndarray, estimate: np.ndarray,
            ceiling: np.ndarray | None) -> np.ndarray:  # fmt: skip
    """Per-group sd's with the channels of each :data:`POOLED_GROUPS` sensor group pooled
    when all of them are estimated, estimable and below their ceiling (module docstring)."""
    out = new_g.copy()
    for kind in POOLED_GROUPS:
        rows = sensor_groups == kind
        members = np.unique(groups[rows])
        if len(members) < 2 or not (np.all(ok_g[members]) and np.all(estimate[rows])):
            continue
        if ceiling is not None and np.any(new_g[groups[rows]] > ceiling[rows]):
            continue
        out[members] = np.sqrt(ssq[members].sum() / max(red[members].sum(), 1e-12))
    return out


def _reestimate_prior(lin: Linearization, h_prior: np.ndarray, sd: np.ndarray | None,
                      floor: np.ndarray | None, estimate: np.ndarray | bool | None,
                      n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    if sd is None or not n:
        return np.zeros(0), np.zeros(0), np.zeros(0, dtype=bool)
    res, _, pw, names = lin.prior
    is_dl = np.array([nm.startswith("dl_") for nm in names], dtype=bool)
    if not is_dl.any():
        return np.asarray(sd, float), np.zeros(n), np.zeros(n, dtype=bool)
    cable = np.array([prior_cable(nm) for nm, d in zip(names, is_dl) if d])
    r_unw = res[is_dl] / pw[is_dl]
    red = np.bincount(cable, weights=1.0 - h_prior[is_dl], minlength=n)
    ssq = np.bincount(cable, weights=r_unw**2, minlength=n)
    count = np.bincount(cable, minlength=n).astype(float)
    frac = red / np.maximum(count, 1e-12)
    ok = (frac >= MIN_REDUNDANCY) & (red >= MIN_REDUNDANT_ROWS)
    new = np.where(ok & estimate, np.maximum(np.sqrt(ssq / np.maximum(red, 1e-12)), floor), sd)
    return new, frac, ok


def relative_change(old: ArrayLike, new: ArrayLike) -> float:
    old, new = np.asarray(old, float), np.asarray(new, float)
    if not len(old):
        return 0.0
    use = np.isfinite(old) & np.isfinite(new) & (old > 0)
    return float(np.max(np.abs(np.log(new[use] / old[use])), initial=0.0))
