"""Complex-step-safe elementary functions: exact first derivatives through numpy code.

In *complex-step* arithmetic a real input ``x`` carries a tangent ``dx`` as ``x + i h dx``
with ``h =`` :data:`STEP` (1e-30); any analytic expression then returns ``f(x) + i h f'(x)
dx`` up to ``O(h^2)`` (1e-60): forward-mode differentiation without a tape, with no step-size
trade-off and no cancellation (``tangent(z) = Im(z) / h``).

Rules for code that may run in this mode: only analytic operations (``+ - * /``, powers,
``sqrt`` of values with a positive real part, ``sin``, ``cos``, ``exp``, ``einsum``, matrix
products, ``numpy.linalg.solve``), no ``abs``, ``conj``, ``hypot``, ``arctan2``, ``arccos``
and no comparisons on complex values (compare ``numpy.real`` parts), arrays allocated with
the input's dtype (:func:`as_float`). This module supplies the non-analytic functions with
the correct first-order tangent. For real input each function *is* the numpy function (one
``iscomplexobj`` test more), so real code keeps its results and its speed.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

STEP = 1e-30  # complex-step size h (anything far below sqrt(eps) |x| works)
_NATIVE = (np.dtype(float), np.dtype(complex))

__all__ = ["STEP", "arccos", "as_float", "atan2", "hypot", "seed", "tangent"]


def _is_complex(x: ArrayLike) -> bool:
    dtype = getattr(x, "dtype", None)
    return dtype.kind == "c" if dtype is not None else np.iscomplexobj(x)


def as_float(x: ArrayLike) -> np.ndarray:
    """``x`` as a float array, or as a complex array if it already carries tangents."""
    if type(x) is np.ndarray and x.dtype in _NATIVE:
        return x
    return np.asarray(x, dtype=complex if _is_complex(x) else float)


def atan2(y: ArrayLike, x: ArrayLike) -> np.ndarray:
    """``numpy.arctan2(y, x)``; for complex input with the tangent ``(x dy - y dx) / (x^2 +
    y^2)`` in the imaginary part."""
    if not (_is_complex(y) or _is_complex(x)):
        return np.arctan2(y, x)
    yr, yi, xr, xi = np.real(y), np.imag(y), np.real(x), np.imag(x)
    return np.arctan2(yr, xr) + 1j * (xr * yi - yr * xi) / (xr * xr + yr * yr)


def hypot(x: ArrayLike, y: ArrayLike) -> np.ndarray:
    """``numpy.hypot(x, y)``; for complex input with the tangent ``(x dx + y dy) / r``."""
    if not (_is_complex(x) or _is_complex(y)):
        return np.hypot(x, y)
    xr, xi, yr, yi = np.real(x), np.imag(x), np.real(y), np.imag(y)
    r = np.hypot(xr, yr)
    return r + 1j * (xr * xi + yr * yi) / r


def arccos(x: ArrayLike) -> np.ndarray:
    """``numpy.arccos(x)``; for complex input (``|Re x| < 1``) with the tangent
    ``-dx / sqrt(1 - x^2)``."""
    if not _is_complex(x):
        return np.arccos(x)
    xr, xi = np.real(x), np.imag(x)
    return np.arccos(xr) - 1j * xi / np.sqrt(1.0 - xr * xr)


def seed(x: ArrayLike, directions: ArrayLike) -> np.ndarray:
    """Complex copies ``x + i h d`` (D, ...) of ``x`` (...) for directions ``d`` (D, ...)."""
    return np.asarray(x, dtype=float)[None] + 1j * STEP * np.asarray(directions, dtype=float)


def tangent(z: ArrayLike) -> np.ndarray:
    """The tangent carried by a complex-step value: ``Im(z) / h`` (0 for real ``z``)."""
    return np.imag(z) / STEP
