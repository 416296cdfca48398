"""Natural frequencies and normal modes of small free oscillations with locked cables.

Linearizing the locked-cable dynamics about a stable equilibrium on the manifold
``l(zeta) = L`` gives ``M_f zeta_f_ddot + K_f zeta_f = 0`` with the reduced stiffness
``K_f`` of :mod:`cdpr_pin.statics.stability` and the reduced mass matrix

.. math:: M_f = N^T D^T S^T M S D N,\\qquad S = \\mathrm{blockdiag}(R^T, R^T),

``M`` the body-twist mass matrix of the platform (Pinocchio CRBA, mass, COG and inertia of
the URDF), ``D`` of Eq. 2.27 and ``N`` the nullspace of Eq. 2.95. Then
``K_f phi = omega^2 M_f phi`` and ``f = omega / (2 pi)``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import NotAnEquilibriumError, SlackCableError, UnstableEquilibriumError
from cdpr_pin.model.robot import as_pose
from cdpr_pin.statics import stability, wrench

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.statics.wrench import PoseTerms


def reduced_mass_matrix(
    robot: Robot, zeta: ArrayLike, nullspace: NDArray[np.float64]
) -> np.ndarray:
    """``M_f = N^T M_zeta N`` (n_free, n_free), ``M_zeta`` the mass matrix in zeta_dot."""
    zeta = as_pose(zeta)
    R = robot.orientation.matrix(zeta[3:])
    M_body = robot.platform.mass_matrix(robot.configuration(zeta))
    S = np.zeros((6, 6))
    S[:3, :3] = R.T
    S[3:, 3:] = R.T
    T = S @ robot.D(zeta) @ nullspace  # zeta_f_dot -> body twist
    return T.T @ M_body @ T


def _equilibrium_tensions(robot: Robot, terms: PoseTerms, tolerance: float) -> Any:
    tau, res = wrench.least_squares_tensions(terms)
    if res[0] > tolerance:
        raise NotAnEquilibriumError(
            f"the pose is not an equilibrium: residual {res[0]:.3g} (N, N m) > {tolerance:.3g}; "
            "solve inverse_geometrico_static first",
            residual=float(res[0]),
        )
    if (tau <= 0.0).any():
        raise SlackCableError(f"equilibrium needs non-positive tensions {tau[0]}", tau[0])
    return tau


def normal_modes(
    robot: Robot, zeta: ArrayLike, tolerance: float = 1e-6
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Natural frequencies [Hz] (n_free,) ascending and mode shapes (6, n_free).

    Mode shapes are ``zeta_dot`` directions ``N phi`` with ``phi`` M_f-orthonormal.
    Raises :class:`NotAnEquilibriumError` when the equilibrium residual with least-squares
    tensions exceeds ``tolerance`` [N, N m], :class:`SlackCableError` when a tension is
    not positive and :class:`UnstableEquilibriumError` when K_f is not positive definite.
    """
    robot.require_under_actuated("natural frequencies")
    terms = wrench.pose_terms(robot, zeta, check=True)
    tau = _equilibrium_tensions(robot, terms, tolerance)
    K, N, regular = stability.reduced_stiffness_batch(robot, terms, tau)
    if not regular[0]:
        from cdpr_pin.exceptions import SingularPoseError

        raise SingularPoseError("J_c is singular: no free/controlled split at this pose")
    M = reduced_mass_matrix(robot, terms.zeta[0], N[0])
    omega2, phi = scipy.linalg.eigh(K[0], M)
    if omega2[0] <= 0.0:
        raise UnstableEquilibriumError(
            f"unstable equilibrium: K_f eigenvalues (omega^2) {omega2}", eigenvalues=omega2
        )
    return np.sqrt(omega2) / (2.0 * np.pi), N[0] @ phi


def natural_frequencies(robot: Robot, zeta: ArrayLike, tolerance: float = 1e-6) -> np.ndarray:
    """Natural frequencies [Hz] (6 - n,) ascending at a stable equilibrium ``zeta``."""
    return normal_modes(robot, zeta, tolerance)[0]
