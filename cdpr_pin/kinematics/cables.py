"""Cable and swivel-pulley kinematics (thesis Ch. 2): the numpy reference, vectorized over
cables and poses.

Inputs are the anchor points ``p_WA`` (..., n, 3) (from Pinocchio or from the constant
anchors ``R a'_P + p``); this module adds the pulley geometry: swivel angle sigma
(Eq. 2.10), tangency angle psi (Eq. 2.18), cable length l (Eq. 2.23, wrapped arc included),
the unit vectors of Eqs. (2.3)-(2.6) and the second time derivatives (Eqs. 2.61, 2.69,
2.78). Everything is computed component-wise on (..., n) arrays; the angles, which need
transcendental functions, only when asked for.

Notation per cable: ``i, j, k`` pulley axes x_i, y_i, z_i (world); ``varrho = a - d``;
``u, w`` (Eqs. 2.3-2.4); ``n, t`` (Eqs. 2.5-2.6); ``rho = a - b = |rho| t``.
The scalar single-pose kernel :mod:`cdpr_pin.kinematics.fast` implements the same formulas
and is tested against this module. Complex-step safe (:mod:`.complex_step`): complex anchors
carry exact tangents through every function here (used by the dynamic calibration).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import SingularPoseError
from cdpr_pin.kinematics import complex_step as cs

SINGULAR_TOL = 1e-9  # [m] distance of an anchor to the swivel axis / pulley circle


@dataclass(frozen=True)
class CableGeometry:
    """Per-cable geometry at one or many poses; arrays have shape (..., n) or (..., n, 3).

    ``swivel`` and ``tangency`` are None when not asked for (``geometry(..., angles=False)``).
    """

    swivel: np.ndarray | None  # sigma [rad], Eq. (2.10)
    tangency: np.ndarray | None  # psi [rad], Eq. (2.18)
    lengths: np.ndarray  # l [m], Eq. (2.23), wrapped arc included
    varrho: np.ndarray  # a - d [m]
    u: np.ndarray  # Eq. (2.4)
    w: np.ndarray  # Eq. (2.3), normal to the pulley plane
    n: np.ndarray  # Eq. (2.5), from the pulley centre C to the exit point B
    t: np.ndarray  # Eq. (2.6), cable direction B -> A
    varrho_u: np.ndarray  # u . varrho [m]
    rho_norm: np.ndarray  # |rho| straight part [m], Eq. (2.21)
    cos_tangency: np.ndarray  # cos(psi)
    sin_tangency: np.ndarray  # sin(psi)

    def exit_points(self, p_WD: NDArray[np.float64], radius: ArrayLike) -> np.ndarray:
        """Points B where the cables leave the pulleys, ``d + r (u + n)`` (Eq. 2.12) [m]."""
        return p_WD + np.asarray(radius)[..., None] * (self.u + self.n)


def frozen(cls: Any, *values: Any) -> Any:
    """``cls(*values)`` for a frozen dataclass without its per-field ``object.__setattr__``
    calls (the single-pose hot paths build several per call); no ``__post_init__``."""
    obj = object.__new__(cls)
    obj.__dict__.update(zip(cls.__dataclass_fields__, values))
    return obj


def tangency_angles(
    varrho_u: NDArray[np.float64],
    varrho_k: NDArray[np.float64],
    radius: NDArray[np.float64],
    dist_C: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """psi = ``atan2(varrho_k, varrho_u - r) + acos(r / |C A|)`` [rad] (Eq. 2.18).

    The branch of Eq. (2.18) with the positive root (cable wound clockwise); both agree
    where Eq. (2.18) is defined, and this form has no division by ``varrho_u``.
    """
    e = varrho_u - radius
    if dist_C is None:
        dist_C = cs.hypot(e, varrho_k)
    return cs.atan2(varrho_k, e) + cs.arccos(radius / dist_C)


def cable_lengths(
    tangency: NDArray[np.float64], rho_norm: NDArray[np.float64], radius: NDArray[np.float64]
) -> NDArray[np.float64]:
    """l = ``r (pi - psi) + |rho|`` [m] (Eq. 2.23: wrapped arc plus straight part)."""
    return radius * (np.pi - tangency) + rho_norm


def tangency_eq_2_18(
    varrho_u: NDArray[np.float64], varrho_k: NDArray[np.float64], radius: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Tangency angle exactly as printed in Eq. (2.18), for tests (needs varrho_u > 0)."""
    q = varrho_k / varrho_u
    return 2.0 * np.arctan(q + np.sqrt(q**2 + 1.0 - 2.0 * radius / varrho_u))


def components(points: ArrayLike) -> np.ndarray:
    """Component-major copy (3, ..., n) of points (..., n, 3) (contiguous components)."""
    return np.ascontiguousarray(np.moveaxis(cs.as_float(points), -1, 0))


def points(comps: NDArray[np.float64]) -> np.ndarray:
    """The (..., n, 3) view of component-major vectors (3, ..., n) (no copy; a transpose:
    ``np.moveaxis`` costs ~15 us of argument checks per call, the batches call it thousands
    of times)."""
    return comps.transpose(*range(1, comps.ndim), 0)


def geometry(
    p_WA: ArrayLike,
    p_WD: NDArray[np.float64],
    R_WD: NDArray[np.float64],
    radius: NDArray[np.float64],
    check: bool = True,
    angles: bool = True,
) -> CableGeometry:
    """Swivel, tangency angles, lengths and unit vectors from anchor points.

    Parameters
    ----------
    p_WA : (..., n, 3) anchor points in world [m].
    p_WD : (n, 3) pulley points D_i [m]; R_WD : (n, 3, 3) columns x_i, y_i, z_i.
    radius : (n,) pulley radii [m].
    check : raise :class:`SingularPoseError` if sigma or psi is undefined (else NaN there).
    angles : compute the swivel and tangency angles (else None; the vectors, lengths and
        ``cos psi``, ``sin psi`` need no trigonometry where ``r = 0``).

    Notes
    -----
    ``cos psi = ((u.varrho - r) r - k.varrho |rho|) / |CA|^2`` and ``sin psi = (k.varrho r +
    (u.varrho - r) |rho|) / |CA|^2`` follow from the two angles of :func:`tangency_angles`
    without trigonometry; psi itself is needed for the lengths only where ``r > 0``.
    """
    return geometry_components(components(p_WA), p_WD, R_WD, radius, check, angles)[0]


#: The unit vectors of a :class:`CableGeometry`, in the order of ``geometry_components``.
VECTORS = ("u", "w", "n", "t")


def geometry_components(
    a: NDArray[np.float64],
    p_WD: ArrayLike,
    R_WD: NDArray[np.float64],
    radius: ArrayLike,
    check: bool = True,
    angles: bool = True,
    vectors: Sequence[str] = VECTORS,
) -> tuple[CableGeometry, NDArray[np.float64]]:
    """:func:`geometry` from component-major anchors ``a`` (3, ..., n); returns the geometry
    and its unit vectors component-major, (4, 3, ..., n) for u, w, n, t (the geometry's
    vector fields are (..., n, 3) views of it). ``vectors``: the names of :data:`VECTORS` to
    compute (u is computed with n or t); the others are None in the geometry (and their
    slots of the array are not set)."""
    varrho = a - np.asarray(p_WD, dtype=float).T.reshape(3, *(1,) * (a.ndim - 2), -1)
    vi, vj, vk = (
        varrho[0] * R_WD[:, 0, c] + varrho[1] * R_WD[:, 1, c] + varrho[2] * R_WD[:, 2, c]
        for c in range(3)
    )  # pulley-frame components of varrho (3, ..., n)
    radius = np.asarray(radius, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        vu = np.sqrt(vi * vi + vj * vj)  # u . varrho >= 0 (faster than np.hypot; complex safe)
        e = vu - radius
        dist2 = e * e + vk * vk  # |A - C|^2, C the pulley centre
        dist = np.sqrt(dist2)
        if check:
            _check_regular(np.real(vu), np.real(dist), radius)
        rho = np.sqrt(dist2 - radius * radius)
        inv_vu, inv_d2 = 1.0 / vu, 1.0 / dist2
        c_s, s_s = vi * inv_vu, vj * inv_vu
        c_p = (e * radius - vk * rho) * inv_d2
        s_p = (vk * radius + e * rho) * inv_d2
        wrapped = np.any(radius != 0.0)
        psi = tangency_angles(vu, vk, radius, dist) if angles or wrapped else None
        length = cable_lengths(psi, rho, radius) if wrapped else rho
        sigma = cs.atan2(vj, vi) if angles else None
    vec, tmp = np.empty((4, *a.shape), dtype=vi.dtype), np.empty(a.shape[1:], dtype=vi.dtype)
    want = [name in vectors for name in VECTORS]
    want[0] = want[0] or want[2] or want[3]  # n and t are built from u
    mul = np.multiply
    for c in range(3):  # in place: no temporaries (the hot loop of every batch)
        ex, ey, ez = R_WD[:, c, 0], R_WD[:, c, 1], R_WD[:, c, 2]
        u, w, nn, t = vec[0, c], vec[1, c], vec[2, c], vec[3, c]
        if want[0]:
            mul(c_s, ex, out=u), mul(s_s, ey, out=tmp), np.add(u, tmp, out=u)  # Eq. (2.4)
        if want[1]:
            mul(c_s, ey, out=w), mul(s_s, ex, out=tmp), np.subtract(w, tmp, out=w)  # Eq. (2.3)
        if want[2]:
            mul(c_p, u, out=nn), mul(s_p, ez, out=tmp), np.add(nn, tmp, out=nn)  # Eq. (2.5)
        if want[3]:
            mul(s_p, u, out=t), mul(c_p, ez, out=tmp), np.subtract(t, tmp, out=t)  # Eq. (2.6)
    u, w, n, t = (points(v) if keep else None for v, keep in zip(vec, want))
    g = CableGeometry(
        sigma, psi if angles else None, length, points(varrho), u, w, n, t, vu, rho, c_p, s_p
    )
    return g, vec


def lengths(
    p_WA: ArrayLike,
    p_WD: NDArray[np.float64],
    R_WD: NDArray[np.float64],
    radius: NDArray[np.float64],
    check: bool = True,
) -> np.ndarray:
    """Cable lengths (..., n) [m] only (Eq. 2.23), as :func:`geometry`."""
    return geometry(p_WA, p_WD, R_WD, radius, check, angles=False).lengths


def singular_parts(
    varrho_u: NDArray[np.float64], dist_C: NDArray[np.float64], radius: NDArray[np.float64]
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Masks (..., n) of the anchors on a swivel axis (``u . varrho`` below
    :data:`SINGULAR_TOL`: sigma undefined) and inside a pulley circle (``|C A| - r`` below it:
    no tangent cable); NaN counts as singular. ``dist_C`` = ``|C A|``."""
    return ~(varrho_u >= SINGULAR_TOL), ~(dist_C - radius >= SINGULAR_TOL)


def singular(g: CableGeometry, radius: ArrayLike) -> np.ndarray:
    """Mask (..., n) of the cables of a geometry (computed with ``check=False``) at a singular
    pose (:func:`singular_parts`)."""
    radius = np.asarray(radius, dtype=float)
    dist_C = np.sqrt(g.rho_norm * g.rho_norm + radius * radius)
    on_axis, inside = singular_parts(g.varrho_u, dist_C, radius)
    return on_axis | inside


def _check_regular(varrho_u: NDArray[np.float64], dist_C: NDArray[np.float64], radius: Any) -> None:
    on_axis, inside = singular_parts(varrho_u, dist_C, radius)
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


def _dot(x: Any, y: Any) -> np.ndarray:
    return np.einsum("...j,...j->...", x, y)


def first_derivatives(
    g: CableGeometry, a_dot: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """sigma_dot, psi_dot, l_dot (..., n) from the anchor velocities ``a_dot`` (..., n, 3):
    ``w . a_dot / (u . varrho)``, ``n . a_dot / |rho|``, ``t . a_dot`` (Eqs. 2.34, 2.41,
    2.46)."""
    return _dot(g.w, a_dot) / g.varrho_u, _dot(g.n, a_dot) / g.rho_norm, _dot(g.t, a_dot)


def length_accelerations(
    g: CableGeometry,
    rates: tuple[NDArray[np.float64], NDArray[np.float64]],
    a_ddot: NDArray[np.float64],
) -> NDArray[np.float64]:
    """l_ddot (..., n) of Eq. (2.78) from ``rates = (sigma_dot, psi_dot)`` and the classical
    anchor acceleration ``a_ddot``: ``sin(psi) (u . varrho) sigma_dot^2 + |rho| psi_dot^2 +
    t . a_ddot``."""
    sigma_d, psi_d = rates
    return g.sin_tangency * g.varrho_u * sigma_d**2 + g.rho_norm * psi_d**2 + _dot(g.t, a_ddot)


def second_derivatives(
    g: CableGeometry,
    radius: NDArray[np.float64],
    a_dot: NDArray[np.float64],
    a_ddot: NDArray[np.float64],
) -> tuple[
    tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
]:
    """sigma_ddot, psi_ddot, l_ddot (..., n) from anchor velocity and acceleration.

    Eqs. (2.61), (2.69), (2.78), with ``a_ddot`` the classical acceleration of Eq. (2.60)
    (from Pinocchio), so ``w . a_ddot = varrho_u xi_sigma . v_dot + w . omega x (omega x a')``.
    Returns also the first derivatives sigma_dot, psi_dot, l_dot.
    """
    sigma_d, psi_d, l_d = first_derivatives(g, a_dot)
    sigma_dd = (_dot(g.w, a_ddot) - 2.0 * sigma_d * _dot(g.u, a_dot)) / g.varrho_u
    psi_dd = (
        g.varrho_u * g.cos_tangency * sigma_d**2
        - radius * psi_d**2
        - 2.0 * l_d * psi_d
        + _dot(g.n, a_ddot)
    ) / g.rho_norm
    l_dd = length_accelerations(g, (sigma_d, psi_d), a_ddot)
    return (sigma_d, psi_d, l_d), (sigma_dd, psi_dd, l_dd)
