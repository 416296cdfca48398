"""Locked-cable free motion of a batch of swings with the mass properties as parameters.

State ``x = [p_WP (3), quaternion xyzw (4), v_b (6)]`` (13,), the Pinocchio free-flyer
state. KKT system of :class:`~cdpr_pin.simulation.LockedCableDynamics` (thesis Sec. 3.1),
with ``M`` and ``h`` from :mod:`.body` and mass-proportional (Rayleigh) damping
``f_d = -beta M v_b`` (every mode decays at ``beta / 2`` [1/s]):

.. math::

    M \\dot v_b + h = -\\beta M v_b - J^T \\tau, \\qquad
    J \\dot v_b = -\\gamma - 2 \\alpha J v_b - \\alpha^2 (l - L),

the last two terms a critically damped Baumgarte stabilization (rate ``alpha``) that acts
only off the constraint manifold (the initial states lie on it, :mod:`.chart`).
``p_dot = R v``, ``quat_dot = quat (x) [omega; 0] / 2``. The cable lengths ``l``, the body
Jacobian ``J`` and the drift ``gamma = J_dot v_b`` (Eq. 2.78) are the package's numpy
reference (:meth:`~cdpr_pin.simulation.LockedCableDynamics.cables_batch` on
:mod:`cdpr_pin.kinematics.cables`), which is complex-step safe: every array here may carry
tangents (:mod:`cdpr_pin.kinematics.complex_step`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.dynamic.body import bias_forces, spatial_inertia
from cdpr_pin.kinematics.spatial import cross
from cdpr_pin.simulation.dynamics import LockedCableDynamics, quaternion_matrix

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot

BAUMGARTE = 20.0  # [1/s] default stabilization rate


def cable_model(robot: Robot) -> LockedCableDynamics:
    """The robot's cable reference for batches of states (its locked lengths are unused)."""
    return LockedCableDynamics(robot, np.ones(robot.n_cables))


@dataclass(frozen=True)
class MotionParameters:
    """Parameters of B motions: locked lengths (B, n) [m], COG (B, 3) [m], inertia about the
    COG (B, 3, 3) [kg m^2], damping beta (B,) [1/s]; mass [kg] and gravity (3,) [m/s^2]."""

    lengths: np.ndarray
    p_PG: np.ndarray
    I_G: np.ndarray
    damping: np.ndarray
    mass: float
    gravity: np.ndarray


def quaternion_product(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Hamilton products ``q1 q2`` (..., 4) of quaternions ``[x, y, z, w]`` (complex-safe)."""
    v1, w1 = q1[..., :3], q1[..., 3:]
    v2, w2 = q2[..., :3], q2[..., 3:]
    vec = w1 * v2 + w2 * v1 + cross(v1, v2)
    return np.concatenate([vec, w1 * w2 - (v1 * v2).sum(axis=-1, keepdims=True)], axis=-1)


class FreeMotion:
    """Right-hand side of the locked-cable ODE for a batch of B motions (module docstring).

    The mass matrix is constant in body coordinates: formed and inverted once per batch.
    """

    def __init__(
        self, cables: LockedCableDynamics, params: MotionParameters, baumgarte: float = BAUMGARTE
    ) -> None:
        self.cables, self.params, self.alpha = cables, params, float(baumgarte)
        self.M = spatial_inertia(params.mass, params.p_PG, params.I_G)
        self.M_inv = np.linalg.inv(self.M)

    def accelerations(self, x: np.ndarray, R: np.ndarray | None = None) -> tuple:
        """Body accelerations (B, 6), tensions (B, n) [N] and the cable state at states ``x``
        (B, 13); ``R`` (B, 3, 3) their rotations if already known."""
        par = self.params
        R = quaternion_matrix(x[:, :7]) if R is None else R
        v_b = x[:, 7:]
        cs = self.cables.cables_batch(x[:, :7], v_b)
        g_P = np.swapaxes(R, -1, -2) @ par.gravity
        f = -bias_forces(par.mass, par.p_PG, self.M, v_b, g_P)
        f = f - par.damping[:, None] * (self.M @ v_b[..., None])[..., 0]
        a_free = (self.M_inv @ f[..., None])[..., 0]
        MiJt = self.M_inv @ np.swapaxes(cs.J, -1, -2)
        l_dot = (cs.J @ v_b[..., None])[..., 0]
        gamma = cs.drift + 2.0 * self.alpha * l_dot + self.alpha**2 * (cs.lengths - par.lengths)
        rhs = (cs.J @ a_free[..., None])[..., 0] + gamma
        tau = np.linalg.solve(cs.J @ MiJt, rhs[..., None])[..., 0]
        return a_free - (MiJt @ tau[..., None])[..., 0], tau, cs

    def rate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``x_dot`` (B, 13) and the body accelerations (B, 6) at states ``x`` (B, 13)."""
        R = quaternion_matrix(x[:, :7])
        v_b = x[:, 7:]
        v_dot = self.accelerations(x, R)[0]
        p_dot = (R @ v_b[:, :3, None])[..., 0]
        omega_q = np.concatenate([v_b[:, 3:], np.zeros_like(v_b[:, :1])], axis=-1)
        quat_dot = 0.5 * quaternion_product(x[:, 3:7], omega_q)
        return np.concatenate([p_dot, quat_dot, v_dot], axis=-1), v_dot
