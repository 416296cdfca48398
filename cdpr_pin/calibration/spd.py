"""Batched solves with small symmetric positive definite matrices (the 6 x 6 pose blocks of
:mod:`.schur`), component-wise: a Cholesky factorization ``H = L L^T`` whose entries are (N,)
arrays, one numpy call per scalar operation of the 6 x 6 algorithm. ``np.linalg.inv`` and
``np.linalg.solve`` on (N, 6, 6) stacks cost ~2.5 us per block (LU with pivoting per matrix);
this costs ~0.1 us per block at the calibration's batch sizes (80-4,400 blocks). Callers fall
back to ``np.linalg`` when a block is not numerically positive definite (None here).
"""

from __future__ import annotations

import numpy as np


def cholesky(H: np.ndarray) -> list[list[np.ndarray]] | None:
    """Lower Cholesky factor of (N, k, k) symmetric matrices as nested lists ``L[i][j]``
    (N,) for ``j <= i`` (only the lower triangle of H is read); None if a pivot is not
    positive and finite."""
    k = H.shape[-1]
    T = np.ascontiguousarray(np.transpose(H, (1, 2, 0)))
    L: list[list[np.ndarray]] = [[] for _ in range(k)]
    for j in range(k):
        s = T[j, j].copy()
        for p in range(j):
            s -= L[j][p] * L[j][p]
        if not np.all(s > 0.0) or not np.all(np.isfinite(s)):
            return None
        d = np.sqrt(s)
        inv = 1.0 / d
        for i in range(j + 1, k):
            t = T[i, j].copy()
            for p in range(j):
                t -= L[i][p] * L[j][p]
            L[i].append(t * inv)
        L[j].append(d)
    return L


def cho_solve(L: list[list[np.ndarray]], b: np.ndarray) -> np.ndarray:
    """x (N, k) with ``L L^T x = b`` (b (N, k)) from the factor of :func:`cholesky`."""
    k = len(L)
    cols = np.ascontiguousarray(b.T)
    y: list[np.ndarray] = []
    for i in range(k):
        s = cols[i].copy()
        for p in range(i):
            s -= L[i][p] * y[p]
        y.append(s / L[i][i])
    x: list[np.ndarray] = [y[0]] * k
    for i in range(k - 1, -1, -1):
        s = y[i].copy()
        for p in range(i + 1, k):
            s -= L[p][i] * x[p]
        x[i] = s / L[i][i]
    return np.stack(x, axis=1)


def cho_inverse(L: list[list[np.ndarray]]) -> np.ndarray:
    """(N, k, k) ``(L L^T)^-1`` from the factor of :func:`cholesky`: ``M = L^-1`` (lower),
    then ``H^-1 = M^T M``."""
    k = len(L)
    M: list[list[np.ndarray]] = []  # M[i][j] for j <= i
    for i in range(k):
        inv = 1.0 / L[i][i]
        row: list[np.ndarray] = []
        for j in range(i):
            s = L[i][j] * M[j][j]
            for p in range(j + 1, i):
                s += L[i][p] * M[p][j]
            row.append(-s * inv)
        row.append(inv)
        M.append(row)
    N = L[0][0].shape[0]
    out = np.empty((k, k, N))
    for i in range(k):
        for j in range(i + 1):
            s = M[i][i] * M[i][j]
            for p in range(i + 1, k):
                s += M[p][i] * M[p][j]
            out[i, j] = s
            out[j, i] = s
    return np.transpose(out, (2, 0, 1))
