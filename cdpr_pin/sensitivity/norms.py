"""Induced matrix norm ||M||_{inf,2}, computed exactly by enumerating the vertices of the cube.

The thesis (Ch. 4, Eqs. 4.38-4.45) bounds the effect of box-bounded perturbations (each
component in [-1, 1]) on a vector through the induced norm

    ||M||_{inf,2} = max_{||x||_inf <= 1} ||M x||_2,

see the thesis's reference [28]. Because x -> ||M x||_2 is convex, its maximum over the cube is
attained at a vertex s in {-1, 1}^m, and since s and -s give the same value, the 2^(m-1) vertices
with s[0] = +1 suffice. Computing this norm is NP-hard in general (Rohn 2000), so the
enumeration is refused for m > 20.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cdpr_pin.exceptions import ConfigurationError

__all__ = ["MAX_COLUMNS", "norm_inf_2", "sign_vertices"]

#: Largest number of columns accepted by :func:`norm_inf_2` (2^19 vertices).
MAX_COLUMNS = 20

# Upper bound on the number of entries of one (chunk, k, 2^(m-1)) product array.
_CHUNK_ENTRIES = 1 << 22


@cache
def _sign_matrix(m: int) -> np.ndarray:
    """Cached read-only (m, 2^(m-1)) matrix of the cube vertices with first entry +1."""
    n_vertices = 1 << (m - 1)
    codes = np.arange(n_vertices, dtype=np.int64)
    bits = (codes[None, :] >> np.arange(m - 1, dtype=np.int64)[:, None]) & 1
    signs = np.ones((m, n_vertices), dtype=float)
    signs[1:] = 1.0 - 2.0 * bits
    signs.flags.writeable = False
    return signs


def sign_vertices(m: int) -> np.ndarray:
    """Return the 2^(m-1) cube vertices with first entry +1, as columns.

    Parameters
    ----------
    m : int
        Dimension of the cube, ``1 <= m <= MAX_COLUMNS``.

    Returns
    -------
    numpy.ndarray
        Read-only array of shape ``(m, 2**(m - 1))`` with entries in {-1, +1}; one of each pair
        of opposite vertices ``s, -s`` appears.
    """
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or not 1 <= m <= MAX_COLUMNS:
        raise ConfigurationError(f"m must be an integer in [1, {MAX_COLUMNS}], got {m!r}")
    return _sign_matrix(int(m))


def _validate(M: ArrayLike) -> np.ndarray:
    try:
        arr = np.asarray(M)
    except Exception as exc:  # ragged nested sequences and the like
        raise ConfigurationError(f"M is not a numeric array: {exc}") from exc
    if arr.dtype == bool or not np.issubdtype(arr.dtype, np.number):
        raise ConfigurationError(f"M must be a real numeric array, got dtype {arr.dtype}")
    if np.iscomplexobj(arr):
        raise ConfigurationError("M must be real, got a complex array")
    if arr.ndim < 2:
        raise ConfigurationError(f"M must have shape (k, m) or (..., k, m), got {arr.shape}")
    k, m = arr.shape[-2:]
    if k == 0 or m == 0:
        raise ConfigurationError(f"M must have k >= 1 rows and m >= 1 columns, got {arr.shape}")
    if m > MAX_COLUMNS:
        raise ConfigurationError(
            f"m = {m} columns would need 2^{m - 1} vertices; computing ||M||_inf,2 is NP-hard "
            f"(Rohn 2000), so exact enumeration is limited to m <= {MAX_COLUMNS}"
        )
    arr = arr.astype(float, copy=False)
    if not np.all(np.isfinite(arr)):
        raise ConfigurationError("M contains NaN or infinite entries")
    return arr


def norm_inf_2(M: ArrayLike, return_vertex: bool = False) -> Any:
    """Exact induced norm ``||M||_{inf,2} = max_{||x||_inf <= 1} ||M x||_2``.

    Used by the thesis in Ch. 4 (Eqs. 4.38-4.45; its reference [28]) to bound the image of a
    box of perturbations. The maximum of the convex function ``||M x||_2`` over the cube is
    attained at a vertex, so the norm is ``max_{s in {-1,1}^m} ||M s||_2``; the 2^(m-1) vertices
    with ``s[0] = +1`` are enumerated with one matrix product per batch chunk. A single row
    (k == 1) is handled directly: the norm is the 1-norm of the row.

    Parameters
    ----------
    M : array_like
        Real matrix of shape ``(k, m)`` or batch of shape ``(..., k, m)``, finite entries,
        ``1 <= m <= MAX_COLUMNS``.
    return_vertex : bool, optional
        Also return a maximizing sign vector (``-s`` is maximizing as well).

    Returns
    -------
    norm : float or numpy.ndarray
        The norm; a float for a single matrix, an array of shape ``M.shape[:-2]`` for a batch.
    vertex : numpy.ndarray
        Only if ``return_vertex``: maximizing sign vector(s), shape ``M.shape[:-2] + (m,)``.

    Raises
    ------
    ConfigurationError
        Non-real, non-finite or empty input, or more than ``MAX_COLUMNS`` columns (the problem
        is NP-hard, Rohn 2000).
    """
    arr = _validate(M)
    batch_shape = arr.shape[:-2]
    k, m = arr.shape[-2:]
    flat = arr.reshape(-1, k, m)
    n = flat.shape[0]
    if k == 1:
        rows = flat[:, 0, :]
        norms = np.abs(rows).sum(axis=-1)
        vertices = np.where(rows >= 0.0, 1.0, -1.0)
    else:
        signs = _sign_matrix(m)
        n_vertices = signs.shape[1]
        norms = np.empty(n)
        best = np.empty(n, dtype=np.int64)
        chunk = max(1, _CHUNK_ENTRIES // (k * n_vertices))
        for start in range(0, n, chunk):
            images = flat[start : start + chunk] @ signs  # (chunk, k, n_vertices)
            squared = np.einsum("nkv,nkv->nv", images, images)
            idx = np.argmax(squared, axis=-1)
            best[start : start + chunk] = idx
            norms[start : start + chunk] = np.sqrt(
                np.take_along_axis(squared, idx[:, None], 1)[:, 0]
            )
        vertices = signs[:, best].T
    if batch_shape:
        norms = norms.reshape(batch_shape)
        vertices = vertices.reshape((*batch_shape, m))
    else:
        norms = float(norms[0])
        vertices = vertices[0].copy()
    if return_vertex:
        return norms, vertices
    return norms
