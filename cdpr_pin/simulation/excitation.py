"""Start of a swing: locked lengths of an equilibrium and an excitation on the free motions.

Sec. 3.1: the platform is excited by an impulse with locked winches and swings with taut
cables. An impulse gives an initial twist; only its component in the free directions
survives the constraints. Three ways to give it: directly on the free coordinates,
``zeta_dot = J_l^perp^T zeta_f_dot`` and ``v = Xi_l^perp^T zeta_f_dot`` (Eqs. 2.95, 2.99,
the free-twist basis of Eq. 2.87); an arbitrary twist projected on those directions; or an
impulsive wrench, whose velocity jump is the mass-weighted (KKT) projection.

An initial offset on the free coordinates is the other option; the pose is then brought
back onto ``l(zeta) = L`` by moving the controlled coordinates (continuation along the
nullspace, then Newton with ``J_c``). Where ``J_c`` is ill-conditioned (yaw poorly held by
the lengths, docs/dynamics.md) the free coordinates reach a fold after a small offset:
:class:`ConvergenceError` says so; a velocity excitation always works.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import ConfigurationError, ConvergenceError
from cdpr_pin.model.length_fit import fit_controlled
from cdpr_pin.model.platform import Platform
from cdpr_pin.simulation.dynamics import LockedCableDynamics

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


@dataclass(frozen=True)
class InitialState:
    """Pinocchio state ``q`` (7,), body twist ``v_body`` (6,) and locked lengths (n,) [m]."""

    q: np.ndarray
    v_body: np.ndarray
    locked_lengths: np.ndarray
    zeta: np.ndarray  # initial pose (6,)
    twist: np.ndarray  # initial world twist [p_dot; omega] (6,)


def _free_vector(robot: Robot, value: Any, name: str) -> Any:
    if value is None:
        return np.zeros(robot.n_free)
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (robot.n_free,) or not np.all(np.isfinite(arr)):
        raise ConfigurationError(f"{name}: need {robot.n_free} finite values, got {value}")
    return arr


def initial_state(
    robot: Robot,
    zeta_center: ArrayLike,
    free_velocity: ArrayLike | None = None,
    free_offset: ArrayLike | None = None,
    locked_lengths: ArrayLike | None = None,
    twist: NDArray[np.float64] | None = None,
    impulse: NDArray[np.float64] | None = None,
) -> InitialState:
    """Initial state of a swing about ``zeta_center`` (usually an equilibrium pose).

    Parameters
    ----------
    zeta_center : (6,) pose whose cable lengths are locked (unless ``locked_lengths``).
    free_velocity : (n_free,) initial rates of the free coordinates [rad/s or m/s].
    free_offset : (n_free,) initial offset of the free coordinates [rad or m].
    twist : (6,) world twist ``[p_dot; omega]``, projected (least squares) on the free
        directions ``Xi_l^perp^T`` (Eq. 2.99).
    impulse : (6,) impulsive wrench ``[f; m_P]`` [N s, N m s] (world axes, about P): the
        velocity jump of the constrained body, ``dv = (I - M^-1 J^T A^-1 J) M^-1 iota``.

    The velocity contributions of ``free_velocity``, ``twist`` and ``impulse`` add up.
    """
    robot.require_under_actuated("a swing")
    zeta_center = np.asarray(zeta_center, dtype=float)
    zf_dot = _free_vector(robot, free_velocity, "free_velocity")
    zf_off = _free_vector(robot, free_offset, "free_offset")
    if locked_lengths is None:
        locked_lengths = robot.inverse_kinematics(zeta_center).lengths
    locked_lengths = np.asarray(locked_lengths, dtype=float)
    zeta = _hold_free(robot, zeta_center.copy(), locked_lengths)
    steps = max(1, int(np.ceil(np.abs(zf_off).max() / 1e-3)))
    for _ in range(steps):  # continuation: predictor along the free motions, then Newton
        zeta = zeta + robot.free_controlled(zeta).nullspace @ (zf_off / steps)
        zeta = _hold_free(robot, zeta, locked_lengths)
    zeta[list(robot.free)] = zeta_center[list(robot.free)] + zf_off  # exact (predictor drift)
    zeta = _hold_free(robot, zeta, locked_lengths)
    basis = robot.free_controlled(zeta).free_twist_basis
    v_world = basis @ zf_dot
    if twist is not None:
        v_world = v_world + basis @ np.linalg.lstsq(basis, _six(twist, "twist"), rcond=None)[0]
    R = robot.orientation.matrix(zeta[3:])
    v_body = Platform.body_velocity(R, v_world)
    q = robot.configuration(zeta)
    if impulse is not None:
        v_body = v_body + _impulse_response(robot, q, R, locked_lengths, _six(impulse, "impulse"))
    v_world = np.concatenate([R @ v_body[:3], R @ v_body[3:]])
    return InitialState(q, v_body, locked_lengths, zeta, v_world)


def _six(value: Any, name: str) -> Any:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (6,) or not np.all(np.isfinite(arr)):
        raise ConfigurationError(f"{name}: need 6 finite values, got {value}")
    return arr


def _impulse_response(
    robot: Robot, q: NDArray[np.float64], R: Any, lengths: Any, impulse: Any
) -> Any:
    """Body-twist jump of the locked-cable platform under a world impulse about P."""
    dyn = LockedCableDynamics(robot, lengths)
    iota_body = np.concatenate([R.T @ impulse[:3], R.T @ impulse[3:]])
    J = dyn.cables(q).J
    dv = dyn.M_inv @ iota_body
    MiJt = dyn.M_inv @ J.T
    return dv - MiJt @ np.linalg.solve(J @ MiJt, J @ dv)


def _hold_free(
    robot: Robot, zeta: NDArray[np.float64], lengths: Any, tol: float = 1e-13, max_iter: int = 50
) -> Any:
    """Controlled coordinates back onto the locked lengths (free ones held):
    :func:`~cdpr_pin.model.length_fit.fit_controlled`; ConvergenceError at a fold."""
    fit = fit_controlled(robot, zeta, lengths, tol=tol, max_iter=max_iter)
    if fit.ok:
        return fit.zeta[0]
    raise ConvergenceError(
        f"cannot bring the start pose onto the locked lengths (residual {fit.residual[0]:.3g}"
        f" m, cond(J_c) = {fit.condition[0]:.3g}): the free coordinates cannot take this offset "
        "here (fold of the free-motion manifold); use a smaller offset or free_velocity",
        {
            "zeta": fit.zeta[0],
            "residual": fit.residual[0],
            "condition": fit.condition[0],
            "fit": fit,
        },
    )
