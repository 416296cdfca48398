"""Predicted sensor signals of simulated swings (complex-step safe).

* swivel angles sigma_i (Eq. 2.10) of the package's cable reference
  (:func:`cdpr_pin.kinematics.cables.geometry`), absolute or as increments (the offset
  sigma^0 is then a global unknown of the estimator);
* inclinometer roll and pitch (RPY sense) of the sensor models of
  :mod:`cdpr_pin.experiments.sensors`: ``"ideal"`` reads the true angles (thesis Sec. 3.3),
  the tilt of ``-R^T g``; ``"accelerometer"`` the tilt of the specific force at the mounting
  point (:func:`~cdpr_pin.experiments.sensors.specific_force_tilt`). A kinematic method
  cannot predict the latter while the platform swings; a dynamic one can.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.experiments.sensors import specific_force_angles, specific_force_tilt
from cdpr_pin.kinematics import cables
from cdpr_pin.simulation.dynamics import quaternion_matrix

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from cdpr_pin.model.robot import Robot

INCLINOMETERS = ("ideal", "accelerometer", "none")
SWIVELS = ("absolute", "incremental", "none")


def swivel_angles(robot: Robot, x: np.ndarray) -> np.ndarray:
    """Swivel angles (..., n) [rad] at states ``x`` (..., 13)."""
    R = quaternion_matrix(x[..., :7])
    p_WA = x[..., None, :3] + np.einsum("...ij,nj->...ni", R, robot.p_PA)
    pul = robot.pulleys
    return cables.geometry(p_WA, pul.p_WD, pul.R_WD, pul.radius, check=False).swivel


def tilt(
    x: np.ndarray, v_dot: np.ndarray, kind: str, p_PS: ArrayLike, gravity: ArrayLike
) -> np.ndarray:
    """Inclinometer roll and pitch (..., 2) [rad] at states ``x`` (..., 13).

    ``kind`` "ideal" or "accelerometer"; the latter uses the body accelerations ``v_dot``
    (..., 6), the sensor position ``p_PS`` (3,) in P [m] and ``gravity`` (3,) [m/s^2].
    """
    R = quaternion_matrix(x[..., :7])
    if kind == "ideal":
        return specific_force_angles(-np.einsum("...ji,j->...i", R, np.asarray(gravity)))
    return specific_force_tilt(R, x[..., 7:], v_dot, p_PS, gravity)
