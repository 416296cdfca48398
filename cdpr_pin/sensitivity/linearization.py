"""First-order direct kinematics with some pose angles measured (thesis Sec. 4.1, Eqs. 4.1-4.6),
generalized to any split of unknown and measured coordinates and any number of cables.

Attitude sensors measure angles in the RPY sense (``R = Rz(psi) Ry(theta) Rx(phi)``):
inclinometers the gravity direction in the platform frame, i.e. roll and pitch; an IMU also
the yaw. So, whatever parametrization the robot uses, the linearisation is built in RPY
coordinates: the measured ("free") angles ``zeta_f`` (columns ``measured_angles``), the
unknown ("controlled") coordinates ``zeta_c`` (the other ones, ``unknown``), and

    J_c d zeta_c = d theta - J_f d zeta_f                                     (Eq. 4.6)

with ``J = Xi D_rpy`` (n, 6) the proper Jacobian of the n measured cable variables theta
(lengths, Eq. 2.53, or swivel angles, Eq. 2.51) w.r.t. the RPY pose rates. Hence ``M = J_c^-1``
(Eq. 4.8) and ``N = -J_c^-1 J_f`` (Eq. 4.19) when there are as many cable variables as
unknowns, and ``M = J_c^+`` (least squares, equal weights, as the direct kinematics with one
standard deviation per sensor) when there are more; fewer is refused.

The thesis's split (4 cables, roll and pitch measured, unknowns ``[x, y, z, psi]``) is the
default for n < 6; for n >= 6 the default measures no angle (lengths alone, unknowns all six
coordinates); a 3-cable robot needs the three angles (``measured_angles=("roll", "pitch",
"yaw")``). The split ``zeta_P = P zeta = [zeta_c; zeta_f]`` of Eq. 4.3 is the permutation of
Eq. 2.83 for the sensor set (not ``robot.controlled``, which is a modelling choice).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import ConfigurationError, SingularPoseError
from cdpr_pin.kinematics.orientation import convert_pose
from cdpr_pin.kinematics.orientation import get as get_parametrization
from cdpr_pin.kinematics.spatial import as_pose
from cdpr_pin.model.coordinates import CONTROLLED_RPY, TILT_RPY, condition_number

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


MEASURED = ("lengths", "swivel")
#: Condition number of J_c above which the pose is treated as singular.
SINGULAR_CONDITION = 1e10

_RPY = get_parametrization("rpy")


@dataclass(frozen=True)
class Linearization:
    """Eq. 4.6 at one pose (arrays (n, .)) or at N poses (arrays (N, n, .)).

    ``M`` (.., u, n) maps the n cable-variable errors to the errors of the u ``unknown``
    coordinates (Eq. 4.8) and ``N`` (.., u, k) maps the errors of the k ``measured_angles``
    to them (Eq. 4.19); NaN where ``singular``. Thesis split: u = n = 4 (rows x, y, z, yaw),
    k = 2 (columns roll, pitch).
    """

    measured: str
    zeta_rpy: np.ndarray  # (.., 6) the poses in RPY coordinates [m, rad]
    J_c: np.ndarray  # (.., n, u) columns: the unknown coordinates
    J_f: np.ndarray  # (.., n, k) columns: the measured angles
    M: np.ndarray  # (.., u, n) = J_c^-1 (or J_c^+), rows: the unknown coordinates
    N: np.ndarray  # (.., u, k) = -M J_f
    condition: np.ndarray  # (..,) condition number of J_c (mixed units m, rad)
    singular: np.ndarray  # (..,) bool
    unknown: tuple[int, ...] = CONTROLLED_RPY  # RPY indices, ascending (positions first)
    measured_angles: tuple[int, ...] = TILT_RPY  # RPY indices of the measured angles


#: Names of the RPY angles (indices 3, 4, 5 of an RPY pose).
ANGLE_NAMES = ("roll", "pitch", "yaw")
#: Names of the RPY pose coordinates (rows of M and N: the unknowns; columns of N).
COORDINATES = ("x", "y", "z", *ANGLE_NAMES)


def check_measured(measured: str) -> str:
    if measured not in MEASURED:
        raise ConfigurationError(f"measured must be one of {MEASURED}, got {measured!r}")
    return measured


def check_robot(
    robot: Robot, measured_angles: Sequence[int | str] | None = None
) -> tuple[int, ...]:
    """The RPY indices of the measured angles (:func:`resolve_angles`) once checked that the
    n cable variables and these angles make at least the 6 measurements of a pose."""
    angles = resolve_angles(robot.n_cables, measured_angles)
    if robot.n_cables + len(angles) < 6:
        names = [ANGLE_NAMES[i - 3] for i in angles] or "no angle"
        raise ConfigurationError(
            "the Ch. 4 indices need as many measured variables as unknowns: "
            f"{robot.n_cables} cables and {names} measured fix {robot.n_cables + len(angles)} "
            "of the 6 pose coordinates; with these angles they need at least "
            f"{6 - len(angles)} cables"
            + ("" if len(angles) == 3 else "; or measure more angles (an IMU: roll, pitch, yaw)")
        )
    return angles


def rpy_poses(robot: Robot, zetas: ArrayLike) -> np.ndarray:
    """Poses (.., 6) of the robot's parametrization converted to RPY angles."""
    return convert_pose(as_pose(zetas, "zeta"), robot.orientation, "rpy")


def _rpy_D(zeta_rpy: Any) -> np.ndarray:
    """D = blockdiag(I, H_rpy) (.., 6, 6), Eq. 2.27 in RPY angles."""
    return _RPY.D(zeta_rpy[..., 3:])


def _twist_jacobian(jac: Any, measured: str) -> np.ndarray:
    return jac.xi_lengths if measured == "lengths" else jac.xi_swivel


def measurement_jacobian(robot: Robot, zeta: ArrayLike, measured: str = "lengths") -> np.ndarray:
    """Proper Jacobian (4, 6) of the measured variables w.r.t. the RPY pose rates.

    ``J = Xi D_rpy`` with the twist Jacobian Xi from ``robot.jacobians`` (Pinocchio; Eqs.
    2.48, 2.50) and D of Eq. 2.27 in RPY angles; columns x, y, z, roll, pitch, yaw.
    """
    check_measured(measured)
    zeta = as_pose(zeta)
    return _twist_jacobian(robot.jacobians(zeta), measured) @ _rpy_D(rpy_poses(robot, zeta))


def measurement_jacobian_batch(
    robot: Robot, zetas: ArrayLike, measured: str = "lengths"
) -> np.ndarray:
    """Batch of :func:`measurement_jacobian` (N, 4, 6) from the closed forms (no Pinocchio)."""
    check_measured(measured)
    zetas = as_pose(zetas, "zetas").reshape(-1, 6)
    _, jac = robot.kinematics_batch(zetas, check=False)
    return _twist_jacobian(jac, measured) @ _rpy_D(rpy_poses(robot, zetas))


def linearize(
    J: NDArray[np.float64],
    measured: str,
    zeta_rpy: NDArray[np.float64],
    measured_angles: Sequence[int] = TILT_RPY,
) -> Linearization:
    """Split J (.., n, 6) into J_c, J_f (Eq. 4.4) and solve Eqs. 4.8 and 4.19.

    ``measured_angles``: RPY indices (3, 4, 5) of the measured angles; the unknowns are the
    other coordinates. Needs n >= the number of unknowns (least squares when more).
    """
    J = np.asarray(J, dtype=float)
    angles = tuple(sorted(measured_angles))
    unknown = unknown_coordinates(angles)
    if J.shape[-2] < len(unknown):
        raise ConfigurationError(
            f"{J.shape[-2]} {measured} cannot fix the {len(unknown)} unknown coordinates"
        )
    J_c = J[..., list(unknown)]
    J_f = J[..., list(angles)]
    cond = condition_number(J_c)
    singular = ~(cond <= SINGULAR_CONDITION)
    M = np.full(np.swapaxes(J_c, -1, -2).shape, np.nan)
    N = np.full((*J_c.shape[:-2], len(unknown), len(angles)), np.nan)
    ok = ~singular
    if np.any(ok):
        square = J.shape[-2] == len(unknown)
        M[ok] = np.linalg.inv(J_c[ok]) if square else np.linalg.pinv(J_c[ok])
        N[ok] = -M[ok] @ J_f[ok]
    return Linearization(measured, zeta_rpy, J_c, J_f, M, N, cond, singular, unknown, angles)


def linearization(
    robot: Robot,
    zeta: ArrayLike,
    measured: str = "lengths",
    measured_angles: Sequence[int | str] | None = None,
) -> Linearization:
    """Eq. 4.6 at one pose; raises :class:`SingularPoseError` where J_c is singular.

    ``measured_angles``: the measured RPY angles, names (``"roll"``, ``"pitch"``, ``"yaw"``)
    or indices 3-5; default (None) roll and pitch for n < 6, none for n >= 6.
    """
    angles = check_robot(robot, measured_angles)
    zeta = as_pose(zeta)
    if zeta.shape != (6,):
        raise ConfigurationError(f"zeta: expected one pose (6,), got {zeta.shape}; use *_batch")
    J = measurement_jacobian(robot, zeta, measured)
    lin = linearize(J, measured, rpy_poses(robot, zeta), angles)
    if lin.singular:
        names = [COORDINATES[i] for i in lin.unknown]
        measured_names = [COORDINATES[i] for i in lin.measured_angles]
        raise SingularPoseError(
            f"J_c of the {measured} is singular at zeta = {zeta.tolist()} "
            f"(condition number {float(lin.condition):.3g} > {SINGULAR_CONDITION:.0e}): "
            f"{measured} and {measured_names or 'no angle'} do not determine {names} to first "
            "order"
        )
    return lin


def linearization_batch(
    robot: Robot,
    zetas: ArrayLike,
    measured: str = "lengths",
    measured_angles: Sequence[int | str] | None = None,
) -> Linearization:
    """Eq. 4.6 at N poses (N, 6); singular poses are flagged and get NaN matrices."""
    angles = check_robot(robot, measured_angles)
    zetas = as_pose(zetas, "zetas").reshape(-1, 6)
    J = measurement_jacobian_batch(robot, zetas, measured)
    return linearize(J, measured, rpy_poses(robot, zetas), angles)


def resolve_angles(
    n_cables: int, measured_angles: Sequence[int | str] | None = None
) -> tuple[int, ...]:
    """RPY indices (ascending) of the measured angles from names or indices 3-5.

    None: the thesis's inclinometers (roll, pitch) for n < 6 cables, no angle for n >= 6.
    """
    if measured_angles is None:
        return tuple(TILT_RPY) if n_cables < 6 else ()
    if isinstance(measured_angles, str):
        measured_angles = (measured_angles,)
    out = []
    for a in measured_angles:
        if isinstance(a, (int, np.integer)) and not isinstance(a, bool) and 3 <= a <= 5:
            out.append(int(a))
        elif a in ANGLE_NAMES:
            out.append(3 + ANGLE_NAMES.index(a))
        else:
            raise ConfigurationError(
                f"measured_angles: {a!r} is not an RPY angle; use {ANGLE_NAMES} or 3, 4, 5"
            )
    if len(set(out)) != len(out):
        raise ConfigurationError(f"measured_angles: repeated angle in {measured_angles}")
    return tuple(sorted(out))


def unknown_coordinates(measured_angles: Sequence[int]) -> tuple[int, ...]:
    """RPY indices of the unknown coordinates: all but the measured angles (positions first)."""
    return tuple(i for i in range(6) if i not in measured_angles)
