"""Kinematic sensitivity indices of the direct kinematics (thesis Secs. 4.1-4.3), for any
split of unknown and measured coordinates and any number of cables.

With ``d zeta_c = M d theta`` (Eq. 4.8) and ``d zeta_c = N d zeta_f`` (Eq. 4.19), the
indices are induced norms ``||.||_{inf,2}`` of the position rows (3) and the rows of the
unknown angles. In the thesis's split (4 cables, roll and pitch measured) the unknown angle is
the yaw alone:

    measured lengths l:      S^{p,l} = ||M_{l,p}||        (Eq. 4.38)   [m/m]
                             S^{psi,l} = ||M_{l,psi}||    (Eq. 4.39)   [rad/m]
                             S^{p,zeta_f} = ||N_{l,p}||   (Eq. 4.44)   [m/rad]
                             S^{psi,zeta_f} = ||N_{l,psi}|| (Eq. 4.45) [rad/rad]
    measured swivel sigma:   Eqs. 4.53, 4.54, 4.59, 4.60 with M_sigma, N_sigma
                             [m/rad], [rad/rad], [m/rad], [rad/rad]

The measurement errors are bounded in the infinity norm (each sensor independently) and the
position error is measured by its 2-norm (the distance); for the yaw row the induced norm is
the 1-norm of the row (``||dpsi||_2`` of Eq. 4.16 is ``|dpsi|``).

Other splits (:mod:`cdpr_pin.sensitivity.linearization`) keep the field names: ``yaw`` is the
index of the unknown RPY angles (the 2-norm of their error vector: all three with lengths
alone on n >= 6 cables; 0 when an IMU measures all of them) and ``*_tilt`` are the indices with
respect to the measured angles (0 when none is measured). ``orientation`` and the
``*_free`` properties name them for any split.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from cdpr_pin.sensitivity.linearization import (
    COORDINATES,
    Linearization,
    linearization,
    linearization_batch,
)
from cdpr_pin.sensitivity.norms import norm_inf_2

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


#: SI unit of each index, by measured variable.
_TILT_UNITS = {"position_tilt": "m/rad", "yaw_tilt": "rad/rad"}
UNITS = {
    "lengths": {"position": "m/m", "yaw": "rad/m", **_TILT_UNITS},
    "swivel": {"position": "m/rad", "yaw": "rad/rad", **_TILT_UNITS},
}
INDEX_NAMES = ("position", "yaw", "position_tilt", "yaw_tilt")


@dataclass(frozen=True)
class SensitivityIndices:
    """Indices at one pose (floats) or N poses (arrays (N,), NaN where singular), SI units.

    ``position``/``yaw``: sensitivity of p and of the unknown angles (psi in the thesis) to
    the measured cable variables (m/m, rad/m for lengths; m/rad, rad/rad for swivel);
    ``position_tilt``/``yaw_tilt``: to the errors of the measured angles (roll/pitch in the
    thesis) (m/rad, rad/rad). ``linearization`` holds J_c, J_f, M, N (Eqs. 4.6, 4.8, 4.19).
    """

    measured: str
    position: float | np.ndarray
    yaw: float | np.ndarray
    position_tilt: float | np.ndarray
    yaw_tilt: float | np.ndarray
    linearization: Linearization

    @property
    def M(self) -> np.ndarray:
        """J_c^-1 or J_c^+ (.., u, n): rows the unknown coordinates (x, y, z, yaw in the
        thesis), columns the cable variables (Eq. 4.8)."""
        return self.linearization.M

    @property
    def N(self) -> np.ndarray:
        """-M J_f (.., u, k): rows as M; columns the measured angles (roll, pitch in the
        thesis) (Eq. 4.19)."""
        return self.linearization.N

    @property
    def orientation(self) -> float | np.ndarray:
        """Index of the unknown angles (``yaw`` in the thesis's split)."""
        return self.yaw

    @property
    def position_free(self) -> float | np.ndarray:
        """Position index w.r.t. the measured angles (``position_tilt``)."""
        return self.position_tilt

    @property
    def orientation_free(self) -> float | np.ndarray:
        """Unknown-angle index w.r.t. the measured angles (``yaw_tilt``)."""
        return self.yaw_tilt

    @property
    def unknown(self) -> tuple[str, ...]:
        """Names of the unknown RPY coordinates (the rows of M and N)."""
        return tuple(COORDINATES[i] for i in self.linearization.unknown)

    @property
    def measured_angles(self) -> tuple[str, ...]:
        """Names of the measured RPY angles (the columns of N)."""
        return tuple(COORDINATES[i] for i in self.linearization.measured_angles)

    @property
    def M_position(self) -> np.ndarray:
        return self.M[..., :3, :]

    @property
    def M_yaw(self) -> np.ndarray:
        return self.M[..., 3:, :]

    @property
    def N_position(self) -> np.ndarray:
        return self.N[..., :3, :]

    @property
    def N_yaw(self) -> np.ndarray:
        return self.N[..., 3:, :]

    @property
    def condition(self) -> Any:
        return self.linearization.condition

    @property
    def units(self) -> dict[str, str]:
        return UNITS[self.measured]

    def as_dict(self) -> dict[str, float | np.ndarray]:
        return {name: getattr(self, name) for name in INDEX_NAMES}


def _norms(M: np.ndarray, singular: np.ndarray) -> np.ndarray:
    """||M||_{inf,2} of a batch (N, k, m), NaN where singular; 0 for an empty matrix (no
    unknown angle, or no measured angle)."""
    out = np.full(M.shape[0], np.nan)
    ok = ~singular
    if 0 in M.shape[1:]:
        out[ok] = 0.0
    elif np.any(ok):
        out[ok] = norm_inf_2(M[ok])
    return out


def from_linearization(lin: Linearization) -> SensitivityIndices:
    """The four indices (Eqs. 4.38-4.45 / 4.53-4.60) from M and N."""
    single = lin.M.ndim == 2
    count = int(np.prod(lin.M.shape[:-2]))
    M = lin.M.reshape(count, *lin.M.shape[-2:])
    N = lin.N.reshape(count, *lin.N.shape[-2:])
    singular = np.asarray(lin.singular).reshape(-1)
    values = [
        _norms(M[:, :3], singular),
        _norms(M[:, 3:], singular),
        _norms(N[:, :3], singular),
        _norms(N[:, 3:], singular),
    ]
    if single:
        values = [float(v[0]) for v in values]  # type: ignore[misc]
    return SensitivityIndices(lin.measured, *values, lin)  # type: ignore[arg-type, call-arg]


def indices(
    robot: Robot,
    zeta: ArrayLike,
    measured: str = "lengths",
    measured_angles: Sequence[int | str] | None = None,
) -> SensitivityIndices:
    """Sensitivity indices at one pose ``zeta`` (6,) of the robot's parametrization.

    Parameters
    ----------
    robot : Robot
        Any robot with ``n + len(measured_angles) >= 6``; any orientation parametrization
        (indices are built in RPY).
    zeta : array_like (6,)
        Pose [m, rad]; for meaningful values an equilibrium pose (roll and pitch follow from
        statics, as in the thesis).
    measured : {"lengths", "swivel"}
        Measured cable variables: lengths (Eqs. 4.38, 4.39, 4.44, 4.45) or swivel angles
        (Eqs. 4.53, 4.54, 4.59, 4.60).
    measured_angles : None or sequence of "roll", "pitch", "yaw" (or RPY indices 3-5)
        Angles measured by attitude sensors; default roll and pitch (the thesis's
        inclinometers) for n < 6 cables, none for n >= 6.

    Returns
    -------
    SensitivityIndices
        ``.position``, ``.yaw``, ``.position_tilt``, ``.yaw_tilt`` as SI floats.

    Raises
    ------
    SingularPoseError
        J_c is singular (e.g. swivel angles with all swivel axes parallel).
    ConfigurationError
        Unknown ``measured`` or angle, fewer measurements than unknowns, bad pose.
    """
    return from_linearization(linearization(robot, zeta, measured, measured_angles))


def indices_batch(
    robot: Robot,
    zetas: ArrayLike,
    measured: str = "lengths",
    measured_angles: Sequence[int | str] | None = None,
) -> SensitivityIndices:
    """Indices at N poses (N, 6) (closed-form Jacobians); NaN and ``singular`` flags."""
    return from_linearization(linearization_batch(robot, zetas, measured, measured_angles))
