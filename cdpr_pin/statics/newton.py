"""Damped Newton iterations on many independent square systems at once.

Each point k has unknowns ``x_k`` (m,) and residuals ``F_k(x_k)`` (m,). One iteration solves
all Newton systems with one batched :func:`numpy.linalg.solve` and backtracks (Armijo on
``|F|``) per point, so a point that converges or stalls stops while the others go on.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

CONVERGED, MAX_ITER, STALLED, NON_FINITE = 0, 1, 2, 3
STATUS_MESSAGES = {
    CONVERGED: "converged",
    MAX_ITER: "not converged: iteration limit reached",
    STALLED: "not converged: line search failed (no descent; singular or no solution nearby)",
    NON_FINITE: "not converged: residual is not finite (singular cable geometry)",
}
ARMIJO = 1e-4
STAGNATION_WINDOW = 8  # iterations


@dataclass(frozen=True)
class NewtonResult:
    """Solutions (N, m), residual norms (N,), status codes (N,) and iteration counts (N,)."""

    x: np.ndarray
    residual: np.ndarray
    status: np.ndarray
    iterations: np.ndarray

    @property
    def converged(self) -> np.ndarray:
        return self.status == CONVERGED


def _norm(F: NDArray[np.float64]) -> np.ndarray:
    r = np.linalg.norm(F, axis=-1)
    return np.where(np.isfinite(r), r, np.inf)


def _newton_steps(J: NDArray[np.float64], F: NDArray[np.float64]) -> np.ndarray:
    try:
        return -np.linalg.solve(J, F[..., None])[..., 0]
    except np.linalg.LinAlgError:  # some system singular: least-squares steps for all
        return -np.einsum("Nij,Nj->Ni", np.linalg.pinv(J), F)


def damped_newton(
    fun: Callable[..., Any], x0: ArrayLike, tol: float, max_iter: int = 50, max_halvings: int = 12
) -> NewtonResult:
    """Solve ``F(x) = 0`` for a batch of N points.

    ``fun(rows, x, jacobian)`` evaluates the points ``rows`` (indices into the batch) at
    ``x`` (len(rows), m) and returns F (len(rows), m) [and J (len(rows), m, m)].

    A point converges when ``|F| <= tol``; it stops (``STALLED``) when no step length
    ``2^-h`` (h < max_halvings) nor a Levenberg-Marquardt step decreases ``|F|``, or when
    ``|F|`` decreased by less than 1 % over the last ``STAGNATION_WINDOW`` iterations.
    """
    x = np.array(x0, dtype=float, copy=True)
    count = len(x)
    status = np.full(count, MAX_ITER)
    iterations = np.zeros(count, dtype=int)
    F, J = fun(np.arange(count), x, True)
    r = _norm(F)
    status[r == np.inf] = NON_FINITE
    history = []
    for it in range(max_iter):
        status[r <= tol] = CONVERGED
        history.append(r.copy())
        if it >= STAGNATION_WINDOW:  # < 1 % decrease over the window: give up on the point
            stagnant = (status == MAX_ITER) & (r > 0.99 * history[it - STAGNATION_WINDOW])
            status[stagnant] = STALLED
        active = np.flatnonzero(status == MAX_ITER)
        if active.size == 0:
            break
        bad = ~np.isfinite(J[active]).all(axis=(1, 2))
        status[active[bad]] = NON_FINITE
        active = active[~bad]
        step = _newton_steps(J[active], F[active])
        accepted = _line_search(fun, active, x[active], step, r[active], max_halvings)
        failed = np.flatnonzero(~np.isfinite(accepted[1]))
        if failed.size:  # Levenberg-Marquardt steps where the Newton direction failed
            lm = _marquardt(fun, active[failed], x[active[failed]], J[active[failed]],
                            F[active[failed]], r[active[failed]])  # fmt: skip
            accepted[0][failed], accepted[1][failed] = lm
        iterations[active] += 1
        status[active[~np.isfinite(accepted[1])]] = STALLED
        moved = np.isfinite(accepted[1])
        idx = active[moved]
        x[idx] = accepted[0][moved]
        if idx.size:
            F_new, J_new = fun(idx, x[idx], True)
            F[idx], J[idx], r[idx] = F_new, J_new, _norm(F_new)
    status[(status == MAX_ITER) & (r <= tol)] = CONVERGED
    return NewtonResult(x, r, status, iterations)


LM_FACTORS = 10.0 ** np.arange(-6, 9, 2)


def _marquardt(
    fun: Callable[..., Any],
    rows: Any,
    x: Any,
    J: NDArray[np.float64],
    F: NDArray[np.float64],
    r: Any,
    factors: Any = LM_FACTORS,
) -> tuple[Any, ...]:
    """First Levenberg-Marquardt step ``-(J^T J + mu diag(J^T J))^-1 J^T F`` (mu from
    ``factors``) that decreases |F|, per point; inf residual where none does."""
    JtJ = np.swapaxes(J, -1, -2) @ J
    g = np.einsum("Nji,Nj->Ni", J, F)
    scale = np.maximum(np.diagonal(JtJ, axis1=1, axis2=2), 1e-12)
    x_new, r_new = x.copy(), np.full(len(x), np.inf)
    pending = np.arange(len(x))
    for mu in factors:
        A = JtJ[pending] + mu * scale[pending][:, :, None] * np.eye(J.shape[-1])
        trial = x[pending] - np.linalg.solve(A, g[pending][..., None])[..., 0]
        with np.errstate(invalid="ignore", over="ignore"):
            r_trial = _norm(fun(rows[pending], trial, False))
        ok = r_trial < r[pending]
        x_new[pending[ok]], r_new[pending[ok]] = trial[ok], r_trial[ok]
        pending = pending[~ok]
        if pending.size == 0:
            break
    return x_new, r_new


def _line_search(
    fun: Callable[..., Any], rows: Any, x: Any, step: Any, r: Any, max_halvings: int
) -> tuple[Any, ...]:
    """Backtracking: accepted points (k, m) and their residual norms (inf where none)."""
    alpha = np.ones(len(x))
    x_new = x.copy()
    r_new = np.full(len(x), np.inf)
    pending = np.arange(len(x))
    for _ in range(max_halvings):
        trial = x[pending] + alpha[pending, None] * step[pending]
        with np.errstate(invalid="ignore", over="ignore"):
            r_trial = _norm(fun(rows[pending], trial, False))
        ok = r_trial <= (1.0 - ARMIJO * alpha[pending]) * r[pending]
        x_new[pending[ok]] = trial[ok]
        r_new[pending[ok]] = r_trial[ok]
        pending = pending[~ok]
        if pending.size == 0:
            break
        alpha[pending] *= 0.5
    return x_new, r_new
