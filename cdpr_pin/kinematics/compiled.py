"""Optional compiled (numba) twin of the fixed-tilt rows of the fast kernel
(:meth:`cdpr_pin.kinematics.fast.FastKinematics.tilt_with` and
:meth:`~cdpr_pin.kinematics.fast.FastKinematics.yaw_rows`), for the compiled direct-kinematics
solve of :mod:`cdpr_pin.dk.compiled`; tested against them (tests/test_dk_compiled.py).

Same formulas, Eqs. (2.1), (2.3), (2.6), (2.10), (2.18)-(2.23) (the length and tangency by
the fast kernel's own :func:`~cdpr_pin.kinematics.fast.tangent`, compiled): per cable
``a' = Rz(psi) b``, ``b = Ry(theta) Rx(phi) a'_P``; the weighted rows
``[t, (a' x t)_z | l - l_meas]`` and ``[w, (a' x w)_z] / (u . varrho) | wrap(sigma -
sigma_meas)``.

``numba`` is an optional dependency: without it :data:`AVAILABLE` is False and nothing here is
compiled (the pure-Python kernel serves every solve).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from cdpr_pin.kinematics.cables import SINGULAR_TOL
from cdpr_pin.kinematics.fast import tangent

try:  # optional dependency
    import numba

    AVAILABLE = True
except ImportError:  # pragma: no cover (numba installed in the test environment)
    AVAILABLE = False

__all__ = ["AVAILABLE", "batch_rows", "jit", "pose_rows_into", "tilt_rows", "yaw_rows_into"]

_PI, _TWO_PI = math.pi, 2.0 * math.pi


def jit(function: Callable) -> Callable:
    """``numba.njit`` (cached on disk, NumPy error model: division by zero gives inf/nan as in
    the array code) when numba is installed, else the plain Python function."""
    if not AVAILABLE:  # pragma: no cover
        return function
    return numba.njit(cache=True, error_model="numpy")(function)


#: The fast kernel's one-cable tangent (Eqs. 2.18-2.23), compiled: the same code, one home.
_tangent = jit(tangent)


@jit
def tilt_rows(C: np.ndarray, phi: float, theta: float) -> np.ndarray:
    """(n, 17) :meth:`FastKinematics.tilt_with` rows of the constants ``C`` (n, 18): the rows
    of :meth:`FastKinematics.tilt_constants` flattened (``a'_P (3), d_z, d_x, d_y, i, j, k (9),
    r, w_l, w_s``)."""
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    n = C.shape[0]
    T = np.empty((n, 17))
    for i in range(n):
        ax, ay, az, dz = C[i, 0], C[i, 1], C[i, 2], C[i, 3]
        u = sf * ay + cf * az
        T[i, 0] = ct * ax + st * u
        T[i, 1] = cf * ay - sf * az
        T[i, 2] = ct * u - st * ax - dz
        T[i, 3:] = C[i, 4:]
    return T


@jit
def yaw_rows_into(
    x: np.ndarray,
    T: np.ndarray,
    lengths: np.ndarray,
    swivel: np.ndarray,
    use_l: bool,
    use_s: bool,
    out: np.ndarray,
) -> bool:
    """:meth:`FastKinematics.yaw_rows` at ``x = (x, y, z, psi)`` into ``out`` (m, 5): the
    length rows, then the swivel rows. Returns False at a singular pose (anchor on a swivel
    axis or inside a pulley circle; ``out`` is then incomplete)."""
    px, py, pz, psi = x[0], x[1], x[2], x[3]
    cp, sp = math.cos(psi), math.sin(psi)
    n = T.shape[0]
    for k in range(n):
        bx, by, bzd, dx, dy = T[k, 0], T[k, 1], T[k, 2], T[k, 3], T[k, 4]
        ix, iy, iz, jx, jy, jz = T[k, 5], T[k, 6], T[k, 7], T[k, 8], T[k, 9], T[k, 10]
        kx, ky, kz, r, w_l, w_s = T[k, 11], T[k, 12], T[k, 13], T[k, 14], T[k, 15], T[k, 16]
        wx, wy = cp * bx - sp * by, sp * bx + cp * by  # a' = Rz(psi) b
        vx, vy, vz = wx + px - dx, wy + py - dy, bzd + pz  # varrho = a - d
        vi, vj = ix * vx + iy * vy + iz * vz, jx * vx + jy * vy + jz * vz
        vu = math.hypot(vi, vj)
        if vu < SINGULAR_TOL:
            return False
        if use_l:
            vk = kx * vx + ky * vy + kz * vz
            if math.hypot(vu - r, vk) - r < SINGULAR_TOL:  # tangent() would raise
                return False
            _, length, c_p, s_p, _ = _tangent(vu, vk, r)  # Eqs. (2.18)-(2.23)
            s_t = s_p * w_l / vu
            t0, t1, t2 = s_t * vi, s_t * vj, -c_p * w_l  # Eq. (2.6), weighted
            tx, ty = t0 * ix + t1 * jx + t2 * kx, t0 * iy + t1 * jy + t2 * ky
            out[k, 0], out[k, 1], out[k, 2] = tx, ty, t0 * iz + t1 * jz + t2 * kz
            out[k, 3], out[k, 4] = ty * wx - tx * wy, (length - lengths[k]) * w_l
        if use_s:
            row = n + k if use_l else k
            c = w_s / (vu * vu)
            a, b = -vj * c, vi * c  # w / (u . varrho), Eq. (2.3), weighted
            tx, ty = a * ix + b * jx, a * iy + b * jy
            res = _PI - (_PI - math.atan2(vj, vi) + swivel[k]) % _TWO_PI  # Eq. (2.10), wrapped
            out[row, 0], out[row, 1], out[row, 2] = tx, ty, a * iz + b * jz
            out[row, 3], out[row, 4] = ty * wx - tx * wy, res * w_s
    return True


@jit
def pose_rows_into(
    zetas: np.ndarray,
    R: np.ndarray,
    H: np.ndarray,
    C: np.ndarray,
    jacobians: bool,
    lengths: np.ndarray,
    swivel: np.ndarray,
    J_l: np.ndarray,
    J_s: np.ndarray,
) -> None:
    """Lengths and swivel angles (N, n) and, with ``jacobians``, their proper Jacobian rows
    ``J = xi D`` (N, n, 6) of N poses (the vectorized reference:
    :func:`cdpr_pin.kinematics.closed_forms.pose_rows`, Eqs. 2.1, 2.3-2.6, 2.10, 2.18-2.23,
    2.34, 2.46, 2.51, 2.53): one compiled loop over poses and cables.

    ``R``, ``H`` (N, 3, 3): R(eps) and H(eps) of the poses' angles (any parametrization);
    ``C`` (n, 16): per cable ``a'_P, d, x_i, y_i, z_i, r`` (:attr:`FastKinematics.cables`).
    A cable whose anchor is on its swivel axis or inside its pulley circle gets NaN lengths
    and rows (the reference gives NaN/inf there with ``check=False``)."""
    N, n = zetas.shape[0], C.shape[0]
    nan = math.nan
    for k in range(N):
        px, py, pz = zetas[k, 0], zetas[k, 1], zetas[k, 2]
        for i in range(n):
            ax, ay, az = C[i, 0], C[i, 1], C[i, 2]
            wx = R[k, 0, 0] * ax + R[k, 0, 1] * ay + R[k, 0, 2] * az  # a' = R a'_P
            wy = R[k, 1, 0] * ax + R[k, 1, 1] * ay + R[k, 1, 2] * az
            wz = R[k, 2, 0] * ax + R[k, 2, 1] * ay + R[k, 2, 2] * az
            vx, vy, vz = wx + px - C[i, 3], wy + py - C[i, 4], wz + pz - C[i, 5]  # varrho
            ix, iy, iz, jx, jy, jz = C[i, 6], C[i, 7], C[i, 8], C[i, 9], C[i, 10], C[i, 11]
            kx, ky, kz, r = C[i, 12], C[i, 13], C[i, 14], C[i, 15]
            vi, vj = ix * vx + iy * vy + iz * vz, jx * vx + jy * vy + jz * vz
            vk = kx * vx + ky * vy + kz * vz
            vu = math.hypot(vi, vj)
            swivel[k, i] = math.atan2(vj, vi)  # Eq. (2.10)
            if vu < SINGULAR_TOL or math.hypot(vu - r, vk) - r < SINGULAR_TOL:
                lengths[k, i] = nan
                if jacobians:
                    J_l[k, i, :] = nan
                    J_s[k, i, :] = nan
                continue
            _, length, c_p, s_p, _ = _tangent(vu, vk, r)  # Eqs. (2.18)-(2.23)
            lengths[k, i] = length
            if not jacobians:
                continue
            cs, ss = vi / vu, vj / vu
            t0, t1, t2 = s_p * cs, s_p * ss, -c_p  # t, pulley frame (Eq. 2.6)
            tx, ty, tz = t0 * ix + t1 * jx + t2 * kx, t0 * iy + t1 * jy + t2 * ky, (
                t0 * iz + t1 * jz + t2 * kz)  # fmt: skip
            s0, s1 = -ss / vu, cs / vu  # w / (u . varrho), pulley frame (Eq. 2.3)
            sx, sy, sz = s0 * ix + s1 * jx, s0 * iy + s1 * jy, s0 * iz + s1 * jz
            _rows_into(wx, wy, wz, tx, ty, tz, H, k, J_l[k, i])  # Eqs. (2.46), (2.51)
            _rows_into(wx, wy, wz, sx, sy, sz, H, k, J_s[k, i])  # Eqs. (2.34), (2.53)


@jit
def _rows_into(wx: float, wy: float, wz: float, vx: float, vy: float, vz: float,
               H: np.ndarray, k: int, out: np.ndarray) -> None:  # fmt: skip
    """``out`` (6,) = ``[v, (a' x v) H_k]``: the proper row of twist row ``[v, a' x v]``."""
    cx, cy, cz = wy * vz - wz * vy, wz * vx - wx * vz, wx * vy - wy * vx
    out[0], out[1], out[2] = vx, vy, vz
    for c in range(3):
        out[3 + c] = cx * H[k, 0, c] + cy * H[k, 1, c] + cz * H[k, 2, c]


def batch_rows(zetas: np.ndarray, orientation: Any, cables: Any,
               jacobians: bool = True) -> tuple[np.ndarray, ...]:  # fmt: skip
    """:func:`pose_rows_into` of poses ``zetas`` (N, 6) in ``orientation`` (a
    :class:`~cdpr_pin.kinematics.orientation.Parametrization`) for the per-cable constants
    ``cables`` (:attr:`FastKinematics.cables`): ``(lengths, swivel (N, n), R, H (N, 3, 3),
    J_l, J_s (N, n, 6))`` (the Jacobians (0, n, 6) without ``jacobians``)."""
    zetas = np.ascontiguousarray(zetas, dtype=float)
    N = len(zetas)
    C = np.array(cables, dtype=float)
    n = len(C)
    R, H = orientation.matrix_and_H(zetas[:, 3:])
    R, H = np.ascontiguousarray(R).reshape(N, 3, 3), np.ascontiguousarray(H).reshape(N, 3, 3)
    lengths, swivel = np.empty((N, n)), np.empty((N, n))
    shape = (N, n, 6) if jacobians else (0, n, 6)
    J_l, J_s = np.empty(shape), np.empty(shape)
    pose_rows_into(zetas, R, H, C, jacobians, lengths, swivel, J_l, J_s)
    return lengths, swivel, R, H, J_l, J_s
