"""Small spatial helpers written once: angle wrapping, RPY rotation entries and the geodesic
angle between rotations (scalar arithmetic for the single-pose hot paths)."""

from __future__ import annotations

import math

import numpy as np

sin, cos = math.sin, math.cos


def wrap_angle(angle):
    """Angle(s) wrapped to (-pi, pi] [rad]."""
    return np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2.0 * np.pi)


def rpy_matrix(eps) -> np.ndarray:
    """``R = Rz(psi) Ry(theta) Rx(phi)`` (3, 3) of one RPY triple (Eq. 2.1, corrected)."""
    return np.array(_rpy_entries(*(float(e) for e in eps))).reshape(3, 3)


def _rpy_entries(phi: float, theta: float, psi: float) -> tuple:
    cf, sf, ct, st, cp, sp = cos(phi), sin(phi), cos(theta), sin(theta), cos(psi), sin(psi)
    return (
        cp * ct,
        cp * st * sf - sp * cf,
        cp * st * cf + sp * sf,
        sp * ct,
        sp * st * sf + cp * cf,
        sp * st * cf - cp * sf,
        -st,
        ct * sf,
        ct * cf,
    )


def rotation_angle(R_a, R_b) -> float:
    """Geodesic angle between two rotations (3, 3) [rad], accurate near 0 (atan2 form)."""
    M = R_a.T @ R_b
    s = 0.5 * math.sqrt(
        (M[2, 1] - M[1, 2]) ** 2 + (M[0, 2] - M[2, 0]) ** 2 + (M[1, 0] - M[0, 1]) ** 2
    )
    return math.atan2(s, 0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1.0))


def rpy_rotation_angle(eps_a, eps_b) -> float:
    """:func:`rotation_angle` of two RPY triples, in scalar arithmetic (a few us): with the rows
    a_k, b_k of R_a, R_b, ``trace(R_a^T R_b) = sum_k a_k . b_k`` and the axis part of
    ``R_a^T R_b`` is ``-sum_k a_k x b_k``."""
    eps_a = eps_a if type(eps_a) is list else list(map(float, eps_a))  # lists: Python floats
    eps_b = eps_b if type(eps_b) is list else list(map(float, eps_b))
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = _rpy_entries(*eps_a)
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = _rpy_entries(*eps_b)
    sx = a1 * b2 - a2 * b1 + a4 * b5 - a5 * b4 + a7 * b8 - a8 * b7
    sy = a2 * b0 - a0 * b2 + a5 * b3 - a3 * b5 + a8 * b6 - a6 * b8
    sz = a0 * b1 - a1 * b0 + a3 * b4 - a4 * b3 + a6 * b7 - a7 * b6
    trace = a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3 + a4 * b4 + a5 * b5 + a6 * b6 + a7 * b7 + a8 * b8
    return math.atan2(0.5 * math.sqrt(sx * sx + sy * sy + sz * sz), 0.5 * (trace - 1.0))
