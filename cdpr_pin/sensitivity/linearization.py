"""First-order direct kinematics with roll and pitch measured (thesis Sec. 4.1, Eqs. 4.1-4.6).

Inclinometers measure the gravity direction in the platform frame, i.e. roll and pitch in the
RPY sense (``R = Rz(psi) Ry(theta) Rx(phi)``). So, whatever parametrization the robot uses,
the linearisation is built in RPY coordinates: free (measured) ``zeta_f = [phi, theta]``,
controlled (unknown) ``zeta_c = [x, y, z, psi]``, and

    J_c d zeta_c = d theta - J_f d zeta_f                                     (Eq. 4.6)

with ``J = Xi D_rpy`` the proper Jacobian of the measured variables theta (cable lengths,
Eq. 2.53, or swivel angles, Eq. 2.51) w.r.t. the RPY pose rates. Hence ``M = J_c^-1``
(Eq. 4.8) and ``N = -J_c^-1 J_f`` (Eq. 4.19).

The split ``zeta_P = P zeta = [zeta_c; zeta_f]`` of Eq. 4.3 is the permutation of Eq. 2.83
for the inclinometer set (not ``robot.controlled``, which is a modelling choice).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdpr_pin.exceptions import ConfigurationError, SingularPoseError
from cdpr_pin.kinematics.orientation import convert_pose
from cdpr_pin.kinematics.orientation import get as get_parametrization
from cdpr_pin.kinematics.spatial import as_pose
from cdpr_pin.model.coordinates import CONTROLLED_RPY, TILT_RPY, condition_number

MEASURED = ("lengths", "swivel")
#: Condition number of J_c above which the pose is treated as singular.
SINGULAR_CONDITION = 1e10

_RPY = get_parametrization("rpy")


@dataclass(frozen=True)
class Linearization:
    """Eq. 4.6 at one pose (arrays (4, .)) or at N poses (arrays (N, 4, .)).

    ``M`` (.., 4, 4) maps measurement errors to ``[dp; dpsi]`` (Eq. 4.8) and ``N`` (.., 4, 2)
    maps roll/pitch errors to ``[dp; dpsi]`` (Eq. 4.19); NaN where ``singular``.
    """

    measured: str
    zeta_rpy: np.ndarray  # (.., 6) the poses in RPY coordinates [m, rad]
    J_c: np.ndarray  # (.., 4, 4) columns x, y, z, yaw
    J_f: np.ndarray  # (.., 4, 2) columns roll, pitch
    M: np.ndarray  # (.., 4, 4) = J_c^-1, rows x, y, z, yaw
    N: np.ndarray  # (.., 4, 2) = -J_c^-1 J_f
    condition: np.ndarray  # (..,) condition number of J_c (mixed units m, rad)
    singular: np.ndarray  # (..,) bool


def check_measured(measured: str) -> str:
    if measured not in MEASURED:
        raise ConfigurationError(f"measured must be one of {MEASURED}, got {measured!r}")
    return measured


def check_robot(robot) -> None:
    if robot.n_cables != 4:
        raise ConfigurationError(
            "the Ch. 4 indices need as many measured variables as unknowns [x, y, z, yaw]: "
            f"4 cables, got {robot.n_cables}"
        )


def rpy_poses(robot, zetas) -> np.ndarray:
    """Poses (.., 6) of the robot's parametrization converted to RPY angles."""
    return convert_pose(as_pose(zetas, "zeta"), robot.orientation, "rpy")


def _rpy_D(zeta_rpy) -> np.ndarray:
    """D = blockdiag(I, H_rpy) (.., 6, 6), Eq. 2.27 in RPY angles."""
    return _RPY.D(zeta_rpy[..., 3:])


def _twist_jacobian(jac, measured: str) -> np.ndarray:
    return jac.xi_lengths if measured == "lengths" else jac.xi_swivel


def measurement_jacobian(robot, zeta, measured: str = "lengths") -> np.ndarray:
    """Proper Jacobian (4, 6) of the measured variables w.r.t. the RPY pose rates.

    ``J = Xi D_rpy`` with the twist Jacobian Xi from ``robot.jacobians`` (Pinocchio; Eqs.
    2.48, 2.50) and D of Eq. 2.27 in RPY angles; columns x, y, z, roll, pitch, yaw.
    """
    check_measured(measured)
    zeta = as_pose(zeta)
    return _twist_jacobian(robot.jacobians(zeta), measured) @ _rpy_D(rpy_poses(robot, zeta))


def measurement_jacobian_batch(robot, zetas, measured: str = "lengths") -> np.ndarray:
    """Batch of :func:`measurement_jacobian` (N, 4, 6) from the closed forms (no Pinocchio)."""
    check_measured(measured)
    zetas = as_pose(zetas, "zetas").reshape(-1, 6)
    _, jac = robot.kinematics_batch(zetas, check=False)
    return _twist_jacobian(jac, measured) @ _rpy_D(rpy_poses(robot, zetas))


def linearize(J, measured: str, zeta_rpy) -> Linearization:
    """Split J (.., 4, 6) into J_c, J_f (Eq. 4.4) and solve Eqs. 4.8 and 4.19."""
    J = np.asarray(J, dtype=float)
    J_c = J[..., list(CONTROLLED_RPY)]
    J_f = J[..., list(TILT_RPY)]
    cond = condition_number(J_c)
    singular = ~(cond <= SINGULAR_CONDITION)
    M = np.full(J_c.shape, np.nan)
    N = np.full(J_f.shape, np.nan)
    ok = ~singular
    if np.any(ok):
        M[ok] = np.linalg.inv(J_c[ok])
        N[ok] = -M[ok] @ J_f[ok]
    return Linearization(measured, zeta_rpy, J_c, J_f, M, N, cond, singular)


def linearization(robot, zeta, measured: str = "lengths") -> Linearization:
    """Eq. 4.6 at one pose; raises :class:`SingularPoseError` where J_c is singular."""
    check_robot(robot)
    zeta = as_pose(zeta)
    if zeta.shape != (6,):
        raise ConfigurationError(f"zeta: expected one pose (6,), got {zeta.shape}; use *_batch")
    lin = linearize(measurement_jacobian(robot, zeta, measured), measured, rpy_poses(robot, zeta))
    if lin.singular:
        raise SingularPoseError(
            f"J_c of the {measured} is singular at zeta = {zeta.tolist()} "
            f"(condition number {float(lin.condition):.3g} > {SINGULAR_CONDITION:.0e}): "
            f"{measured} and roll/pitch do not determine [x, y, z, yaw] to first order"
        )
    return lin


def linearization_batch(robot, zetas, measured: str = "lengths") -> Linearization:
    """Eq. 4.6 at N poses (N, 6); singular poses are flagged and get NaN matrices."""
    check_robot(robot)
    zetas = as_pose(zetas, "zetas").reshape(-1, 6)
    J = measurement_jacobian_batch(robot, zetas, measured)
    return linearize(J, measured, rpy_poses(robot, zetas))
