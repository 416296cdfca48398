"""Kinematic sensitivity of the direct kinematics to measurement errors (thesis Ch. 4).

- :func:`norm_inf_2`: exact induced norm ``||M||_{inf,2}`` (re-exported from
  :mod:`cdpr_pin.sensitivity.norms`).
- :func:`indices`: the four indices at a pose, lengths (Eqs. 4.38, 4.39, 4.44, 4.45) or
  swivel angles (Eqs. 4.53, 4.54, 4.59, 4.60) measured with roll and pitch.
- :func:`max_errors`: maximum position and yaw errors (Eqs. 4.46-4.47, 4.61-4.62).
- :func:`sensitivity_map`: all of them over a static workspace or explicit poses.
"""

from cdpr_pin.sensitivity.bounds import accuracy, exact_accuracy, max_errors
from cdpr_pin.sensitivity.kinematic_indices import UNITS, SensitivityIndices, indices, indices_batch
from cdpr_pin.sensitivity.linearization import (
    Linearization,
    linearization,
    linearization_batch,
    rpy_poses,
)
from cdpr_pin.sensitivity.maps import SensitivityMap, sensitivity_map
from cdpr_pin.sensitivity.norms import norm_inf_2

__all__ = [
    "UNITS",
    "Linearization",
    "SensitivityIndices",
    "SensitivityMap",
    "accuracy",
    "exact_accuracy",
    "indices",
    "indices_batch",
    "linearization",
    "linearization_batch",
    "max_errors",
    "norm_inf_2",
    "rpy_poses",
    "sensitivity_map",
]
