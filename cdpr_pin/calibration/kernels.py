"""Compiled (numba) twins of the per-sample loops of :mod:`.schur`: the damped pose step of
:func:`~.schur.solve_poses` and the pose elimination of :func:`~.schur.linearize`, one loop
over the samples with 6 x 6 solves by Gaussian elimination with partial pivoting (the numpy
code calls ~10 stacked small-matrix products per step, whose cost is the calls: 1-2 us per
6 x 6 block). Same formulas; tests/test_calibration_compiled.py compares both paths.
Used when :data:`cdpr_pin.calibration.model.COMPILED` (numba installed, see
:data:`cdpr_pin.kinematics.NUMBA`), else :mod:`.schur` runs its numpy code; imported on first
use (importing numba costs ~0.2 s).
"""

from __future__ import annotations

import math

import numpy as np

from cdpr_pin.kinematics.compiled import jit


@jit
def _solve_into(M: np.ndarray, rhs: np.ndarray) -> bool:
    """Solve ``M x = rhs`` in place (``rhs`` (6, c) becomes x; ``M`` destroyed) by Gaussian
    elimination with partial pivoting; False if a pivot is zero or not finite."""
    n, c = M.shape[0], rhs.shape[1]
    for j in range(n):
        p, best = j, abs(M[j, j])
        for i in range(j + 1, n):
            if abs(M[i, j]) > best:
                p, best = i, abs(M[i, j])
        if not (best > 0.0) or not math.isfinite(best):
            return False
        if p != j:
            for col in range(n):
                M[j, col], M[p, col] = M[p, col], M[j, col]
            for col in range(c):
                rhs[j, col], rhs[p, col] = rhs[p, col], rhs[j, col]
        for i in range(j + 1, n):
            f = M[i, j] / M[j, j]
            if f != 0.0:
                for col in range(j, n):
                    M[i, col] -= f * M[j, col]
                for col in range(c):
                    rhs[i, col] -= f * rhs[j, col]
    for j in range(n - 1, -1, -1):
        for col in range(c):
            s = rhs[j, col]
            for i in range(j + 1, n):
                s -= M[j, i] * rhs[i, col]
            rhs[j, col] = s / M[j, j]
    return True


@jit
def _finite(x: float) -> float:
    return x if math.isfinite(x) else 0.0


@jit
def damped_steps(A: np.ndarray, r: np.ndarray, w: np.ndarray, todo: np.ndarray,
                 lam: np.ndarray, tikhonov: float, step: np.ndarray,
                 dec: np.ndarray) -> bool:  # fmt: skip
    """For the samples ``todo``: the damped Gauss-Newton step of :func:`~.schur.solve_poses`,
    ``(H + diag(lam D + tikhonov (tr H + 1))) s = -b`` with ``H = Aw^T Aw``, ``b = Aw^T rw``,
    ``D = diag H`` (non-finite weighted entries as 0), into ``step`` (len(todo), 6), and its
    Newton decrement ``-b . s`` into ``dec``. False if a system is singular."""
    m = A.shape[1]
    H = np.empty((6, 6))
    b = np.empty((6, 1))
    aw = np.empty((m, 6))
    rw = np.empty(m)
    for j in range(todo.shape[0]):
        k = todo[j]
        for i in range(m):
            rw[i] = _finite(r[k, i] * w[k, i])
            for a in range(6):
                aw[i, a] = _finite(A[k, i, a] * w[k, i])
        tr = 0.0
        for a in range(6):
            s = 0.0
            for i in range(m):
                s += aw[i, a] * rw[i]
            b[a, 0] = s
            for c in range(a, 6):
                s = 0.0
                for i in range(m):
                    s += aw[i, a] * aw[i, c]
                H[a, c] = s
                H[c, a] = s
            tr += H[a, a]
        for a in range(6):
            H[a, a] += lam[k] * H[a, a] + tikhonov * (tr + 1.0)
        rhs = b.copy()
        if not _solve_into(H, rhs):
            return False
        d = 0.0
        for a in range(6):
            step[j, a] = -rhs[a, 0]
            d += b[a, 0] * rhs[a, 0]
        dec[j] = d
    return True


@jit
def eliminate(Aw: np.ndarray, Bw: np.ndarray, rw: np.ndarray, tikhonov: float,
              H_inv: np.ndarray, X: np.ndarray, x_r: np.ndarray,
              Bt: np.ndarray) -> bool:  # fmt: skip
    """The pose elimination of :func:`~.schur.linearize` per sample k: ``H = Aw^T Aw`` with
    the Tikhonov term of :func:`~.schur.batched_inverse`, ``H_inv``, ``X = H^-1 Aw^T Bw``,
    ``x_r = H^-1 Aw^T rw``, ``Bt = Bw - Aw X``. Row by row, skipping the zeros of the compact
    B (a few nonzeros per row). False if a block is singular."""
    N, m, q = Bw.shape
    H = np.empty((6, 6))
    rhs = np.empty((6, 6 + q + 1))
    for k in range(N):
        H[:, :] = 0.0
        rhs[:, :] = 0.0
        for i in range(m):
            r_i = rw[k, i]
            for a in range(6):
                v = Aw[k, i, a]
                if v == 0.0:
                    continue
                for c in range(a, 6):
                    H[a, c] += v * Aw[k, i, c]
                rhs[a, 6 + q] += v * r_i
            for c in range(q):
                b = Bw[k, i, c]
                if b != 0.0:
                    for a in range(6):
                        rhs[a, 6 + c] += Aw[k, i, a] * b
        tr = 0.0
        for a in range(6):
            tr += H[a, a]
            for c in range(a + 1, 6):
                H[c, a] = H[a, c]
        for a in range(6):
            H[a, a] += tikhonov * tr + tikhonov
            rhs[a, a] = 1.0
        if not _solve_into(H, rhs):
            return False
        for a in range(6):
            for c in range(6):
                H_inv[k, a, c] = rhs[a, c]
            for c in range(q):
                X[k, a, c] = rhs[a, 6 + c]
            x_r[k, a] = rhs[a, 6 + q]
        for i in range(m):
            for c in range(q):
                s = Bw[k, i, c]
                for a in range(6):
                    s -= Aw[k, i, a] * rhs[a, 6 + c]
                Bt[k, i, c] = s
    return True
