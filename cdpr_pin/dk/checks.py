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
  ``std`` is then multiplied by ``sqrt(chi2 / dof)``.
* **ambiguity**: the solution is not locally unique in practice when (a) an angle's sd exceeds
  ``max_angle_sd`` (10 deg) or the position's exceeds ``max_position_sd`` (0.1 m), or (b)
  another solution is predicted along the weakest direction ``v`` (``u = J v / s_min``) within
  the trust region (``max_step``) or within ``root_sd`` (3) standard deviations. (b) probes the
  weighted residual at ``x +- delta v`` (``delta v`` on the trust-region boundary): with
  ``f(t) = u . r_w(x + t v)`` (``f(0) = 0``, ``f'(0) = s_min``), a sign change of
  ``f(+-delta)`` against the linear prediction, or the root ``t* = 2 s_min / |c|`` of the
  quadratic model (``c = (f(delta) + f(-delta)) / delta^2``) inside ``delta`` or within
  ``root_sd`` sd (``t* s_min``), flags the sample.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.stats import chi2 as _chi2

__all__ = [
    "ambiguity_reason",
    "chi2_threshold",
    "consistency_reason",
    "probe_step",
    "root_distance",
    "spectral",
    "standardized",
]


@lru_cache(maxsize=64)
def chi2_threshold(dof: int, alpha: float) -> float:
    """``chi2`` above which data with ``dof`` degrees of freedom are rejected at level alpha."""
    return float(_chi2.isf(alpha, dof)) if dof > 0 else math.inf


def spectral(A):
    """Eigen-decomposition of the Gram matrix ``A = J^T J`` (..., k, k): ``(lam, V, std)``
    with ``lam`` ascending (clipped at 0), ``V`` the eigenvectors (columns) and ``std`` the
    first-order standard deviations ``sqrt(diag(A^-1))`` (inf where singular)."""
    lam, V = np.linalg.eigh(A)
    lam = np.maximum(lam, 0.0)
    with np.errstate(divide="ignore"):
        inv = np.where(lam > lam[..., -1:] * 1e-24, 1.0 / lam, np.inf)
    std = np.sqrt(np.einsum("...ij,...j->...i", V * V, inv))
    return lam, V, std


def standardized(J, rw, V=None, lam=None):
    """Standardized residuals ``r_w,i / sqrt(1 - h_ii)`` (..., m); 0 where ``h_ii`` ~ 1."""
    if V is None:
        lam, V, _ = spectral(np.swapaxes(J, -1, -2) @ J)
    with np.errstate(divide="ignore", invalid="ignore"):
        U2 = np.where(lam[..., None, :] > 0, (J @ V) ** 2 / lam[..., None, :], 0.0)
        one_minus_h = 1.0 - U2.sum(-1)
        return np.where(one_minus_h > 1e-10, rw / np.sqrt(np.abs(one_minus_h)), 0.0)


def consistency_reason(chi2: float, dof: int, z, channels, alpha: float, channel_sd: float):
    """The rejection reason (str) of one sample, or None when consistent (see module doc)."""
    if dof <= 0:
        return None
    worst = int(np.argmax(np.abs(z)))
    if chi2 <= chi2_threshold(dof, alpha) and abs(z[worst]) <= channel_sd:
        return None
    return (
        f"inconsistent measurements: chi2 {chi2:.3g} for {dof} dof (threshold "
        f"{chi2_threshold(dof, alpha):.3g}); {channels[worst]} residual {z[worst]:+.1f} sd: "
        "faulty sensor or wrong noise model?"
    )


def probe_step(v, unknowns, max_step):
    """``delta`` (...,) such that ``delta v`` lies on the trust-region boundary
    (position part ``max_step[0]`` [m], angle part ``max_step[1]`` [rad])."""
    pos = [i for i, u in enumerate(unknowns) if u in ("x", "y", "z")]
    ang = [i for i, u in enumerate(unknowns) if u not in ("x", "y", "z")]
    dp = np.linalg.norm(v[..., pos], axis=-1)
    da = np.linalg.norm(v[..., ang], axis=-1) if ang else np.zeros_like(dp)
    with np.errstate(divide="ignore"):
        return np.minimum(max_step[0] / dp, np.where(da > 0, max_step[1] / da, np.inf))


def root_distance(s_min, delta, f_plus, f_minus, root_sd: float):
    """Predicted distance (in sd of the estimate, ``t* s_min``) to another solution along the
    weakest direction from the probes ``f(+-delta)`` (see module doc); inf if none predicted
    within the trust region or within ``root_sd`` sd."""
    sign_change = (f_plus <= 0.0) | (f_minus >= 0.0)
    c = (f_plus + f_minus) / (delta * delta)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_star = np.where(c != 0, 2.0 * s_min / np.abs(c), np.inf)
        t_star = np.where(sign_change, np.minimum(t_star, delta), t_star)
    near = (t_star <= delta) | (t_star * s_min <= root_sd)
    return np.where(near, t_star * s_min, np.inf)


def ambiguity_reason(std, unknowns, distance: float, opts):
    """The reason (str) why one solution is not locally unique, or None (see module doc)."""
    for name, sd in zip(unknowns, std.tolist()):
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
