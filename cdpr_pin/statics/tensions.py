"""Tension distribution for any number of cables: structure matrix, minimum-norm and bounded
tensions.

Equilibrium in the convention of :mod:`cdpr_pin.statics.wrench` (cable i pulls the platform
with ``-tau_i t_i`` at A_i, the weight acts at the COG):

.. math:: A(\\zeta)\\,\\tau = w(\\zeta), \\qquad A = \\Xi_l^T\\ (6, n),\\quad
   w = [m g;\\ p'_G \\times m g] + w_{ext}

(``Xi_l`` rows ``[t_i; a'_i x t_i]``, Eq. 2.50; ``w`` the applied wrench about P in world
axes). With rank(A) = 6 and n > 6 (redundant robots) the tensions are not unique:
``tau = tau_0 + N lambda`` with N an orthonormal basis of the nullspace of A (n - 6
columns). :func:`distribute` picks, within per-cable bounds ``tau_min <= tau <= tau_max``:

- ``objective="2-norm"``: the tensions nearest to ``reference`` (default 0: the minimum-norm
  tensions), a least-distance program. With ``tau_0`` the particular solution nearest the
  reference, ``||tau - ref||^2 = ||tau_0 - ref||^2 + ||lambda||^2``, so the QP is
  ``min ||lambda|| s.t. G lambda >= h`` (the bounds), solved exactly through its dual, a
  non-negative least-squares problem (Lawson & Hanson, *Solving Least Squares Problems*, 1974,
  Ch. 23, algorithm LDP) by :func:`scipy.optimize.nnls`;
- ``objective="1-norm"``: the minimum total tension, a linear program solved by
  :func:`scipy.optimize.linprog` (HiGHS).

Without an exact equilibrium (n < 6 away from an equilibrium pose, a rank-deficient A, or no
tensions within the bounds) the result is not ``ok``; its tensions are then the bounded
least-squares tensions ``min ||A tau - w||, tau_min <= tau <= tau_max``
(:func:`scipy.optimize.lsq_linear`) and ``residual`` says how far from equilibrium they are.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linprog, lsq_linear, nnls

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.statics import equilibrium, wrench

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


__all__ = [
    "OBJECTIVES",
    "TensionDistribution",
    "applied_wrench",
    "distribute",
    "min_norm_tensions",
    "pose_equilibrium",
    "structure_matrix",
    "tension_distribution",
]

OBJECTIVES = ("2-norm", "1-norm")
#: Relative tolerance of the equilibrium and of the bounds (times the problem's force scale).
TOLERANCE = 1e-9
_RANK_TOL = 1e-10
_HIGHS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}


@dataclass(frozen=True)
class TensionDistribution:
    """Tensions at N poses: ``tensions`` (N, n) [N], ``ok`` (N,) (exact equilibrium within
    the bounds), ``status`` (N reasons: "ok", "infeasible", "no equilibrium", "singular"),
    ``residual`` (N,) ``|A tau - w|`` [N, N m] and ``rank`` (N,) of A."""

    tensions: np.ndarray
    ok: np.ndarray
    status: tuple[str, ...]
    residual: np.ndarray
    rank: np.ndarray


def structure_matrix(robot: Robot, zetas: ArrayLike) -> np.ndarray:
    """``A = Xi_l^T`` (N, 6, n) at poses (N, 6) (or (6,)): ``A tau = w`` is the equilibrium."""
    return np.swapaxes(wrench.pose_terms(robot, zetas).xi, -1, -2)


def applied_wrench(
    robot: Robot, zetas: NDArray[np.float64], external_wrench: NDArray[np.float64] | None = None
) -> np.ndarray:
    """``w`` (N, 6) [N, N m]: the weight wrench about P plus a constant external wrench
    ``[f; m_P]`` (world axes)."""
    zetas = np.asarray(zetas, dtype=float).reshape(-1, 6)
    R, _ = robot.anchors_batch(zetas)
    return wrench.weight_wrench(robot, R) + wrench.external_wrench_array(
        external_wrench, len(zetas)
    )


def min_norm_tensions(A: ArrayLike, w: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Unbounded minimum-norm tensions ``A^+ w`` (N, n) and residuals ``|A tau - w|`` (N,)."""
    A = np.asarray(A, dtype=float)
    w = np.asarray(w, dtype=float)
    tau = np.einsum("...nk,...k->...n", np.linalg.pinv(A, rcond=_RANK_TOL), w)
    return tau, np.linalg.norm(np.einsum("...kn,...n->...k", A, tau) - w, axis=-1)


def least_distance(G: NDArray[np.float64], h: NDArray[np.float64]) -> np.ndarray | None:
    """``min ||x||_2 s.t. G x >= h`` (Lawson-Hanson LDP via NNLS); None when infeasible.

    The dual ``min ||E u - f||, u >= 0`` with ``E = [G^T; h^T]``, ``f = e_{k+1}`` has residual
    ``r = E u - f``; the constraints are consistent iff ``r != 0``, then ``x = -r[:k] / r[k]``.
    """
    k = G.shape[1]
    E = np.vstack([G.T, h[None, :]])
    f = np.zeros(k + 1)
    f[-1] = 1.0
    u, norm = nnls(E, f, maxiter=50 * (E.shape[0] + E.shape[1]))
    if norm < 1e-12:
        return None
    r = E @ u - f
    return -r[:k] / r[k]


def _bounds(value: Any, n: int, name: str) -> np.ndarray:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    if np.isnan(arr).any():
        raise ConfigurationError(f"{name}: NaN in the tension bounds")
    return arr


def _within(
    tau: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64], tol: float
) -> bool:
    return bool(np.all(tau >= lo - tol) and np.all(tau <= hi + tol))


def _bounded_least_squares(
    A: NDArray[np.float64], w: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64]
) -> np.ndarray:
    return np.clip(lsq_linear(A, w, bounds=(lo, hi), method="bvls", tol=1e-12).x, lo, hi)


def _two_norm(
    A: NDArray[np.float64],
    w: NDArray[np.float64],
    tau0: Any,
    N: Any,
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    ref: Any,
    tol: float,
) -> np.ndarray | None:
    """Tensions ``tau0 + N lam`` within the bounds nearest to ``ref`` (None: infeasible)."""
    finite_hi = np.isfinite(hi)
    G = np.vstack([N, -N[finite_hi]])
    h = np.concatenate([lo - tau0, (tau0 - hi)[finite_hi]])
    size = np.linalg.norm(G, axis=1)
    flat = size < _RANK_TOL  # a bound that no redundancy can move: must hold as it is
    if np.any(h[flat] > tol):
        return None
    lam = least_distance(G[~flat] / size[~flat, None], h[~flat] / size[~flat])
    if lam is None:
        return None
    tau = tau0 + N @ lam
    return _polish(A, w, tau, lo, hi, ref, tol) if _within(tau, lo, hi, tol) else None


def _polish(
    A: NDArray[np.float64],
    w: NDArray[np.float64],
    tau: NDArray[np.float64],
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    ref: Any,
    tol: float,
) -> np.ndarray:
    """The projection of ``ref`` onto the face of the bounds active at ``tau`` (the exact
    optimum of the least-distance problem, to rounding), if it stays within the bounds."""
    at_lo, at_hi = np.abs(tau - lo) <= tol, np.abs(tau - hi) <= tol
    active = np.flatnonzero(at_lo | at_hi)
    E = np.eye(len(tau))[active]
    M = np.vstack([A, E])
    b = np.concatenate([w, np.where(at_lo, lo, hi)[active]])
    exact = ref + np.linalg.lstsq(M, b - M @ ref, rcond=None)[0]
    if _within(exact, lo, hi, tol) and np.linalg.norm(exact - tau) <= 1e3 * tol:
        return np.clip(exact, lo, hi)
    return np.clip(tau, lo, hi)


def _one_norm(
    A: NDArray[np.float64], w: NDArray[np.float64], lo: NDArray[np.float64], hi: Any
) -> np.ndarray | None:
    bounds = list(zip(lo, np.where(np.isfinite(hi), hi, None)))
    sol = linprog(  # type: ignore[call-overload]
        np.ones(A.shape[1]), A_eq=A, b_eq=w, bounds=bounds, method="highs", options=_HIGHS
    )
    return sol.x if sol.status == 0 else None


def _distribute_one(
    A: NDArray[np.float64],
    w: NDArray[np.float64],
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    objective: str,
    ref: Any,
) -> tuple[Any, ...]:
    """(tensions, ok, status, residual, rank) at one pose."""
    if not np.all(np.isfinite(A)) or not np.all(np.isfinite(w)):
        return np.full(A.shape[1], np.nan), False, "singular", np.inf, 0
    scale = max(1.0, float(np.abs(w).max()), float(np.abs(lo[np.isfinite(lo)]).max(initial=0)))
    tol = TOLERANCE * scale
    U, s, Vt = np.linalg.svd(A)
    rank = int(np.sum(s > _RANK_TOL * max(1.0, s[0])))
    N = Vt[rank:].T  # nullspace (n, n - rank)
    pinv = (Vt[:rank].T / s[:rank]) @ U[:, :rank].T
    tau0 = pinv @ w + N @ (N.T @ ref)  # the particular solution nearest to ref
    if np.linalg.norm(A @ tau0 - w) > tol:
        tau = _bounded_least_squares(A, w, lo, hi)
        return tau, False, "no equilibrium", float(np.linalg.norm(A @ tau - w)), rank
    if N.shape[1] == 0:
        tau = np.clip(tau0, lo, hi) if _within(tau0, lo, hi, tol) else None  # type: ignore[assignment]
    elif objective == "2-norm":
        tau = _two_norm(A, w, tau0, N, lo, hi, ref, tol)  # type: ignore[assignment]
    else:
        tau = _one_norm(A, w, lo, hi)  # type: ignore[assignment]
        tau = None if tau is None else _polish(A, w, tau, lo, hi, np.zeros_like(tau), tol)
    if tau is None:
        tau = _bounded_least_squares(A, w, lo, hi)
        return tau, False, "infeasible", float(np.linalg.norm(A @ tau - w)), rank
    return tau, True, "ok", float(np.linalg.norm(A @ tau - w)), rank


def distribute(
    A: ArrayLike,
    w: ArrayLike,
    tau_min: float = 0.0,
    tau_max: float = np.inf,
    objective: str = "2-norm",
    reference: NDArray[np.float64] | None = None,
) -> TensionDistribution:
    """Tensions within bounds that balance the wrenches ``w`` (N, 6) with A (N, 6, n).

    Parameters
    ----------
    A : (N, 6, n) or (6, n) structure matrices (:func:`structure_matrix`).
    w : (N, 6) or (6,) applied wrenches [N, N m] (:func:`applied_wrench`).
    tau_min, tau_max : scalars or (n,) tension bounds [N] (``tau_max`` may be inf).
    objective : ``"2-norm"`` (nearest to ``reference``) or ``"1-norm"`` (least total tension).
    reference : (n,) tensions [N] for the 2-norm objective (default 0: minimum norm).

    Returns
    -------
    TensionDistribution (one small problem per pose; see the module notes).
    """
    A = np.asarray(A, dtype=float)
    if A.ndim not in (2, 3) or A.shape[-2] != 6:
        raise ConfigurationError(f"A: expected shape (N, 6, n) or (6, n), got {A.shape}")
    A = A.reshape(-1, 6, A.shape[-1])
    count, n = A.shape[0], A.shape[2]
    w = np.asarray(w, dtype=float)
    if w.shape not in ((6,), (count, 6)):
        raise ConfigurationError(f"w: expected shape ({count}, 6) or (6,), got {w.shape}")
    w = np.broadcast_to(w, (count, 6))
    if objective not in OBJECTIVES:
        raise ConfigurationError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    lo, hi = _bounds(tau_min, n, "tau_min"), _bounds(tau_max, n, "tau_max")
    if np.any(~np.isfinite(lo)) or np.any(lo < 0.0) or np.any(hi <= lo):
        raise ConfigurationError(f"tension bounds: need 0 <= tau_min < tau_max, got {lo}, {hi}")
    ref = np.zeros(n) if reference is None else _bounds(reference, n, "reference")
    rows = [_distribute_one(A[k], w[k], lo, hi, objective, ref) for k in range(count)]
    return TensionDistribution(
        tensions=np.array([r[0] for r in rows]).reshape(count, n),
        ok=np.array([r[1] for r in rows], dtype=bool),
        status=tuple(r[2] for r in rows),
        residual=np.array([r[3] for r in rows]),
        rank=np.array([r[4] for r in rows], dtype=int),
    )


def tension_distribution(
    robot: Robot,
    zetas: ArrayLike,
    external_wrench: NDArray[np.float64] | None = None,
    tension_limits: Sequence[float] | None = None,
    objective: str = "2-norm",
    reference: NDArray[np.float64] | None = None,
) -> TensionDistribution:
    """:func:`distribute` at robot poses (N, 6); bounds from
    :func:`~cdpr_pin.statics.equilibrium.resolve_tension_limits` (the robot's or (1 N, inf))."""
    zetas = np.asarray(zetas, dtype=float).reshape(-1, 6)
    lo, hi = equilibrium.resolve_tension_limits(robot, tension_limits)
    A = structure_matrix(robot, zetas)
    w = applied_wrench(robot, zetas, external_wrench)
    return distribute(A, w, lo, hi, objective, reference)


def pose_equilibrium(
    robot: Robot,
    zeta: ArrayLike,
    external_wrench: NDArray[np.float64] | None = None,
    tension_limits: Sequence[float] | None = None,
    *,
    raise_on_failure: bool = False,
) -> equilibrium.Equilibrium:
    """Statics of a robot with n >= 6 cables at a given pose, as an
    :class:`~cdpr_pin.statics.equilibrium.Equilibrium`.

    The pose is the input (all six coordinates are controlled): the tensions are the
    minimum-norm distribution within the limits. ``stable``: rank(A) = 6 and all tensions
    > 0 (rigid cables that can only pull then hold the pose: any motion lengthens a cable or
    raises the potential energy to first order). If no distribution within the limits
    exists, the tensions are the unbounded minimum-norm ones and ``slack``/``over_limit``
    say which bound fails; ``converged`` is False only when no tensions balance the wrench.
    """
    zeta = np.asarray(zeta, dtype=float).reshape(6)
    limits = equilibrium.resolve_tension_limits(robot, tension_limits)
    A = structure_matrix(robot, zeta)[0]
    w = applied_wrench(robot, zeta, external_wrench)[0]
    dist = distribute(A, w, *limits)
    tau = dist.tensions[0]
    if not dist.ok[0]:
        tau = min_norm_tensions(A, w)[0]
    residual = float(np.linalg.norm(A @ tau - w))
    converged = dist.status[0] != "no equilibrium" and dist.status[0] != "singular"
    slack = bool(np.any(tau <= 0.0) or np.any(tau < limits[0]))
    over = bool(np.any(tau > limits[1]))
    stable = converged and int(dist.rank[0]) == 6 and bool(np.all(tau > 0.0))
    message = "minimum-norm tensions within the limits"
    if not dist.ok[0]:
        message = f"{dist.status[0]}: no tensions within {limits} N balance the wrench"
    lengths = robot.inverse_kinematics_batch(zeta[None], check=False).lengths[0]
    eq = equilibrium.Equilibrium(  # zeta .. lengths by position: the reason field's name varies
        zeta.copy(),
        tau,
        stable,
        converged,
        0,
        residual,
        message,
        lengths,
        slack=slack,
        over_limit=over,
        stiffness_eigenvalues=np.zeros(0),
        tension_limits=limits,
    )
    return equilibrium.enforce(eq, raise_on_failure)
