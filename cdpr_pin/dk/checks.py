"""Checks that keep a direct-kinematics answer from being silently wrong (one sample or a batch:
arrays may carry leading sample axes).

All checks use the weighted Jacobian ``J`` (m, k) at the solution and its Gram matrix
``A = J^T J = V diag(lam) V^T`` (eigenvalues ascending, ``s_i = sqrt(lam_i)`` the singular
values of ``J``):

* **singular**: condition number ``s_max / s_min`` above ``near_singular`` (1e4).
* **consistency** (over-determined sets, ``dof = m - k > 0``): the normalized cost
  ``chi2 = ||r_w||^2`` is chi-square with ``dof`` degrees of freedom when the model and the
  sensor standard deviations are right. The data are rejected when ``P(chi2_dof > chi2) <
  consistency_alpha`` (1e-6) or when one channel's standardized residual ``|r_w,i| /
  sqrt(1 - h_ii)`` (``h`` the hat matrix ``J A^-1 J^T``, unit variance under the model)
  exceeds ``channel_sd`` (5 sd); the status names the most suspicious channel. The estimate's
  ``std`` is then multiplied by ``sqrt(chi2 / dof)``. The linearized residual ``r_w = P e`` is a
  projection (``P = I - h``, ``P r_w = r_w``), so ``|r_w,i| = |(P e_i) . r_w| <= sqrt(1 - h_ii)
  ||r_w||``: every ``|z_i| <= sqrt(chi2)``, and data with ``chi2 <= channel_sd^2`` (and below the
  chi-square threshold) pass without computing ``h`` (:func:`consistent_by_norm`).
* **ambiguity**: the solution is not locally unique in practice when (a) an angle's sd exceeds
  ``max_angle_sd`` (7 deg) or a position's exceeds ``max_position_sd`` (0.05 m): about half
  the trust-region step, so that the estimate's 2-sd region fits in one step, or (b)
  another solution is predicted along the weakest direction ``v`` (``u = J v / s_min``) within
  the trust region (``max_step``) or within ``root_sd`` (3) standard deviations. (b) uses the
  quadratic model of the residual along ``v``, ``f(t) = u . r_w(x + t v) ~ s_min t + c t^2 /
  2``, whose second root is at ``|t*| = 2 s_min / |c|`` (``t* s_min`` in sd); the curvature
  ``c = u . (J_w(x + eps v) - J_w(x)) v / eps`` comes from one extra evaluation at ``eps`` =
  a tenth of the trust-region step ``delta`` along ``v``. Flagged when ``|t*| <= delta`` or
  ``|t*| s_min <= root_sd``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.lapack import dsyev as _syev
from scipy.stats import chi2 as _chi2

from cdpr_pin.dk import small

if TYPE_CHECKING:
    from cdpr_pin.dk.options import SolverOptions


__all__ = [
    "ambiguity_reason",
    "chi2_threshold",
    "consistency_reason",
    "consistent_by_norm",
    "covariance",
    "probe_step",
    "root_distance",
    "spectral",
    "spectral_one",
    "standardized",
    "standardized_cov",
    "standardized_one",
    "weakest",
]


@lru_cache(maxsize=64)
def chi2_threshold(dof: int, alpha: float) -> float:
    """``chi2`` above which data with ``dof`` degrees of freedom are rejected at level alpha."""
    return float(_chi2.isf(alpha, dof)) if dof > 0 else math.inf


def spectral(
    A: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Eigen-decomposition of the Gram matrix ``A = J^T J`` (..., k, k): ``(lam, V, std)``
    with ``lam`` ascending (clipped at 0), ``V`` the eigenvectors (columns) and ``std`` the
    first-order standard deviations ``sqrt(diag(A^-1))`` (inf where singular)."""
    lam, V = np.linalg.eigh(A)
    lam = np.maximum(lam, 0.0)
    with np.errstate(divide="ignore"):
        inv = np.where(lam > lam[..., -1:] * 1e-24, 1.0 / lam, np.inf)
    std = np.sqrt(np.einsum("...ij,...j->...i", V * V, inv))
    return lam, V, std


def covariance(A: NDArray[np.float64]) -> tuple[np.ndarray, np.ndarray]:
    """``(A^-1, bound)`` for Gram matrices A (N, k, k): the inverse (inf where singular) and the
    upper bound ``sqrt(tr(A) tr(A^-1)) >= cond(J)`` of the condition number."""
    inv = small.inverse(A)  # component-wise (a LAPACK call per sample costs more)
    bound = np.sqrt(np.abs(np.einsum("nkk->n", A) * np.einsum("nkk->n", inv)))
    return inv, np.where(np.isfinite(bound), bound, np.inf)


def weakest(cov: NDArray[np.float64], iterations: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """``(s_min, v)``: smallest singular value of J and its right singular vector (N,), (N, k),
    by power iteration on ``cov = (J^T J)^-1`` (largest eigenvalue ``1 / s_min^2``)."""
    v = np.ones(cov.shape[:-1]) / math.sqrt(cov.shape[-1])
    v += 1e-3 * np.arange(cov.shape[-1])  # avoid a start orthogonal to the answer
    for _ in range(iterations):
        v = np.einsum("nij,nj->ni", cov, v)
        v /= np.linalg.norm(v, axis=-1, keepdims=True)
    rayleigh = np.einsum("ni,nij,nj->n", v, cov, v)
    with np.errstate(divide="ignore", invalid="ignore"):
        return 1.0 / np.sqrt(rayleigh), v


def standardized_cov(
    J: NDArray[np.float64], rw: NDArray[np.float64], cov: NDArray[np.float64]
) -> NDArray[np.float64]:
    """:func:`standardized` from ``cov = (J^T J)^-1``: ``h_ii = J_i cov J_i^T``."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # singular: inf cov
        one_minus_h = 1.0 - ((J @ cov) * J).sum(-1)
        return np.where(one_minus_h > 1e-10, rw / np.sqrt(np.abs(one_minus_h)), 0.0)


def standardized(
    J: NDArray[np.float64],
    rw: NDArray[np.float64],
    V: NDArray[np.float64] | None = None,
    lam: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """Standardized residuals ``r_w,i / sqrt(1 - h_ii)`` (..., m); 0 where ``h_ii`` ~ 1."""
    if V is None:
        lam, V, _ = spectral(np.swapaxes(J, -1, -2) @ J)
    if J.ndim == 2 and lam[0] > 0:  # one sample: h = (J V)^2 lam^-1
        one_minus_h = 1.0 - ((J @ V) ** 2).dot(1.0 / lam)
        safe = np.maximum(one_minus_h, 1e-300)
        return np.where(one_minus_h > 1e-10, rw / np.sqrt(safe), 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        U2 = np.where(lam[..., None, :] > 0, (J @ V) ** 2 / lam[..., None, :], 0.0)
        one_minus_h = 1.0 - U2.sum(-1)
        return np.where(one_minus_h > 1e-10, rw / np.sqrt(np.abs(one_minus_h)), 0.0)


def standardized_one(
    J: NDArray[np.float64], rw: NDArray[np.float64], V: NDArray[np.float64], lam: Any
) -> tuple[NDArray[np.float64], int]:
    """:func:`standardized` of one sample from the eigen-decomposition ``(lam, V)`` of ``J^T
    J`` (``lam[0] > 0``), and the index of the largest ``|z|`` (the first one), with fewer
    numpy calls (the single-solve hot path)."""
    U = J @ V
    U *= U
    h = U.dot([1.0 / v for v in lam.tolist()]).tolist()  # h_ii = sum_c (J_i . V_c)^2 / lam_c
    z, worst, top = [], 0, -1.0
    for i, (hi, r) in enumerate(zip(h, rw.tolist())):
        one_minus_h = 1.0 - hi
        zi = r / math.sqrt(one_minus_h) if one_minus_h > 1e-10 else 0.0
        z.append(zi)
        if abs(zi) > top:
            worst, top = i, abs(zi)
    return np.array(z), worst


def consistent_by_norm(chi2: float, dof: int, alpha: float, channel_sd: float) -> bool:
    """Whether the data pass the consistency check on ``chi2`` alone: below the chi-square
    threshold and ``sqrt(chi2) <= channel_sd``, which bounds every standardized residual
    (module doc)."""
    return chi2 <= channel_sd * channel_sd * (1.0 - 1e-9) and chi2 <= chi2_threshold(dof, alpha)


def consistency_reason(
    chi2: float,
    dof: int,
    z: NDArray[np.float64],
    channels: Any,
    alpha: float,
    channel_sd: float,
    worst: int | None = None,
) -> str | None:
    """The rejection reason (str) of one sample, or None when consistent (see module doc);
    ``worst``: the index of the largest ``|z|`` if known."""
    if dof <= 0:
        return None
    if worst is None:
        worst = int(np.argmax(np.abs(z)))
    if chi2 <= chi2_threshold(dof, alpha) and abs(z[worst]) <= channel_sd:
        return None
    return (
        f"inconsistent measurements: chi2 {chi2:.3g} for {dof} dof (threshold "
        f"{chi2_threshold(dof, alpha):.3g}); {channels[worst]} residual {z[worst]:+.1f} sd: "
        "faulty sensor or wrong noise model?"
    )


def probe_step(v: Any, unknowns: Sequence[str], max_step: tuple[float, float]) -> Any:
    """``delta`` (...,) such that ``delta v`` lies on the trust-region boundary
    (position part ``max_step[0]`` [m], angle part ``max_step[1]`` [rad])."""
    pos = [i for i, u in enumerate(unknowns) if u in ("x", "y", "z")]
    ang = [i for i, u in enumerate(unknowns) if u not in ("x", "y", "z")]
    if np.ndim(v) == 1:  # one sample: scalar arithmetic
        vl = v.tolist()
        dp, da = math.hypot(*(vl[i] for i in pos)), math.hypot(*(vl[i] for i in ang))
        return min(
            max_step[0] / dp if dp > 0 else math.inf, max_step[1] / da if da > 0 else math.inf
        )
    dp = np.linalg.norm(v[..., pos], axis=-1)
    da = np.linalg.norm(v[..., ang], axis=-1) if ang else np.zeros_like(dp)
    with np.errstate(divide="ignore"):
        return np.minimum(max_step[0] / dp, np.where(da > 0, max_step[1] / da, np.inf))


def root_distance(s_min: Any, curvature: Any, delta: Any, root_sd: float) -> Any:
    """Predicted distance (in sd of the estimate, ``t* s_min``) to another solution along the
    weakest direction (module doc); inf if none is predicted within the trust region
    (``delta``) or within ``root_sd`` sd."""
    if isinstance(curvature, float) or np.ndim(curvature) == 0:  # one sample
        t_star = 2.0 * s_min / abs(curvature) if curvature != 0 else math.inf
        near = t_star <= delta or t_star * s_min <= root_sd
        return t_star * s_min if near else math.inf
    with np.errstate(divide="ignore", invalid="ignore"):
        t_star = np.where(curvature != 0, 2.0 * s_min / np.abs(curvature), np.inf)
    near = (t_star <= delta) | (t_star * s_min <= root_sd)
    return np.where(near, t_star * s_min, np.inf)


def spectral_one(
    A: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """:func:`spectral` of one (k, k) Gram matrix (LAPACK dsyev, a few us)."""
    lam, V, info = _syev(A)
    if info != 0:
        return spectral(A)
    lam_l = lam.tolist()
    if not lam_l[0] >= 0.0:  # ascending: a negative (rounding) or NaN entry; clipped at 0
        lam = np.maximum(lam, 0.0)
        lam_l = lam.tolist()
    floor = lam_l[-1] * 1e-24
    inv = [1.0 / v if v > floor else math.inf for v in lam_l]
    std = np.sqrt((V * V).dot(inv))
    return lam, V, std


def ambiguity_reason(
    std: NDArray[np.float64], unknowns: Sequence[str], distance: float, opts: SolverOptions
) -> str | None:
    """The reason (str) why one solution is not locally unique, or None (see module doc)."""
    sds = std.tolist()
    if max(sds) <= min(opts.max_angle_sd, opts.max_position_sd) and distance == math.inf:
        return None  # every sd below both limits, no root predicted (the common case)
    for name, sd in zip(unknowns, sds):
        angle = name not in ("x", "y", "z")
        limit = opts.max_angle_sd if angle else opts.max_position_sd
        if sd > limit:
            value = f"{math.degrees(sd):.3g} deg" if angle else f"{sd:.3g} m"
            return f"ill-determined {name}: sd {value} (another solution may lie close)"
    if math.isfinite(distance):
        return (
            f"another solution predicted {distance:.3g} sd away along the weakest direction "
            "(within the trust region): not locally unique"
        )
    return None
