"""Maximum position and yaw errors of the direct kinematics for bounded measurement errors.

Thesis Eqs. 4.46-4.47 (lengths) and 4.61-4.62 (swivel), with ``|d theta_i| <= d theta_max``
and ``|d zeta_f,j| <= d zeta_f,max``:

    ||dp||_2 <= S^{p,theta} d theta_max + S^{p,zeta_f} d zeta_f,max
    |dpsi|   <= S^{psi,theta} d theta_max + S^{psi,zeta_f} d zeta_f,max

Correction to the thesis: it writes these with "=", but for the position they are only upper
bounds (triangle inequality; the worst length errors and the worst roll/pitch errors need not
push p the same way). The exact worst case over the box of all six errors is the induced norm
of the stacked matrix ``||[M_p d theta_max, N_p d zeta_f,max]||_{inf,2}`` (6 columns, exact by
vertex enumeration); ``combined="exact"`` returns it. For the yaw row both coincide: the
induced norm of a row is its 1-norm, which is additive over the blocks.

For other splits (:mod:`cdpr_pin.sensitivity.linearization`) ``d zeta_f,max`` bounds the
errors of the measured angles and the "yaw" error is the 2-norm of the unknown angles' error
(0 when every angle is measured: the orientation error is then the attitude sensor's own).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.sensitivity.kinematic_indices import SensitivityIndices, indices
from cdpr_pin.sensitivity.norms import norm_inf_2

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.sensitivity.maps import SensitivityMap


COMBINED = ("thesis", "exact")


def _bound(value: Any, name: str) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(f"{name} must be a number (SI units), got {value!r}") from exc
    if not np.isfinite(out) or out < 0.0:
        raise ConfigurationError(f"{name} must be finite and >= 0 (SI units), got {value!r}")
    return out


def accuracy(
    idx: SensitivityIndices | SensitivityMap,
    measurement_bound: float | NDArray[np.float64],
    tilt_bound: float | NDArray[np.float64] = 0.0,
) -> tuple[Any, Any]:
    """Eqs. 4.46-4.47 / 4.61-4.62 from computed indices (floats or arrays).

    Parameters
    ----------
    idx : SensitivityIndices
    measurement_bound : float
        ``d l_max`` [m] (lengths) or ``d sigma_max`` [rad] (swivel).
    tilt_bound : float
        ``d zeta_f,max`` [rad], bound of the roll and pitch errors.

    Returns
    -------
    (position_error [m], yaw_error [rad])
    """
    d_theta = _bound(measurement_bound, "measurement_bound")
    d_tilt = _bound(tilt_bound, "tilt_bound")
    position = idx.position * d_theta + idx.position_tilt * d_tilt
    yaw = idx.yaw * d_theta + idx.yaw_tilt * d_tilt
    return position, yaw


def exact_accuracy(
    idx: SensitivityIndices,
    measurement_bound: float | NDArray[np.float64],
    tilt_bound: float | NDArray[np.float64] = 0.0,
) -> tuple[Any, Any]:
    """Exact worst-case ``(||dp||_2, |dpsi|)`` over the box of all errors (see module notes)."""
    d_theta = _bound(measurement_bound, "measurement_bound")
    d_tilt = _bound(tilt_bound, "tilt_bound")
    stacked = np.concatenate([idx.M * d_theta, idx.N * d_tilt], axis=-1)  # (.., u, n + k)
    singular = np.asarray(idx.linearization.singular)
    flat = stacked.reshape(int(np.prod(stacked.shape[:-2])), *stacked.shape[-2:])
    ok = ~singular.reshape(-1)
    position = np.full(flat.shape[0], np.nan)
    yaw = np.full(flat.shape[0], np.nan)
    if np.any(ok):
        position[ok] = norm_inf_2(flat[ok, :3])
        yaw[ok] = norm_inf_2(flat[ok, 3:]) if flat.shape[1] > 3 else 0.0
    if stacked.ndim == 2:
        return float(position[0]), float(yaw[0])
    return position, yaw


def max_errors(
    robot: Robot,
    zeta: ArrayLike,
    measured: str = "lengths",
    measurement_bound: float | None = None,
    tilt_bound: float = 0.0,
    combined: str = "thesis",
    measured_angles: Sequence[int | str] | None = None,
) -> tuple[float, float]:
    """Maximum position [m] and yaw [rad] errors at a pose (Eqs. 4.46-4.47, 4.61-4.62).

    Parameters
    ----------
    robot, zeta, measured
        As :func:`cdpr_pin.sensitivity.indices`.
    measurement_bound : float
        ``d l_max`` [m] for lengths, ``d sigma_max`` [rad] for swivel (required).
    tilt_bound : float
        Roll/pitch error bound ``d zeta_f,max`` [rad] (default 0).
    combined : {"thesis", "exact"}
        ``"thesis"``: sum of the separate maxima (Eqs. 4.46-4.47, an upper bound);
        ``"exact"``: exact maximum over the joint error box.
    measured_angles : as :func:`cdpr_pin.sensitivity.indices` (default: roll and pitch for
        n < 6 cables, none for n >= 6); ``tilt_bound`` bounds their errors.

    Returns
    -------
    (float, float)
        ``(max ||dp||_2 [m], max |dpsi| [rad])``.
    """
    if measurement_bound is None:
        raise ConfigurationError(
            "max_errors needs measurement_bound (m for lengths, rad for swivel)"
        )
    if combined not in COMBINED:
        raise ConfigurationError(f"combined must be one of {COMBINED}, got {combined!r}")
    idx = indices(robot, zeta, measured, measured_angles)
    if combined == "exact":
        return exact_accuracy(idx, measurement_bound, tilt_bound)
    position, yaw = accuracy(idx, measurement_bound, tilt_bound)
    return float(position), float(yaw)
