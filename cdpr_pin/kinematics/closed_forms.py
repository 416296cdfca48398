"""Closed-form Jacobian rows of the cable variables (thesis Eqs. 2.34-2.53, 2.61-2.82),
vectorized over poses and cables: the numpy reference of the first and second derivatives.

Twist rows (w.r.t. ``v = [p_dot; omega]``, omega in world axes) with ``a' = a - p``:
``xi_sigma = [w, a' x w] / (u . varrho)`` (Eq. 2.34), ``xi_psi = [n, a' x n] / |rho|``
(Eq. 2.41), ``xi_l = [t, a' x t]`` (Eq. 2.46), stacked into Xi (Eqs. 2.48-2.50). Proper rows
``J = xi D`` (Eqs. 2.51-2.53) with ``D = blockdiag(I, H)`` (Eq. 2.27) are formed
component-wise, ``J[3 + k] = sum_r xi[3 + r] H[r, k]``, with no (..., 6, 6) D product.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.kinematics.cables import CableGeometry, components, geometry_components, points
from cdpr_pin.kinematics.spatial import rotate_components, skew

if TYPE_CHECKING:
    from cdpr_pin.kinematics.orientation import Parametrization


#: Cable variables with Jacobians, in the order of :class:`~cdpr_pin.model.robot.Jacobians`.
VARIABLES = ("lengths", "swivel", "tangency")


def rows_components(
    vec: NDArray[np.float64],
    a_rel: NDArray[np.float64],
    scale: NDArray[np.float64] | None = None,
    H_rows: Any = None,
    lead: tuple[int, ...] | None = None,
    columns: Sequence[int] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Twist rows ``xi = [v, a' x v]`` and, given the entries ``H_rows`` of
    :meth:`~cdpr_pin.kinematics.orientation.Parametrization.H_entries` (lead shape ``lead``),
    proper rows ``J = xi D`` (Eqs. 2.51-2.53), for ``v = vec / scale``: component-major in
    and out, ``vec``, ``a_rel`` (3, ..., n) -> xi, J (6, ..., n) (J None without H);
    ``columns`` (pose-rate indices 0-5): J holds only those, in that order.

    ``J[3 + k] = sum_r xi[3 + r] H[r, k]``; exact 0.0 / 1.0 entries of H are skipped.
    """
    xi = np.empty((6, *vec.shape[1:]))
    if scale is None:
        xi[:3] = vec
    else:
        np.divide(vec, scale, out=xi[:3])
    v = xi[:3]
    np.subtract(a_rel[1] * v[2], a_rel[2] * v[1], out=xi[3])
    np.subtract(a_rel[2] * v[0], a_rel[0] * v[2], out=xi[4])
    np.subtract(a_rel[0] * v[1], a_rel[1] * v[0], out=xi[5])
    if H_rows is None:
        return xi, None
    columns = range(6) if columns is None else columns
    J = np.empty((len(columns), *xi.shape[1:]))
    for c, col in enumerate(columns):
        if col < 3:
            J[c] = xi[col]
            continue
        k, acc = col - 3, None
        for r in range(3):
            h = H_rows[r][k]
            if isinstance(h, float):
                if h == 0.0:
                    continue
                term = xi[3 + r] if h == 1.0 else xi[3 + r] * h
            else:
                term = xi[3 + r] * (h[..., None] if lead is not None else h)
            acc = term if acc is None else acc + term
        J[c] = 0.0 if acc is None else acc
    return xi, J


#: Unit vector and divisor of each variable's rows: t, w / (u . varrho), n / |rho|.
_ROW_VECTORS = {"lengths": (3, None), "swivel": (1, "varrho_u"), "tangency": (2, "rho_norm")}


def pose_rows(
    zetas: NDArray[np.float64],
    p_PA: NDArray[np.float64],
    pulleys: Any,
    parametrization: Parametrization,
    check: bool = True,
    variables: Sequence[str] = VARIABLES,
    angles: bool = True,
    columns: Sequence[int] | None = None,
) -> tuple[Any, ...]:
    """Cable geometry and Jacobian rows of N poses (N, 6) of ``parametrization`` from the
    constant anchors ``a'_P`` (n, 3): ``a = p + R(eps) a'_P`` (Eq. 2.1), the geometry of
    :func:`~cdpr_pin.kinematics.cables.geometry_components` and the rows of
    :func:`rows_components`, component-wise (no (N, n, 3) stacks, no (N, 6, 6) products):
    the vectorized reference of :class:`~cdpr_pin.kinematics.fast.FastKinematics`.

    Parameters
    ----------
    pulleys : ``(p_WD (n, 3), R_WD (n, 3, 3), radius (n,))``.
    check : raise :class:`SingularPoseError` at a singular pose (else NaN/inf there).
    variables : names of :data:`VARIABLES` whose rows are computed.
    angles : compute the swivel and tangency angles.
    columns : pose-rate indices of the proper rows (default all six).

    Returns
    -------
    ``(g, p_WA, R_rows, lead, H_rows, xi, J)``: the :class:`CableGeometry` (N, n), anchors and
    the entries of R and H as :meth:`Parametrization.entries`, and ``{name: rows}``
    component-major, xi (6, N, n), J (len(columns), N, n).
    """
    lead, R_rows, H_rows = parametrization.entries(zetas[:, 3:])
    p = zetas[:, :3].T[:, :, None]
    p_WA = rotate_components(R_rows, p_PA) + p  # (3, N, n)
    a_rel = p_WA - p  # a' = a - p (rounded as the anchors)
    p_WD, R_WD, radius = pulleys
    g, vec = geometry_components(p_WA, p_WD, R_WD, radius, check, angles)
    xi, J = {}, {}
    for name in variables:
        k, divisor = _ROW_VECTORS[name]
        scale = None if divisor is None else getattr(g, divisor)
        xi[name], J[name] = rows_components(vec[k], a_rel, scale, H_rows, lead, columns)
    return g, p_WA, R_rows, lead, H_rows, xi, J


def twist_row(
    vec: NDArray[np.float64], a_rel: NDArray[np.float64], scale: NDArray[np.float64] | None = None
) -> np.ndarray:
    """``[vec, a' x vec] / scale`` (..., n, 6) for unit vectors ``vec`` (..., n, 3)."""
    xi, _ = rows_components(components(vec), components(a_rel), scale)
    return points(xi)


def twist_rows(
    g: CableGeometry, a_rel: NDArray[np.float64], variables: Sequence[str] = VARIABLES
) -> dict:
    """``{name: xi}`` (..., n, 6) for the requested ``variables`` (names of :data:`VARIABLES`)."""
    a = components(a_rel)
    out = {}
    for name in variables:
        vec, scale = {"lengths": (g.t, None), "swivel": (g.w, g.varrho_u),
                      "tangency": (g.n, g.rho_norm)}[name]  # fmt: skip
        out[name] = points(rows_components(components(vec), a, scale)[0])
    return out


def times_D(
    xi: NDArray[np.float64], H_rows: Any, lead: tuple[int, ...] | None = None
) -> np.ndarray:
    """Proper rows ``xi D(eps)`` (..., n, 6) from twist rows ``xi`` (..., n, 6) and the entries
    ``H_rows`` of :meth:`~cdpr_pin.kinematics.orientation.Parametrization.H_entries`."""
    comps = np.ascontiguousarray(np.moveaxis(xi, -1, 0))
    out = np.empty(comps.shape)
    out[:3] = comps[:3]
    for k in range(3):
        out[3 + k] = sum(
            comps[3 + r] * (H_rows[r][k][..., None] if lead is not None else H_rows[r][k])
            for r in range(3)
        )
    return points(out)


def xi_vectors(
    g: CableGeometry, a_rel: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """xi_sigma, xi_psi, xi_l, xi_u (..., n, 6) of Eqs. (2.34), (2.41), (2.46), (2.61).

    ``a_rel`` (..., n, 3) is ``a'_i = a_i - p`` in world axes.
    """
    rows = twist_rows(g, a_rel)
    return rows["swivel"], rows["tangency"], rows["lengths"], twist_row(g.u, a_rel)


def _A_block(a_rel: NDArray[np.float64], vec: NDArray[np.float64]) -> Any:
    """[[0, 0], [0, skew(a') skew(vec)]] (..., n, 6, 6) of Eqs. (2.64), (2.72), (2.81)."""
    out = np.zeros((*vec.shape[:-1], 6, 6))
    out[..., 3:, 3:] = skew(a_rel) @ skew(vec)
    return out


def outer(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    return x[..., :, None] * y[..., None, :]


def xi_prime(
    g: CableGeometry, a_rel: NDArray[np.float64], radius: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """xi'_sigma, xi'_psi, xi'_l (..., n, 6, 6): ``x_ddot = v^T xi' v + xi . v_dot``.

    Eq. (2.64), Eq. (2.72) and Eq. (2.81) with the erratum ``A_t = [[0,0],[0, skew(a')
    skew(t)]]`` (the thesis prints ``skew(a') t``).
    """
    xs, xp, xl, xu = xi_vectors(g, a_rel)
    vu = g.varrho_u[..., None, None]
    rn = g.rho_norm[..., None, None]
    cos_psi = g.cos_tangency[..., None, None]
    sin_psi = g.sin_tangency[..., None, None]
    r = np.broadcast_to(radius, g.varrho_u.shape)[..., None, None]
    xs_p = (-2.0 * outer(xu, xs) + _A_block(a_rel, g.w)) / vu
    xp_p = (
        vu * cos_psi * outer(xs, xs)
        - r * outer(xp, xp)
        - 2.0 * outer(xl, xp)
        + _A_block(a_rel, g.n)
    ) / rn
    xl_p = sin_psi * vu * outer(xs, xs) + rn * outer(xp, xp) + _A_block(a_rel, g.t)
    return xs_p, xp_p, xl_p
