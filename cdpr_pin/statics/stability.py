"""Stability of an equilibrium with locked cables: the reduced stiffness matrix.

With the winches locked the platform moves on the manifold ``l(zeta) = L`` (Sec. 2.4),
parametrized by the free coordinates: ``d zeta = N d zeta_f`` with the nullspace
``N = P^T [-J_c^-1 J_f; I]`` (Eq. 2.95). An equilibrium is a stationary point of the
potential energy ``U = -m g . p_G`` on that manifold, the tensions being the Lagrange
multipliers (``grad U + J_l^T tau = 0``). Its second variation is the reduced Hessian of
the Lagrangian ``U + tau . l``:

.. math:: K_f = N^T \\left(\\nabla^2 U + \\sum_i \\tau_i \\nabla^2 l_i\\right) N ,

the weight's curvature plus the tensions times the curvature of the lengths (the
``xi'_l`` terms of Eq. 2.81). The equilibrium is stable when ``K_f`` is positive definite.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import SingularPoseError
from cdpr_pin.model.coordinates import condition_number
from cdpr_pin.statics import wrench

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.statics.wrench import PoseTerms


#: J_c with a larger condition number has no usable free/controlled split.
SINGULAR_COND = 1e10


def nullspace_batch(
    J_lengths: NDArray[np.float64], controlled: Sequence[int], free: Sequence[int]
) -> tuple[np.ndarray, np.ndarray]:
    """``N`` (N, 6, n_free) of Eq. 2.95 for proper length Jacobians (N, n, 6), and a mask of
    the poses where J_c is regular (elsewhere N is NaN)."""
    J_c = J_lengths[:, :, list(controlled)]
    J_f = J_lengths[:, :, list(free)]
    cond = condition_number(J_c)
    regular = np.isfinite(cond) & (cond < SINGULAR_COND)
    out = np.full((len(J_lengths), 6, len(free)), np.nan)
    if regular.any():
        out[np.ix_(regular, list(controlled), range(len(free)))] = -np.linalg.solve(
            J_c[regular], J_f[regular]
        )
        out[np.ix_(regular, list(free), range(len(free)))] = np.eye(len(free))
    return out, regular


def reduced_stiffness_batch(
    robot: Robot,
    terms: PoseTerms,
    tensions: NDArray[np.float64],
    external: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Reduced stiffness K_f (N, n_free, n_free) [N m / unit^2] and the nullspaces N."""
    robot.require_under_actuated("the reduced stiffness")
    N, regular = nullspace_batch(terms.J_lengths, robot.controlled, robot.free)
    hess = wrench.lagrangian_hessian(robot, terms, tensions, external)
    K = np.swapaxes(N, -1, -2) @ hess @ N
    return 0.5 * (K + np.swapaxes(K, -1, -2)), N, regular


def stiffness_eigenvalues_batch(K: NDArray[np.float64]) -> np.ndarray:
    """Ascending eigenvalues (N, n_free) of reduced stiffness matrices (NaN where K is NaN)."""
    out = np.full(K.shape[:2], np.nan)
    finite = np.isfinite(K).all(axis=(1, 2))
    if finite.any():
        out[finite] = np.linalg.eigvalsh(K[finite])
    return out


def _tensions_at(robot: Robot, terms: PoseTerms, tensions: Any) -> Any:
    if tensions is None:
        return wrench.least_squares_tensions(terms)[0]
    tau = np.asarray(tensions, dtype=float).reshape(1, -1)
    if tau.shape[1] != robot.n_cables:
        from cdpr_pin.exceptions import ConfigurationError

        raise ConfigurationError(f"tensions: expected {robot.n_cables} values, got {tau.shape}")
    return tau


def reduced_stiffness(
    robot: Robot, zeta: ArrayLike, tensions: ArrayLike | None = None
) -> np.ndarray:
    """Reduced stiffness K_f (n_free, n_free) on the locked-cable manifold at ``zeta``.

    Parameters
    ----------
    zeta : (6,) pose [m, rad], normally an equilibrium.
    tensions : (n,) [N]; default the least-squares equilibrium tensions at ``zeta``.

    Returns
    -------
    K_f in the free coordinates ``zeta_f`` (units N m per unit of zeta_f squared).
    Raises :class:`SingularPoseError` when J_c is singular at ``zeta``.
    """
    terms = wrench.pose_terms(robot, zeta, check=True)
    K, _, regular = reduced_stiffness_batch(robot, terms, _tensions_at(robot, terms, tensions))
    if not regular[0]:
        raise SingularPoseError("J_c is singular: no free/controlled split at this pose")
    return K[0]


def is_stable(robot: Robot, zeta: ArrayLike, tensions: ArrayLike | None = None) -> bool:
    """True when the reduced stiffness at ``zeta`` is positive definite."""
    return bool(np.linalg.eigvalsh(reduced_stiffness(robot, zeta, tensions))[0] > 0.0)
