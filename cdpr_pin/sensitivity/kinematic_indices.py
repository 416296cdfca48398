"""Kinematic sensitivity indices of the direct kinematics (thesis Secs. 4.1-4.3).

With ``[dp; dpsi] = M d theta`` (Eq. 4.8) and ``[dp; dpsi] = N d zeta_f`` (Eq. 4.19), the
indices are induced norms ``||.||_{inf,2}`` of the position rows (3) and the yaw row (1):

    measured lengths l:      S^{p,l} = ||M_{l,p}||        (Eq. 4.38)   [m/m]
                             S^{psi,l} = ||M_{l,psi}||    (Eq. 4.39)   [rad/m]
                             S^{p,zeta_f} = ||N_{l,p}||   (Eq. 4.44)   [m/rad]
                             S^{psi,zeta_f} = ||N_{l,psi}|| (Eq. 4.45) [rad/rad]
    measured swivel sigma:   Eqs. 4.53, 4.54, 4.59, 4.60 with M_sigma, N_sigma
                             [m/rad], [rad/rad], [m/rad], [rad/rad]

The measurement errors are bounded in the infinity norm (each sensor independently) and the
position error is measured by its 2-norm (the distance); for the yaw row the induced norm is
the 1-norm of the row (``||dpsi||_2`` of Eq. 4.16 is ``|dpsi|``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdpr_pin.sensitivity.linearization import Linearization, linearization, linearization_batch
from cdpr_pin.sensitivity.norms import norm_inf_2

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

    ``position``/``yaw``: sensitivity of p and psi to the measured variables (m/m, rad/m for
    lengths; m/rad, rad/rad for swivel); ``position_tilt``/``yaw_tilt``: to roll/pitch errors
    (m/rad, rad/rad). ``linearization`` holds J_c, J_f, M, N (Eqs. 4.6, 4.8, 4.19).
    """

    measured: str
    position: float | np.ndarray
    yaw: float | np.ndarray
    position_tilt: float | np.ndarray
    yaw_tilt: float | np.ndarray
    linearization: Linearization

    @property
    def M(self) -> np.ndarray:
        """J_c^-1 (.., 4, 4): rows x, y, z, yaw (Eq. 4.8)."""
        return self.linearization.M

    @property
    def N(self) -> np.ndarray:
        """-J_c^-1 J_f (.., 4, 2): rows x, y, z, yaw; columns roll, pitch (Eq. 4.19)."""
        return self.linearization.N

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
    def condition(self):
        return self.linearization.condition

    @property
    def units(self) -> dict[str, str]:
        return UNITS[self.measured]

    def as_dict(self) -> dict[str, float | np.ndarray]:
        return {name: getattr(self, name) for name in INDEX_NAMES}


def _norms(M: np.ndarray, singular: np.ndarray) -> np.ndarray:
    """||M||_{inf,2} of a batch (N, k, m), NaN where singular."""
    out = np.full(M.shape[0], np.nan)
    ok = ~singular
    if np.any(ok):
        out[ok] = norm_inf_2(M[ok])
    return out


def from_linearization(lin: Linearization) -> SensitivityIndices:
    """The four indices (Eqs. 4.38-4.45 / 4.53-4.60) from M and N."""
    single = lin.M.ndim == 2
    M = lin.M.reshape(-1, 4, 4)
    N = lin.N.reshape(-1, 4, 2)
    singular = np.asarray(lin.singular).reshape(-1)
    values = [
        _norms(M[:, :3], singular),
        _norms(M[:, 3:], singular),
        _norms(N[:, :3], singular),
        _norms(N[:, 3:], singular),
    ]
    if single:
        values = [float(v[0]) for v in values]
    return SensitivityIndices(lin.measured, *values, lin)


def indices(robot, zeta, measured: str = "lengths") -> SensitivityIndices:
    """Sensitivity indices at one pose ``zeta`` (6,) of the robot's parametrization.

    Parameters
    ----------
    robot : Robot
        A 4-cable robot; any orientation parametrization (indices are built in RPY).
    zeta : array_like (6,)
        Pose [m, rad]; for meaningful values an equilibrium pose (roll and pitch follow from
        statics, as in the thesis).
    measured : {"lengths", "swivel"}
        Measured cable variables: lengths (Eqs. 4.38, 4.39, 4.44, 4.45) or swivel angles
        (Eqs. 4.53, 4.54, 4.59, 4.60).

    Returns
    -------
    SensitivityIndices
        ``.position``, ``.yaw``, ``.position_tilt``, ``.yaw_tilt`` as SI floats.

    Raises
    ------
    SingularPoseError
        J_c is singular (e.g. swivel angles with all swivel axes parallel).
    ConfigurationError
        Unknown ``measured``, not 4 cables, bad pose.
    """
    return from_linearization(linearization(robot, zeta, measured))


def indices_batch(robot, zetas, measured: str = "lengths") -> SensitivityIndices:
    """Indices at N poses (N, 6) (closed-form Jacobians); NaN and ``singular`` flags."""
    return from_linearization(linearization_batch(robot, zetas, measured))
