"""Solvers of the sparse calibration least squares.

* :func:`solve_trf`: SciPy's trust-region reflective ``least_squares(method="trf")`` with the
  sparse analytic Jacobian (LSMR inner solver), as the thesis prescribes.
* :func:`solve_schur`: Levenberg-Marquardt on the normal equations with block elimination:
  the pose-pose block A of ``J^T J`` is block diagonal (banded with the G_k rows) and the
  poses couple only through the few globals, so each step factors A (sparse LU) and solves
  the small Schur complement ``S = C - B^T A^-1 B`` of the globals.

Both return a :class:`SparseOutcome`; :func:`global_diagnostics` gives the singular values
of S (rank of the problem in l^0), their directions and the covariance of the globals.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.optimize import least_squares

from cdpr_pin.exceptions import ConvergenceError


@dataclass(frozen=True, eq=False)
class SparseOutcome:
    """Result of :func:`solve_schur` / :func:`solve_trf` on the sparse unknown vector X."""

    x: np.ndarray
    cost: float
    iterations: int
    converged: bool
    message: str
    jac: object  # scipy.sparse matrix at x
    fun: np.ndarray


def _split_normal(
    J: sp.spmatrix, n_pose: int, damping: float = 0.0
) -> tuple[sp.csc_matrix, sp.csr_matrix, np.ndarray]:
    H = (J.T @ J).tocsc()
    A = H[:n_pose, :n_pose]
    B = H[:n_pose, n_pose:].tocsr()  # sparse: B^T (A^-1 B) is much faster than dense BLAS
    C = H[n_pose:, n_pose:].toarray()
    if damping:
        A = A + damping * sp.diags(A.diagonal() + 1e-12)
        C = C + damping * np.diag(np.diag(C) + 1e-12)
    return A.tocsc(), B, C


def schur_solve(
    J: sp.spmatrix, rhs: np.ndarray, n_pose: int, damping: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Solve ``(J^T J + damping diag) dx = rhs`` by elimination of the pose block."""
    A, B, C = _split_normal(J, n_pose, damping)
    lu = spla.splu(A)
    AiB = lu.solve(B.toarray())
    Aib = lu.solve(rhs[:n_pose])
    S = C - B.T @ AiB
    dg = np.linalg.solve(S, rhs[n_pose:] - B.T @ Aib)
    return np.concatenate([Aib - AiB @ dg, dg]), S


def global_diagnostics(
    J: sp.spmatrix, n_pose: int, n_dof_rows: int, cost: float
) -> tuple[np.ndarray, int, np.ndarray, np.ndarray]:
    """Singular values (descending) of the reduced Jacobian of the globals, their rank, the
    covariance of the globals and the singular directions (columns)."""
    A, B, C = _split_normal(J, n_pose)
    try:
        lu = spla.splu(A)
        S = C - B.T @ lu.solve(B.toarray())
    except RuntimeError:  # singular pose block: nothing is observable
        g = C.shape[0]
        return np.zeros(g), 0, np.full((g, g), np.inf), np.eye(g)
    S = 0.5 * (S + S.T)
    eig, V = np.linalg.eigh(S)
    eig, V = np.clip(eig[::-1], 0.0, None), V[:, ::-1]
    sv = np.sqrt(eig)
    rank = int(np.sum(sv > sv[0] * 1e-7)) if sv[0] > 0 else 0
    dof = max(n_dof_rows - J.shape[1], 1)
    variance = 2.0 * cost / dof
    if rank < len(sv):
        cov = np.full(S.shape, np.inf)
    else:
        cov = np.linalg.inv(S) * variance
    return sv, rank, cov, V


def solve_schur(
    fun: Callable[[np.ndarray], np.ndarray],
    jac: Callable[[np.ndarray], sp.spmatrix],
    x0: np.ndarray,
    n_pose: int,
    max_iterations: int = 100,
    xtol: float = 1e-10,
    ftol: float = 1e-10,
    callback: Callable[[int, float], object] | None = None,
    project: Callable[[np.ndarray], np.ndarray] | None = None,
) -> SparseOutcome:
    """Levenberg-Marquardt with Schur-complement steps (a :class:`SparseOutcome`).

    ``project(x)`` (optional) is a retraction applied to every trial point, here the return
    of each pose onto its constant-length manifold: with stiff length equations the LM steps
    are tangent to a curved valley and the projection lets them be long.
    """
    x = np.array(x0, dtype=float)
    r = fun(x)
    cost = 0.5 * r @ r
    mu, message, converged = 1e-3, "maximum number of iterations reached", False
    for it in range(1, max_iterations + 1):
        J = jac(x)
        g = J.T @ r
        try:
            dx, _ = schur_solve(J, -g, n_pose, mu)
        except (RuntimeError, np.linalg.LinAlgError) as exc:
            mu *= 10.0
            if mu > 1e12:
                raise ConvergenceError(f"singular normal equations: {exc}", {"x": x}) from exc
            continue
        x_new, r_new, cost_new = _trial(fun, x + dx, project)
        if np.isfinite(cost_new) and cost_new <= cost:
            small = np.linalg.norm(dx) <= xtol * (xtol + np.linalg.norm(x))
            flat = cost - cost_new <= ftol * max(cost, 1e-300)
            x, r, cost = x_new, r_new, cost_new
            mu = max(mu / 3.0, 1e-12)
            if callback is not None:
                callback(it, cost)
            if small or flat:
                message, converged = (
                    ("step below xtol" if small else "cost change below ftol"),
                    True,
                )
                break
        else:
            mu *= 4.0
            if mu > 1e14:
                message = "damping diverged (no decrease of the cost)"
                break
    return SparseOutcome(x, float(cost), it, converged, message, jac(x), r)


def _trial(
    fun: Callable[[np.ndarray], np.ndarray],
    x: np.ndarray,
    project: Callable[[np.ndarray], np.ndarray] | None,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Residual at ``x`` and at its projection; keep the better one."""
    r = fun(x)
    cost = 0.5 * r @ r
    if project is not None:
        xp = project(x)
        rp = fun(xp)
        cost_p = 0.5 * rp @ rp
        if np.isfinite(cost_p) and not cost_p > cost:
            return xp, rp, cost_p
    return x, r, cost


def solve_trf(
    fun: Callable[[np.ndarray], np.ndarray],
    jac: Callable[[np.ndarray], sp.spmatrix],
    x0: np.ndarray,
    sparsity: sp.spmatrix | None = None,
    max_nfev: int = 200,
    tol: float = 1e-12,
    jac_mode: str = "analytic",
    loss: str = "linear",
) -> SparseOutcome:
    """SciPy TRF with the sparse analytic Jacobian (or '2-point' with ``sparsity``)."""
    kwargs = dict(
        method="trf",
        x_scale="jac",
        ftol=tol,
        xtol=tol,
        gtol=tol,
        max_nfev=max_nfev,
        tr_solver="lsmr",
        loss=loss,
    )
    if jac_mode == "analytic":
        res = least_squares(fun, x0, jac=jac, **kwargs)
    else:
        res = least_squares(fun, x0, jac="2-point", jac_sparsity=sparsity, **kwargs)
    return SparseOutcome(
        res.x,
        float(res.cost),
        int(res.nfev),
        bool(res.status > 0),
        str(res.message),
        jac(res.x),
        res.fun,
    )
