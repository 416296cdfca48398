"""Closed-form twist Jacobians of the thesis, vectorized over poses and cables.

These are the formulas of Eqs. (2.34), (2.41), (2.46) and (2.61)-(2.82) written with the
anchor vector ``a' = R a'_P`` (world axes). The :class:`~cdpr_pin.model.robot.Robot` builds its
single-pose Jacobians from Pinocchio's frame Jacobians; the batch path uses these closed
forms (no per-pose Pinocchio call) and the tests check that both agree.
"""

from __future__ import annotations

import numpy as np

from cdpr_pin.kinematics.cables import CableGeometry
from cdpr_pin.kinematics.orientation import skew


def _xi(vec, a_rel, scale=None):
    xi = np.concatenate([vec, np.cross(a_rel, vec)], axis=-1)
    return xi if scale is None else xi / scale[..., None]


def xi_vectors(g: CableGeometry, a_rel):
    """xi_sigma, xi_psi, xi_l, xi_u (..., n, 6) of Eqs. (2.34), (2.41), (2.46), (2.61).

    ``a_rel`` (..., n, 3) is ``a'_i = a_i - p`` in world axes.
    """
    return (
        _xi(g.w, a_rel, g.varrho_u),
        _xi(g.n, a_rel, g.rho_norm),
        _xi(g.t, a_rel),
        _xi(g.u, a_rel),
    )


def _A_block(a_rel, vec):
    """[[0, 0], [0, skew(a') skew(vec)]] (..., n, 6, 6) of Eqs. (2.64), (2.72), (2.81)."""
    out = np.zeros((*vec.shape[:-1], 6, 6))
    out[..., 3:, 3:] = skew(a_rel) @ skew(vec)
    return out


def outer(x, y):
    return x[..., :, None] * y[..., None, :]


def xi_prime(g: CableGeometry, a_rel, radius):
    """xi'_sigma, xi'_psi, xi'_l (..., n, 6, 6): ``x_ddot = v^T xi' v + xi . v_dot``.

    Eq. (2.64), Eq. (2.72) and Eq. (2.81) with the erratum ``A_t = [[0,0],[0, skew(a')
    skew(t)]]`` (the thesis prints ``skew(a') t``).
    """
    xs, xp, xl, xu = xi_vectors(g, a_rel)
    vu = g.varrho_u[..., None, None]
    rn = g.rho_norm[..., None, None]
    cos_psi = np.cos(g.tangency)[..., None, None]
    sin_psi = np.sin(g.tangency)[..., None, None]
    r = np.broadcast_to(radius, g.tangency.shape)[..., None, None]
    xs_p = (-2.0 * outer(xu, xs) + _A_block(a_rel, g.w)) / vu
    xp_p = (
        vu * cos_psi * outer(xs, xs)
        - r * outer(xp, xp)
        - 2.0 * outer(xl, xp)
        + _A_block(a_rel, g.n)
    ) / rn
    xl_p = sin_psi * vu * outer(xs, xs) + rn * outer(xp, xp) + _A_block(a_rel, g.t)
    return xs_p, xp_p, xl_p
