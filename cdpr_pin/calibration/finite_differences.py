"""Backward finite differences of any order of accuracy for the first derivative.

Thesis Appendix A, Eq. A.9: on a uniform grid of step h,

    f'(t_k) ~ (1/h) sum_{j=0..N} c_j f(t_{k-j}),

with an error O(h^N). The coefficients solve the Vandermonde system obtained by Taylor expansion,
sum_j c_j (-j)^p = p! delta_{p,1} for p = 0..N. Note that the thesis's Eq. A.12 is a typo: the
coefficient vector C has N + 1 entries c_0..c_N. The exact solution has the closed form

    c_0 = sum_{j=1..N} 1/j,    c_j = (-1)^j binom(N, j) / j  (j >= 1),

computed here in exact rational arithmetic; :func:`vandermonde_coefficients` solves the system
itself (also exactly) so the closed form can be checked against it.
"""

from __future__ import annotations

from fractions import Fraction
from math import comb
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from cdpr_pin.exceptions import ConfigurationError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = [
    "backward_coefficients",
    "backward_coefficients_exact",
    "backward_derivative",
    "backward_difference_matrix",
    "vandermonde_coefficients",
]


def _check_order(order: object) -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise ConfigurationError(f"order must be an integer >= 1, got {order!r}")
    return int(order)


def _check_dt(dt: float) -> float:
    try:
        value = float(dt)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(f"dt must be a real number, got {dt!r}") from exc
    if not np.isfinite(value) or value <= 0.0:
        raise ConfigurationError(f"dt must be finite and > 0, got {dt!r}")
    return value


def backward_coefficients_exact(order: int) -> tuple[Fraction, ...]:
    """Exact backward-difference coefficients ``(c_0, ..., c_N)`` from the closed form.

    Parameters
    ----------
    order : int
        Order of accuracy N >= 1.

    Returns
    -------
    tuple of fractions.Fraction
        ``c_0 = H_N`` (harmonic number) and ``c_j = (-1)^j binom(N, j) / j`` for ``j >= 1``.
    """
    n = _check_order(order)
    rest = [Fraction((-1) ** j * comb(n, j), j) for j in range(1, n + 1)]
    return (sum((Fraction(1, j) for j in range(1, n + 1)), Fraction(0)), *rest)


def vandermonde_coefficients(order: int) -> tuple[Fraction, ...]:
    """Solve the Vandermonde system ``sum_j c_j (-j)^p = p! delta_{p,1}`` exactly.

    Gauss-Jordan elimination in rational arithmetic (thesis Appendix A); slower than the closed
    form of :func:`backward_coefficients_exact`, which it is meant to cross-check.

    Parameters
    ----------
    order : int
        Order of accuracy N >= 1.

    Returns
    -------
    tuple of fractions.Fraction
        The N + 1 coefficients ``c_0..c_N``.
    """
    n = _check_order(order)
    size = n + 1
    # Row p: sum_j (-j)^p c_j = p! delta_{p,1} (0^0 = 1); augmented column last.
    a = [[Fraction((-j) ** p) for j in range(size)] + [Fraction(int(p == 1))] for p in range(size)]
    for col in range(size):
        pivot = next(r for r in range(col, size) if a[r][col] != 0)
        a[col], a[pivot] = a[pivot], a[col]
        inv = 1 / a[col][col]
        a[col] = [v * inv for v in a[col]]
        for r in range(size):
            if r != col and a[r][col] != 0:
                f = a[r][col]
                a[r] = [v - f * w for v, w in zip(a[r], a[col])]
    return tuple(row[-1] for row in a)


def backward_coefficients(order: int) -> np.ndarray:
    """Backward-difference weights for ``f'(t_k) ~ (1/h) sum_j c_j f(t_{k-j})`` (Eq. A.9).

    Parameters
    ----------
    order : int
        Order of accuracy N >= 1.

    Returns
    -------
    numpy.ndarray
        Shape ``(N + 1,)``; ``c[j]`` is the weight of sample ``k - j``. Rounded from the exact
        rational values. E.g. N = 2 gives ``[3/2, -2, 1/2]``.
    """
    return np.array([float(c) for c in backward_coefficients_exact(order)])


def backward_derivative(samples: ArrayLike, dt: float, order: int) -> np.ndarray:
    """First derivative by backward differences at every sample ``k >= order``.

    Parameters
    ----------
    samples : array_like
        Samples ``f(t_0), f(t_1), ...`` along axis 0, shape ``(n_samples, ...)`` with
        ``n_samples >= order + 1``.
    dt : float
        Uniform grid step h > 0.
    order : int
        Order of accuracy N >= 1.

    Returns
    -------
    numpy.ndarray
        Shape ``(n_samples - order, ...)``; row ``i`` is the derivative at sample ``order + i``.
    """
    n = _check_order(order)
    h = _check_dt(dt)
    f = np.asarray(samples)
    if f.ndim < 1:
        raise ConfigurationError("samples must have at least one dimension (time along axis 0)")
    if not (np.issubdtype(f.dtype, np.number) and f.dtype != bool):
        raise ConfigurationError(f"samples must be numeric, got dtype {f.dtype}")
    n_samples = f.shape[0]
    if n_samples < n + 1:
        raise ConfigurationError(f"order {n} needs at least {n + 1} samples, got {n_samples}")
    c = backward_coefficients(n)
    out = c[0] * f[n:]
    for j in range(1, n + 1):
        out = out + c[j] * f[n - j : n_samples - j]
    return out / h


def backward_difference_matrix(n_samples: int, dt: float, order: int) -> sp.csr_matrix:
    """Sparse backward-difference operator: ``D @ f == backward_derivative(f, dt, order)``.

    Parameters
    ----------
    n_samples : int
        Number of samples, ``>= order + 1``.
    dt : float
        Uniform grid step h > 0.
    order : int
        Order of accuracy N >= 1.

    Returns
    -------
    scipy.sparse.csr_matrix
        Shape ``(n_samples - order, n_samples)``; row ``i`` gives the derivative at sample
        ``order + i`` and holds ``c_j / h`` in column ``order + i - j``.
    """
    n = _check_order(order)
    h = _check_dt(dt)
    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)):
        raise ConfigurationError(f"n_samples must be an integer, got {n_samples!r}")
    if n_samples < n + 1:
        raise ConfigurationError(f"order {n} needs at least {n + 1} samples, got {n_samples}")
    n_rows = int(n_samples) - n
    c = backward_coefficients(n) / h
    rows = np.repeat(np.arange(n_rows), n + 1)
    cols = (np.arange(n_rows)[:, None] + n - np.arange(n + 1)[None, :]).ravel()
    data = np.tile(c, n_rows)
    return sp.csr_matrix((data, (rows, cols)), shape=(n_rows, int(n_samples)))
