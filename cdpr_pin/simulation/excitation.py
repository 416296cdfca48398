"""Start of a swing: locked lengths of an equilibrium and an excitation on the free motions.

Sec. 3.1: the platform is excited by an impulse with locked winches and swings with taut
cables. An impulse gives an initial twist; only its component in the free directions
survives the constraints, so the excitation is given directly on the free coordinates:
``zeta_dot = J_l^perp^T zeta_f_dot`` and ``v = Xi_l^perp^T zeta_f_dot`` (Eqs. 2.95, 2.99,
the free-twist basis of Eq. 2.87). An initial offset on the free coordinates is the other
option; the pose is then brought back onto ``l(zeta) = L`` by moving the controlled
coordinates (mass-weighted projection).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import ConfigurationError
from ..platform import Platform
from .dynamics import LockedCableDynamics


@dataclass(frozen=True)
class InitialState:
    """Pinocchio state ``q`` (7,), body twist ``v_body`` (6,) and locked lengths (n,) [m]."""

    q: np.ndarray
    v_body: np.ndarray
    locked_lengths: np.ndarray
    zeta: np.ndarray  # initial pose (6,)
    twist: np.ndarray  # initial world twist [p_dot; omega] (6,)


def _free_vector(robot, value, name):
    if value is None:
        return np.zeros(robot.n_free)
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (robot.n_free,) or not np.all(np.isfinite(arr)):
        raise ConfigurationError(f"{name}: need {robot.n_free} finite values, got {value}")
    return arr


def initial_state(robot, zeta_center, free_velocity=None, free_offset=None, locked_lengths=None):
    """Initial state of a swing about ``zeta_center`` (usually an equilibrium pose).

    Parameters
    ----------
    zeta_center : (6,) pose whose cable lengths are locked (unless ``locked_lengths``).
    free_velocity : (n_free,) initial rates of the free coordinates [rad/s or m/s].
    free_offset : (n_free,) initial offset of the free coordinates [rad or m].
    """
    zeta_center = np.asarray(zeta_center, dtype=float)
    zf_dot = _free_vector(robot, free_velocity, "free_velocity")
    zf_off = _free_vector(robot, free_offset, "free_offset")
    if locked_lengths is None:
        locked_lengths = robot.inverse_kinematics(zeta_center).lengths
    dyn = LockedCableDynamics(robot, locked_lengths)
    zeta = zeta_center.copy()
    zeta[list(robot.free)] += zf_off
    q = robot.configuration(zeta)
    q, _, res = dyn.project(q, np.zeros(6))
    if res > 1e-9:
        raise ConfigurationError(f"cannot bring the start pose onto the locked lengths ({res} m)")
    zeta = robot.pose_from_configuration(q)
    twist = robot.free_controlled(zeta).free_twist_basis @ zf_dot
    R = robot.orientation.matrix(zeta[3:])
    v_body = Platform.body_velocity(R, twist)
    return InitialState(q, v_body, np.asarray(locked_lengths, dtype=float), zeta, twist)
