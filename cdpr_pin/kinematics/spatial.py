"""Small spatial helpers written once: pose validation, angle wrapping, skew/cross products,
the roll-pitch-yaw rotation entries (Eq. 2.1, corrected) and the geodesic angle between
rotations (scalar arithmetic for the single-pose hot paths)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.kinematics.complex_step import as_float

sin, cos = math.sin, math.cos

__all__ = [
    "as_pose",
    "cross",
    "rotate_components",
    "rotation_angle",
    "rpy_entries",
    "rpy_matrix",
    "rpy_rotation_angle",
    "skew",
    "wrap_angle",
]


def as_pose(zeta: ArrayLike, name: str = "zeta") -> np.ndarray:
    """Validate a pose (6,) or a batch of poses (..., 6): shape and finite values.

    Raises
    ------
    ConfigurationError
        Not numbers, wrong trailing shape, or NaN / inf anywhere (the message names ``name``).
    """
    try:
        arr = np.asarray(zeta, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"{name}: expected numbers [m, rad] of shape (..., 6), got {zeta!r}"
        ) from None
    if arr.shape[-1:] != (6,):
        raise ConfigurationError(f"{name}: expected shape (..., 6), got {arr.shape}")
    total = float(arr.sum())  # NaN or inf anywhere makes the sum non-finite
    if total - total != 0.0:
        raise ConfigurationError(f"{name}: contains NaN or inf: {arr}")
    return arr


def wrap_angle(angle: ArrayLike) -> NDArray[np.float64]:
    """Angle(s) wrapped to (-pi, pi] [rad]."""
    return np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2.0 * np.pi)


def cross(a: NDArray, b: NDArray) -> np.ndarray:
    """``a x b`` over the last axis, (..., 3) broadcast (cheaper than numpy.cross; complex-step
    safe)."""
    a, b = as_float(a), as_float(b)
    out = np.empty(np.broadcast_shapes(a.shape, b.shape), dtype=np.result_type(a, b))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def skew(v: ArrayLike) -> np.ndarray:
    """Skew-symmetric matrix ``[v]_x`` with ``[v]_x w = v x w``; (..., 3) -> (..., 3, 3).

    Raises
    ------
    ConfigurationError
        ``v`` not numeric or without a trailing axis of 3.
    """
    try:
        v = as_float(v)  # complex-step safe
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(f"skew: v must be numeric, got {v!r}") from exc
    if v.shape[-1:] != (3,):
        raise ConfigurationError(f"skew: v must have trailing shape (3,), got {v.shape}")
    out = np.zeros((*v.shape, 3), dtype=v.dtype)
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def rotate_components(R_rows: Any, p_P: NDArray[np.float64]) -> np.ndarray:
    """``R p_P`` component-major (3, N, n) from the entries of R (nested 3 x 3 rows of (N,)
    arrays or floats, :meth:`Parametrization.entries`) and points ``p_P`` (n, 3)."""
    x, y, z = p_P[:, 0], p_P[:, 1], p_P[:, 2]
    return np.stack([_column(r0) * x + _column(r1) * y + _column(r2) * z for r0, r1, r2 in R_rows])


def _column(entry: Any) -> Any:
    return entry[:, None] if isinstance(entry, np.ndarray) else entry


def rpy_entries(c: Any, s: Any) -> list:
    """Rows of ``R = Rz(psi) Ry(theta) Rx(phi)`` (Eq. 2.1, corrected) from the cosines
    ``c = (c_phi, c_theta, c_psi)`` and sines ``s`` (floats or arrays): a nested 3 x 3 list."""
    e = _rpy_row_major(*c, *s)
    return [list(e[0:3]), list(e[3:6]), list(e[6:9])]


def _rpy_row_major(cf: Any, ct: Any, cp: Any, sf: Any, st: Any, sp: Any) -> tuple:
    """The 9 entries of the RPY rotation, row-major (the one home of Eq. 2.1)."""
    return (cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf,
            sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf,
            -st, ct * sf, ct * cf)  # fmt: skip


def _rpy_flat(phi: float, theta: float, psi: float) -> tuple:
    return _rpy_row_major(cos(phi), cos(theta), cos(psi), sin(phi), sin(theta), sin(psi))


def rpy_matrix(eps: Sequence[float] | NDArray[np.float64]) -> np.ndarray:
    """``R = Rz(psi) Ry(theta) Rx(phi)`` (3, 3) of one RPY triple (Eq. 2.1, corrected)."""
    return np.array(_rpy_flat(*(float(e) for e in eps))).reshape(3, 3)


def rotation_angle(R_a: NDArray[np.float64], R_b: NDArray[np.float64]) -> float:
    """Geodesic angle between two rotations (3, 3) [rad], accurate near 0 (atan2 form)."""
    M = R_a.T @ R_b
    s = 0.5 * math.sqrt(
        (M[2, 1] - M[1, 2]) ** 2 + (M[0, 2] - M[2, 0]) ** 2 + (M[1, 0] - M[0, 1]) ** 2
    )
    return math.atan2(s, 0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1.0))


def rpy_rotation_angle(
    eps_a: Sequence[float] | NDArray[np.float64], eps_b: Sequence[float] | NDArray[np.float64]
) -> float:
    """:func:`rotation_angle` of two RPY triples, in scalar arithmetic (a few us): with the rows
    a_k, b_k of R_a, R_b, ``trace(R_a^T R_b) = sum_k a_k . b_k`` and the axis part of
    ``R_a^T R_b`` is ``-sum_k a_k x b_k``."""
    eps_a = eps_a if type(eps_a) is list else list(map(float, eps_a))  # lists: Python floats
    eps_b = eps_b if type(eps_b) is list else list(map(float, eps_b))
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = _rpy_flat(*eps_a)
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = _rpy_flat(*eps_b)
    sx = a1 * b2 - a2 * b1 + a4 * b5 - a5 * b4 + a7 * b8 - a8 * b7
    sy = a2 * b0 - a0 * b2 + a5 * b3 - a3 * b5 + a8 * b6 - a6 * b8
    sz = a0 * b1 - a1 * b0 + a3 * b4 - a4 * b3 + a6 * b7 - a7 * b6
    trace = a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3 + a4 * b4 + a5 * b5 + a6 * b6 + a7 * b7 + a8 * b8
    return math.atan2(0.5 * math.sqrt(sx * sx + sy * sy + sz * sz), 0.5 * (trace - 1.0))
