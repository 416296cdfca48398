"""Batched small symmetric positive (semi-)definite systems (k <= 6 unknowns, N samples),
component-wise: Gaussian elimination on (k, k, N) component arrays, a few dozen vector
operations instead of N LAPACK calls (``np.linalg.solve`` / ``inv`` on (N, k, k) stacks cost
~0.2-0.4 us per matrix). No pivoting: the Gram matrices ``J^T J`` (+ damping) of the DK are
symmetric positive definite, where elimination without pivoting is stable; a sample whose
matrix is singular gets non-finite entries (the callers treat those as not solvable)."""

from __future__ import annotations

import numpy as np

__all__ = ["inverse", "solve"]


def _eliminate(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Forward elimination and back substitution of ``A X = B`` in place: ``A`` (k, k, N),
    ``B`` (k, r, N) component-major; returns ``B`` holding X."""
    k = A.shape[0]
    for c in range(k):
        inv = 1.0 / A[c, c]
        for r in range(c + 1, k):
            f = A[r, c] * inv
            A[r, c + 1 :] -= f * A[c, c + 1 :]
            B[r] -= f * B[c]
    for c in range(k - 1, -1, -1):
        for j in range(c + 1, k):
            B[c] -= A[c, j] * B[j]
        B[c] /= A[c, c]
    return B


def solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``x`` (N, k) of ``A x = b`` for A (N, k, k), b (N, k); NaN rows where A is singular."""
    U = np.moveaxis(A, 0, -1).copy()
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        x = _eliminate(U, b.T.copy()[:, None])[:, 0].T
    return np.where(np.isfinite(x).all(1, keepdims=True), x, np.nan)


def inverse(A: np.ndarray) -> np.ndarray:
    """``A^-1`` (N, k, k) for A (N, k, k); inf rows where A is singular (as
    :func:`cdpr_pin.dk.checks.covariance`)."""
    N, k = A.shape[0], A.shape[1]
    U = np.moveaxis(A, 0, -1).copy()
    E = np.zeros((k, k, N))
    for c in range(k):
        E[c, c] = 1.0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv = np.moveaxis(_eliminate(U, E), -1, 0)
    finite = np.isfinite(inv).all((1, 2))
    return np.where(finite[:, None, None], inv, np.inf)
