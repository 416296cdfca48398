"""Uncertainty of the globals that accounts for the misfit scale and serial correlation.

With the poses profiled out, sample k contributes the score ``u_k = B~_k^T r_k`` (weighted
rows) and the information ``B~_k^T B~_k``; their sums (plus the priors) are b and S.

* ``naive``: ``S^-1`` (the noise model taken at face value);
* ``scaled``: ``S^-1 chi2 / dof`` (the misfit scale);
* ``sandwich``: ``S^-1 M S^-1``, ``M = c sum_b U_b U_b^T``, ``U_b = sum_(k in b) u_k`` over
  contiguous time blocks b inside gap-free runs, ``c = n_b / (n_b - 1)``; valid for serial
  correlation shorter than a block, whose length is 3 x the largest integrated
  autocorrelation time of the influence series ``S^-1 u_k`` (:func:`block_length`);
* ``jackknife``: the linearized delete-one-block jackknife over independent blocks
  (episodes or segments when there are at least :data:`MIN_BLOCKS`, else time blocks that
  cut the log in :data:`TIME_BLOCKS` parts): deleting block b moves the globals by
  ``-(S - S_b)^-1 U_b`` (one Newton step of the profiled problem; no refit), and
  ``cov = (B - 1) / B sum_b (d_b - mean)(d_b - mean)^T``. It sees errors that are
  correlated over a whole episode (model errors that change with the way the platform
  swings), which no within-block estimate can;
* ``cluster``: the same with the bias-reduced shifts (:func:`linearized_jackknife`), for
  reference: the jackknife over-weights a block that alone determines some direction (on
  the thesis robot deleting the segment where l0 is defined can move l0 by 4-5 naive sd),
  so it is conservative with unbalanced blocks.

The reported sd is, per parameter, the largest of the scaled, sandwich and jackknife sd's
(with the correlations of ``naive``): never overconfident about the misfit or the serial
correlation. ``n_eff = N var_naive / var_reported`` is the effective sample size.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.noise import inverse_or_pinv
from cdpr_pin.calibration.schur import Linearization, scatter_square

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from cdpr_pin.calibration.data import CalibrationData

MIN_BLOCKS = 5
TIME_BLOCKS = 8
BLOCK_FACTOR = 3.0


@dataclass(frozen=True)
class Covariances:
    """Covariances (G, G) of the globals and the resampling blocks used."""

    naive: np.ndarray
    scaled: np.ndarray
    sandwich: np.ndarray
    jackknife: np.ndarray
    cluster: np.ndarray  # bias-reduced cluster covariance over the jackknife blocks
    reported: np.ndarray
    n_blocks: int
    block_kind: str  # "given", "segments" or "time"
    sandwich_block_s: float
    chi2: float
    dof: float

    def std(self, kind: str = "reported") -> np.ndarray:
        return np.sqrt(np.abs(np.diag(getattr(self, kind))))


def time_blocks(t: ArrayLike, run: np.ndarray, count: int = TIME_BLOCKS,
                length: float | None = None) -> np.ndarray:  # fmt: skip
    """(N,) labels of consecutive time blocks (``length`` [s], default the log's span /
    ``count``) that never straddle a run boundary."""
    t = np.asarray(t, dtype=float)
    if length is None:
        span = float(t[-1] - t[0]) if len(t) > 1 else 1.0
        length = max(span / count, 1e-9)
    labels = np.zeros(len(t), dtype=int)
    lab, start = 0, t[0] if len(t) else 0.0
    for k in range(1, len(t)):
        if run[k] != run[k - 1] or t[k] - start >= length - 1e-12:
            lab += 1
            start = t[k]
        labels[k] = lab
    return labels


def resampling_blocks(
    data: CalibrationData, given: ArrayLike | None = None
) -> tuple[np.ndarray, str]:
    """Labels of the jackknife blocks and their kind (module docstring)."""
    if given is not None:
        given = np.asarray(given)
        if given.shape != (data.n_samples,):
            from cdpr_pin.exceptions import ConfigurationError

            raise ConfigurationError(
                f"blocks: expected {data.n_samples} labels (one per row), got {given.shape}"
            )
        return np.unique(given, return_inverse=True)[1], "given"
    if data.n_segments >= MIN_BLOCKS:
        return data.segment, "segments"
    return time_blocks(data.t, data.run), "time"


def _block_sums(
    lin: Linearization, labels: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    u = lin.scores()
    ids, inv = np.unique(labels, return_inverse=True)
    return u, ids, inv


def block_scores(lin: Linearization, labels: np.ndarray) -> np.ndarray:
    """(B, G) summed scores U_b of every block."""
    u, ids, inv = _block_sums(lin, labels)
    side = lin.size + 1
    idx = inv[:, None] * side + lin.columns
    flat = np.bincount(idx.ravel(), weights=u.ravel(), minlength=len(ids) * side)
    return flat.reshape(len(ids), side)[:, : lin.size]


def sandwich(lin: Linearization, labels: np.ndarray, S_inv: np.ndarray) -> np.ndarray:
    U = block_scores(lin, labels)
    nb = len(U)
    U = U - U.mean(0)
    M = U.T @ U * nb / max(nb - 1, 1)
    return S_inv @ M @ S_inv


def linearized_jackknife(lin: Linearization, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                            np.ndarray]:  # fmt: skip
    """Delete-one-block jackknife (G, G), its bias-reduced cluster variant (G, G) and the
    jackknife shifts (B, G).

    With ``K_b = S^-1/2 S_b S^-1/2`` (the block's share of the information, eigenvalues in
    [0, 1]), deleting block b moves the globals by ``-S^-1/2 (I - K_b)^-1 S^-1/2 U_b``
    (jackknife, one Newton step of the profiled problem, validated against refits); the
    bias-reduced linearization (Bell and McCaffrey's CR2) uses ``(I - K_b)^-1/2``: a block
    that alone determines some direction (e.g. the segment where l0 is defined) no longer
    dominates the variance, while blocks of equal weight give the jackknife's value."""
    _, ids, inv = _block_sums(lin, labels)
    G = lin.size
    Bt = lin.B_reduced
    U = block_scores(lin, labels)
    lam, V = np.linalg.eigh(lin.S)
    lam = np.maximum(lam, lam.max() * 1e-14 if len(lam) else 1.0)
    half = (V / np.sqrt(lam)) @ V.T  # S^-1/2
    jk, cr2 = [], []
    for b in range(len(ids)):
        rows = inv == b
        Sb = scatter_square(np.swapaxes(Bt[rows], 1, 2) @ Bt[rows], lin.columns[rows], G)
        mu, W = np.linalg.eigh(half @ Sb @ half)
        mu = np.clip(mu, 0.0, 1.0 - 1e-9)
        y = W.T @ (half @ U[b])
        jk.append(-half @ (W @ (y / (1.0 - mu))))
        cr2.append(-half @ (W @ (y / np.sqrt(1.0 - mu))))
    jk, cr2 = np.array(jk), np.array(cr2)
    B = len(jk)
    d = jk - jk.mean(0)
    c = cr2 - cr2.mean(0)
    return (B - 1) / B * d.T @ d, (B - 1) / B * c.T @ c, jk


def autocorrelation_time(x: ArrayLike, max_lag: int | None = None) -> float:
    """Integrated autocorrelation time [samples] (Geyer's initial positive sequence)."""
    x = np.asarray(x, dtype=float) - np.mean(x)
    n = len(x)
    if n < 4 or not np.any(x):
        return 1.0
    max_lag = max_lag or n // 4
    f = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[: max_lag + 1]
    acf /= acf[0]
    tau = 1.0
    for k in range(1, max_lag - 1, 2):
        pair = acf[k] + acf[k + 1]
        if pair <= 0:
            break
        tau += 2 * pair
    return tau


def block_length(lin: Linearization, data: CalibrationData, S_inv: np.ndarray,
                 factor: float = BLOCK_FACTOR, minimum: float = 0.5) -> float:  # fmt: skip
    """Sandwich block length [s]: ``factor`` x the largest integrated autocorrelation time of
    the influence series of the common globals, per run (pooled), at least ``minimum``."""
    u = lin.scores()
    Gc = lin.columns.shape[1]
    common = lin.columns[0, :Gc]
    common = common[common < lin.size]
    infl = u[:, : len(common)] @ S_inv[np.ix_(common, common)]
    steps = np.diff(data.t)[data.run[1:] == data.run[:-1]]
    dt = float(np.median(steps)) if len(steps) else 1.0
    longest = max((np.sum(data.run == r) for r in np.unique(data.run)), default=1)
    if longest < 8:
        return minimum
    taus = [autocorrelation_time(infl[:, j]) for j in range(infl.shape[1])]
    return max(minimum, factor * float(max(taus, default=1.0)) * dt)


def degrees_of_freedom(lin: Linearization, valid: np.ndarray) -> float:
    """Rows (data + prior) minus unknowns (6 per sample with data, globals)."""
    rows = float(np.sum(valid)) + len(lin.prior[0])
    poses = 6.0 * float(np.sum(np.any(valid, axis=1)))
    return max(rows - poses - lin.size, 1.0)


def covariances(lin: Linearization, data: CalibrationData, valid: np.ndarray,
                blocks: ArrayLike | None = None) -> Covariances:  # fmt: skip
    """Every covariance of the module docstring at the final linearization."""
    S_inv = inverse_or_pinv(lin.S)
    chi2 = 2.0 * lin.cost
    dof = degrees_of_freedom(lin, valid)
    scaled = S_inv * max(chi2 / dof, 1e-300)
    L = block_length(lin, data, S_inv)
    sw = sandwich(lin, time_blocks(data.t, data.run, length=L), S_inv)
    labels, kind = resampling_blocks(data, blocks)
    nb = len(np.unique(labels))
    zero = np.zeros_like(S_inv)
    jk, cl, _ = linearized_jackknife(lin, labels) if nb >= 2 else (zero, zero, None)
    d_naive = np.sqrt(np.abs(np.diag(S_inv)))
    sd = np.sqrt(np.maximum.reduce([np.diag(scaled), np.abs(np.diag(sw)), np.diag(jk)]))
    corr = S_inv / np.outer(d_naive, d_naive) if np.all(d_naive > 0) else np.eye(len(d_naive))
    return Covariances(S_inv, scaled, sw, jk, cl, corr * np.outer(sd, sd), nb, kind, L, chi2,
                       dof)  # fmt: skip


def effective_sample_size(cov: Covariances, n_samples: int) -> np.ndarray:
    """(G,) ``N var_naive / var_reported``."""
    return n_samples * np.diag(cov.naive) / np.maximum(np.diag(cov.reported), 1e-300)
