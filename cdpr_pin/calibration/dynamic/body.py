"""Rigid-body terms of the platform as functions of its mass properties (unknowns here).

Body twist ``v_b = [v; omega]`` of the platform frame P (Pinocchio's free-flyer velocity).
With mass ``m``, centre of gravity ``c = p_PG`` and inertia ``I_G`` about the COG (P axes)
the spatial inertia about P is

.. math::

    M = \\begin{bmatrix} m 1 & -m [c]_\\times \\\\ m [c]_\\times &
        I_G - m [c]_\\times^2 \\end{bmatrix}

and the bias forces are ``h = v_b x* (M v_b) - [m g_P; m c x g_P]`` (dual cross product
``[v; w] x* [f; n] = [w x f; w x n + v x f]``, ``g_P = R^T g``): Pinocchio's ``crba`` and
``nonLinearEffects`` for a free-flyer body (tested equal). Pinocchio cannot differentiate
them with respect to the mass properties, so they are written out here, complex-step safe.

Physical parametrization. ``I_G`` is physical when the second moments of the mass about
the COG, ``Sigma = tr(I_G) / 2 - I_G`` (``Sigma = int r r^T dm``), are positive definite:
the principal moments are positive and obey the strict triangle inequality. The estimator
uses ``Sigma = L L^T`` with ``L`` lower triangular, ``diag(L) = exp(d)`` (log-Cholesky):
the 6 :data:`INERTIA_PARAMETERS` ``[d_1, d_2, d_3, L_21, L_31, L_32]`` are unconstrained
and every value of them is a physical inertia ``I_G = tr(Sigma) - Sigma``. The mass is
fixed (free motion under gravity cannot see a common scale of m and I_G).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.kinematics.spatial import cross, skew

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from cdpr_pin.model.robot import Robot

COG_NAMES = ("c_x", "c_y", "c_z")
INERTIA_NAMES = ("I_xx", "I_yy", "I_zz", "I_xy", "I_xz", "I_yz")
INERTIA_PARAMETERS = ("log_L11", "log_L22", "log_L33", "L21", "L31", "L32")
_LOWER = ((1, 0), (2, 0), (2, 1))


def inertia_vector(I_G: ArrayLike) -> np.ndarray:
    """``[I_xx, I_yy, I_zz, I_xy, I_xz, I_yz]`` (..., 6) of inertias (..., 3, 3)."""
    I_G = np.asarray(I_G)
    idx = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
    return np.stack([I_G[..., i, j] for i, j in idx], axis=-1)


def second_moments(I_G: ArrayLike) -> np.ndarray:
    """``Sigma = tr(I_G) / 2 - I_G`` (..., 3, 3): second moments of the mass about the COG."""
    I_G = np.asarray(I_G)
    half_trace = 0.5 * np.trace(I_G, axis1=-2, axis2=-1)
    return half_trace[..., None, None] * np.eye(3) - I_G


def inertia_parameters(I_G: ArrayLike, where: str = "inertia") -> np.ndarray:
    """Log-Cholesky parameters (6,) of a physical inertia ``I_G`` (3, 3) (module docstring).

    Raises
    ------
    ConfigurationError
        ``I_G`` is not symmetric or not physical (a principal moment violates the triangle
        inequality), naming ``where``.
    """
    I_G = np.asarray(I_G, dtype=float)
    if I_G.shape != (3, 3) or not np.allclose(I_G, I_G.T, rtol=0, atol=1e-12 * np.abs(I_G).max()):
        raise ConfigurationError(f"{where}: expected a symmetric (3, 3) inertia, got {I_G}")
    try:
        L = np.linalg.cholesky(second_moments(I_G))
    except np.linalg.LinAlgError:
        moments = np.linalg.eigvalsh(I_G)
        raise ConfigurationError(
            f"{where}: not a physical inertia (principal moments {moments} kg m^2 must be "
            "positive and obey the triangle inequality)"
        ) from None
    return np.array([*np.log(np.diag(L)), *(L[i, j] for i, j in _LOWER)])


def inertia_from_parameters(params: ArrayLike) -> np.ndarray:
    """Inertias ``I_G`` (..., 3, 3) of log-Cholesky parameters (..., 6) (complex-step safe)."""
    params = np.asarray(params)
    L = np.zeros((*params.shape[:-1], 3, 3), dtype=params.dtype)
    for k in range(3):
        L[..., k, k] = np.exp(params[..., k])
    for k, (i, j) in enumerate(_LOWER):
        L[..., i, j] = params[..., 3 + k]
    sigma = L @ np.swapaxes(L, -1, -2)
    trace = np.trace(sigma, axis1=-2, axis2=-1)
    return trace[..., None, None] * np.eye(3) - sigma


def inertia_prior_sds(params: ArrayLike, relative_sd: float) -> np.ndarray:
    """sd (6,) of the Gaussian inertia prior of relative sd ``relative_sd`` on the second
    moments about nominal log-Cholesky parameters ``params`` (6,): ``s / 2`` on every
    ``log L_kk`` and ``s / 2 sqrt(L_ii L_jj)`` on ``L_ij`` (first order, module docstring)."""
    d = np.exp(np.asarray(params, dtype=float)[:3])
    return 0.5 * relative_sd * np.array([1, 1, 1, *np.sqrt(d[[1, 2, 2]] * d[[0, 0, 1]])])


def spatial_inertia(mass: float, p_PG: ArrayLike, I_G: ArrayLike) -> np.ndarray:
    """Mass matrix ``M`` (..., 6, 6) about P in body coordinates (module docstring) from the
    COG ``p_PG`` (..., 3) [m] and the inertia about it ``I_G`` (..., 3, 3) [kg m^2]."""
    S = skew(p_PG)
    eye = np.broadcast_to(np.eye(3), S.shape)
    top = np.concatenate([mass * eye, -mass * S], axis=-1)
    bottom = np.concatenate([mass * S, I_G - mass * (S @ S)], axis=-1)
    return np.concatenate([top, bottom], axis=-2)


def bias_forces(
    mass: float, p_PG: ArrayLike, M: np.ndarray, v_b: np.ndarray, g_P: np.ndarray
) -> np.ndarray:
    """Bias forces ``h`` (..., 6) of body twists ``v_b`` (..., 6) (module docstring).

    ``p_PG`` (..., 3) COG, ``M`` (..., 6, 6) of :func:`spatial_inertia`, ``g_P`` (..., 3)
    gravity in platform axes [m/s^2].
    """
    momentum = (M @ v_b[..., None])[..., 0]
    lin, ang = momentum[..., :3], momentum[..., 3:]
    v, w = v_b[..., :3], v_b[..., 3:]
    f_lin = cross(w, lin) - mass * g_P
    f_ang = cross(w, ang) + cross(v, lin) - mass * cross(p_PG, g_P)
    return np.concatenate([f_lin, f_ang], axis=-1)


@dataclass(frozen=True)
class MassProperties:
    """Mass [kg], COG ``p_PG`` (3,) [m] in P and inertia about the COG ``I_G`` (3, 3)
    [kg m^2], P axes."""

    mass: float
    p_PG: np.ndarray
    I_G: np.ndarray

    @classmethod
    def of_robot(cls, robot: Robot) -> MassProperties:
        pl = robot.platform
        return cls(float(pl.mass), np.array(pl.p_PG, dtype=float), np.array(pl.I_G, dtype=float))

    @property
    def inertia_parameters(self) -> np.ndarray:
        """Log-Cholesky parameters (6,) of ``I_G``."""
        return inertia_parameters(self.I_G, "platform inertia")

    @property
    def mass_matrix(self) -> np.ndarray:
        """:func:`spatial_inertia` (6, 6)."""
        return spatial_inertia(self.mass, self.p_PG, self.I_G)
