"""Symmetric positive-definite block-tridiagonal systems (the normal equations of a
fixed-interval smoother): block ``L D L^T`` factorization, solve, and the selected inverse
(diagonal and first off-diagonal blocks of ``H^-1``, the smoothed covariances).

``H`` is given by its diagonal blocks ``A`` (K, d, d) and upper blocks ``B`` (K-1, d, d),
``B[k] = H[k, k+1]`` (so ``H[k+1, k] = B[k]^T``). With ``S_0 = A_0``,
``G_k = S_k^-1 B_k`` and ``S_{k+1} = A_{k+1} - B_k^T G_k``:
``H = L D L^T`` with ``D = diag(S_k)`` and unit lower ``L`` (sub-diagonal blocks ``G_k^T``);
``Sigma_{K-1} = S_{K-1}^-1``, ``Sigma_k = S_k^-1 + G_k Sigma_{k+1} G_k^T``,
``Sigma_{k,k+1} = -G_k Sigma_{k+1}`` (the Rauch-Tung-Striebel recursion in information form).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import LinAlgError, solveh_banded
from scipy.linalg.lapack import dpotrf, dpotri

from cdpr_pin.exceptions import SingularPoseError

__all__ = ["BlockFactor", "banded_solve", "factor", "selected_inverse", "solve"]


@dataclass(frozen=True)
class BlockFactor:
    """Block ``L D L^T`` factor: ``S_inv`` (K, d, d) the inverses of ``D``'s blocks and ``G``
    (K-1, d, d)."""

    S_inv: NDArray[np.float64]
    G: NDArray[np.float64]


def factor(A: NDArray[np.float64], B: NDArray[np.float64]) -> BlockFactor:
    """Factor ``H`` (module doc); :class:`SingularPoseError` if it is not positive definite."""
    K, d = A.shape[0], A.shape[1]
    S_inv, G = np.empty((K, d, d)), np.empty((max(K - 1, 0), d, d))
    S = A[0]
    upper = np.triu_indices(d, 1)
    for k in range(K):
        c, info = dpotrf(S, lower=0)
        if info == 0:
            Si, info = dpotri(c, lower=0)
        if info != 0:
            raise SingularPoseError(
                f"smoother normal equations not positive definite at sample {k} of the segment"
            )
        Si[upper[1], upper[0]] = Si[upper]  # dpotri fills the upper triangle
        S_inv[k] = Si
        if k + 1 < K:
            G[k] = Si @ B[k]
            S = A[k + 1] - B[k].T @ G[k]
    return BlockFactor(S_inv, G)


def solve(f: BlockFactor, g: NDArray[np.float64]) -> NDArray[np.float64]:
    """``x = H^-1 g`` for ``g`` (K, d)."""
    K = len(g)
    z = np.array(g, dtype=float)
    for k in range(1, K):
        z[k] -= f.G[k - 1].T @ z[k - 1]
    x = np.einsum("kij,kj->ki", f.S_inv, z)
    for k in range(K - 2, -1, -1):
        x[k] -= f.G[k] @ x[k + 1]
    return x


def selected_inverse(
    f: BlockFactor,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(Sigma, C)``: the diagonal blocks (K, d, d) of ``H^-1`` and its upper blocks
    ``C[k] = (H^-1)[k, k+1]`` (K-1, d, d)."""
    K = len(f.S_inv)
    Sigma, C = np.empty_like(f.S_inv), np.empty_like(f.G)
    Sigma[K - 1] = f.S_inv[K - 1]
    for k in range(K - 2, -1, -1):
        C[k] = -f.G[k] @ Sigma[k + 1]
        Sigma[k] = f.S_inv[k] - C[k] @ f.G[k].T
    return Sigma, C


def banded_solve(
    A: NDArray[np.float64], B: NDArray[np.float64], g: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``x = H^-1 g`` for ``g`` (K, d) or (K, d, r) by LAPACK's banded Cholesky (the fast
    path of a Gauss-Newton step); :class:`SingularPoseError` if ``H`` is not positive
    definite."""
    K, d = A.shape[0], A.shape[1]
    ab = np.zeros((2 * d, K * d))
    a, b = np.tril_indices(d)
    base = d * np.arange(K)[:, None]
    ab[(a - b)[None], base + b[None]] = A[:, a, b]
    if K > 1:
        a, b = (m.ravel() for m in np.indices((d, d)))
        ab[(d + a - b)[None], base[:-1] + b[None]] = B[:, b, a]
    try:
        x = solveh_banded(ab, g.reshape(K * d, -1), lower=True, check_finite=False)
    except LinAlgError as exc:
        raise SingularPoseError("smoother normal equations not positive definite") from exc
    return x.reshape(g.shape)
