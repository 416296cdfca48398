"""Cable and swivel-pulley kinematics (thesis Ch. 2), vectorized over cables and poses.

Inputs are the anchor points ``p_WA`` (..., n, 3) and their velocities/accelerations,
which the :class:`~cdpr_pin.model.platform.Platform` gets from Pinocchio; this module adds the
pulley geometry: swivel angle sigma (Eq. 2.10), tangency angle psi (Eq. 2.18), cable
length l (Eq. 2.23) and their first and second time derivatives (Eqs. 2.34-2.82).

Notation per cable: ``i, j, k`` pulley axes x_i, y_i, z_i (world); ``varrho = a - d``;
``u, w`` (Eqs. 2.3-2.4); ``n, t`` (Eqs. 2.5-2.6); ``rho = a - b = |rho| t``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cdpr_pin.exceptions import SingularPoseError

SINGULAR_TOL = 1e-9  # [m] distance of an anchor to the swivel axis / pulley circle


@dataclass(frozen=True)
class CableGeometry:
    """Per-cable geometry at one or many poses; arrays have shape (..., n) or (..., n, 3)."""

    swivel: np.ndarray  # sigma [rad], Eq. (2.10)
    tangency: np.ndarray  # psi [rad], Eq. (2.18)
    lengths: np.ndarray  # l [m], Eq. (2.23), wrapped arc included
    varrho: np.ndarray  # a - d [m]
    u: np.ndarray  # Eq. (2.4)
    w: np.ndarray  # Eq. (2.3), normal to the pulley plane
    n: np.ndarray  # Eq. (2.5), from the pulley centre C to the exit point B
    t: np.ndarray  # Eq. (2.6), cable direction B -> A
    varrho_u: np.ndarray  # u . varrho [m]
    rho_norm: np.ndarray  # |rho| straight part [m], Eq. (2.21)

    def exit_points(self, p_WD, radius) -> np.ndarray:
        """Points B where the cables leave the pulleys, ``d + r (u + n)`` (Eq. 2.12) [m]."""
        return p_WD + np.asarray(radius)[..., None] * (self.u + self.n)


def geometry(p_WA, p_WD, R_WD, radius, check: bool = True) -> CableGeometry:
    """Swivel, tangency angles, lengths and unit vectors from anchor points.

    Parameters
    ----------
    p_WA : (..., n, 3) anchor points in world [m].
    p_WD : (n, 3) pulley points D_i [m]; R_WD : (n, 3, 3) columns x_i, y_i, z_i.
    radius : (n,) pulley radii [m].
    check : raise :class:`SingularPoseError` if sigma or psi is undefined.

    Notes
    -----
    psi is computed as ``atan2(varrho_k, varrho_u - r) + acos(r / |C A|)``, the branch of
    Eq. (2.18) with the positive root (cable wound clockwise); both agree where Eq. (2.18) is
    defined, and this form has no division by ``varrho_u``.
    """
    if not check:  # batch use: singular poses give NaN instead of an exception
        with np.errstate(divide="ignore", invalid="ignore"):
            return _geometry(p_WA, p_WD, R_WD, radius, False)
    if np.ndim(p_WA) == 2 and np.ndim(radius) == 1:  # one pose: scalar loop over the cables
        return pose_geometry(p_WA, p_WD, R_WD, radius)[0]
    return _geometry(p_WA, p_WD, R_WD, radius, True)


_atan2, _hypot, _acos = math.atan2, math.hypot, math.acos
_sqrt, _cos, _sin = math.sqrt, math.cos, math.sin


def pose_geometry(p_WA, p_WD, R_WD, radius) -> tuple[CableGeometry, np.ndarray]:
    """:func:`geometry` of one pose (``p_WA`` (n, 3), checked) and the rate rows (n, 3, 3).

    Row k of ``rates[i]`` maps cable i's anchor velocity to sigma_dot, psi_dot, l_dot for
    k = 0, 1, 2: ``w / (u . varrho)``, ``n / |rho|``, ``t`` (Eqs. 2.34, 2.41, 2.46), so that
    ``rates @ J_anchor`` stacks the rows of Xi_sigma, Xi_psi, Xi_l (Eqs. 2.48-2.50). Same
    formulas as :func:`geometry`, written as a scalar loop over the n <= 5 cables (numpy calls
    on (n,) arrays cost more than the arithmetic): per cable the pulley-frame coordinates of
    u, w, n, t and of the rate rows, then one batched product with the pulley axes gives them
    in world.
    """
    varrho = p_WA - p_WD
    local = (varrho[:, None, :] @ R_WD).tolist()  # R_WD^T varrho: pulley-frame coordinates
    flat: list = []
    for ((vi, vj, vk),), r in zip(local, radius.tolist()):
        vu = _hypot(vi, vj)  # u . varrho
        e = vu - r
        dist_C = _hypot(e, vk)  # |A - C|
        if vu < SINGULAR_TOL or dist_C - r < SINGULAR_TOL:
            _geometry(p_WA, p_WD, R_WD, radius, True)  # raises SingularPoseError
        c_s, s_s = vi / vu, vj / vu
        psi = _atan2(vk, e) + _acos(r / dist_C)  # Eq. (2.18), see geometry
        c_p, s_p = _cos(psi), _sin(psi)
        rho_norm = _sqrt(dist_C * dist_C - r * r)
        a, b, c, d = c_s / vu, s_s / vu, c_p / rho_norm, s_p / rho_norm
        flat += (
            c_s, s_s, 0.0,  # u, Eq. (2.4)
            -s_s, c_s, 0.0,  # w, Eq. (2.3)
            c_p * c_s, c_p * s_s, s_p,  # n, Eq. (2.5)
            -b, a, 0.0,  # w / (u . varrho)
            c * c_s, c * s_s, d,  # n / |rho|
            s_p * c_s, s_p * s_s, -c_p,  # t, Eq. (2.6)
            _atan2(vj, vi), psi, r * (math.pi - psi) + rho_norm, vu, rho_norm,
        )  # fmt: skip
    arr = np.fromiter(flat, float, len(flat)).reshape(-1, 23)
    vectors = arr[:, :18].reshape(-1, 6, 3) @ R_WD.transpose(0, 2, 1)  # rows in world
    swivel, tangency, lengths, varrho_u, rho_norm = arr[:, 18:].T
    u, w, n = vectors[:, 0], vectors[:, 1], vectors[:, 2]
    g = CableGeometry(swivel, tangency, lengths, varrho, u, w, n, vectors[:, 5], varrho_u, rho_norm)
    return g, vectors[:, 3:]


def _geometry(p_WA, p_WD, R_WD, radius, check: bool) -> CableGeometry:
    varrho = p_WA - p_WD
    local = (varrho[..., None, :] @ R_WD)[..., 0, :]  # R_WD^T varrho: pulley-frame coordinates
    vi, vj, vk = local[..., 0], local[..., 1], local[..., 2]
    sigma = np.arctan2(vj, vi)
    varrho_u = np.hypot(vi, vj)  # = u . varrho >= 0
    dist_C = np.hypot(varrho_u - radius, vk)  # |A - C|, C the pulley centre
    if check:
        _check_regular(varrho_u, dist_C, radius)
    c_s, s_s = (vi / varrho_u)[..., None], (vj / varrho_u)[..., None]
    psi = np.arctan2(vk, varrho_u - radius) + np.arccos(radius / dist_C)
    c_p, s_p = np.cos(psi)[..., None], np.sin(psi)[..., None]
    ex, ey, ez = R_WD[..., 0], R_WD[..., 1], R_WD[..., 2]
    u = c_s * ex + s_s * ey  # Eq. (2.4)
    w = c_s * ey - s_s * ex  # Eq. (2.3)
    n = c_p * u + s_p * ez  # Eq. (2.5)
    t = s_p * u - c_p * ez  # Eq. (2.6)
    rho_norm = np.sqrt(dist_C * dist_C - radius * radius)
    lengths = radius * (np.pi - psi) + rho_norm
    return CableGeometry(sigma, psi, lengths, varrho, u, w, n, t, varrho_u, rho_norm)


def _check_regular(varrho_u, dist_C, radius) -> None:
    if not ((varrho_u < SINGULAR_TOL) | (dist_C - radius < SINGULAR_TOL)).any():
        return
    on_axis = varrho_u < SINGULAR_TOL
    inside = dist_C - radius < SINGULAR_TOL
    if np.any(on_axis):
        idx = np.argwhere(on_axis)
        raise SingularPoseError(
            f"anchor on the swivel axis (swivel angle undefined) at index {idx[0].tolist()}"
        )
    if np.any(inside):
        idx = np.argwhere(inside)
        raise SingularPoseError(
            f"anchor inside the pulley circle (no tangent cable) at index {idx[0].tolist()}"
        )


def tangency_eq_2_18(varrho_u, varrho_k, radius):
    """Tangency angle exactly as printed in Eq. (2.18), for tests (needs varrho_u > 0)."""
    q = varrho_k / varrho_u
    return 2.0 * np.arctan(q + np.sqrt(q**2 + 1.0 - 2.0 * radius / varrho_u))


def second_derivatives(g: CableGeometry, radius, a_dot, a_ddot):
    """sigma_ddot, psi_ddot, l_ddot (..., n) from anchor velocity and acceleration.

    Eqs. (2.61), (2.69), (2.78), with ``a_ddot`` the classical acceleration of Eq. (2.60)
    (from Pinocchio), so ``w . a_ddot = varrho_u xi_sigma . v_dot + w . omega x (omega x a')``.
    Returns also the first derivatives sigma_dot, psi_dot, l_dot.
    """
    dot = lambda x, y: np.einsum("...j,...j->...", x, y)  # noqa: E731
    sigma_d = dot(g.w, a_dot) / g.varrho_u
    psi_d = dot(g.n, a_dot) / g.rho_norm
    l_d = dot(g.t, a_dot)
    sigma_dd = (dot(g.w, a_ddot) - 2.0 * sigma_d * dot(g.u, a_dot)) / g.varrho_u
    psi_dd = (
        g.varrho_u * np.cos(g.tangency) * sigma_d**2
        - radius * psi_d**2
        - 2.0 * l_d * psi_d
        + dot(g.n, a_ddot)
    ) / g.rho_norm
    l_dd = np.sin(g.tangency) * g.varrho_u * sigma_d**2 + g.rho_norm * psi_d**2 + dot(g.t, a_ddot)
    return (sigma_d, psi_d, l_d), (sigma_dd, psi_dd, l_dd)
