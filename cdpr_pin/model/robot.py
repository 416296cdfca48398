"""The cable robot: platform (Pinocchio) + pulleys + orientation parametrization.

Pose ``zeta = [p; eps]`` (6,), ``p`` [m] of P in world, ``eps`` [rad] in the robot's
orientation parametrization. Twist ``v = [p_dot; omega]`` (omega in world axes) with
``v = D(eps) zeta_dot`` (Eq. 2.27).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.kinematics import cables, closed_forms, orientation
from cdpr_pin.model import coordinates
from cdpr_pin.model.description import PulleySpec
from cdpr_pin.model.platform import Platform

_EYE6 = np.eye(6)


def _rotation_and_D(orientation, eps) -> tuple[np.ndarray, np.ndarray]:
    """R(eps) (3, 3) and D(eps) = blockdiag(I, H(eps)) (6, 6) (Eq. 2.27) of one pose, from one
    evaluation of the sines and cosines."""
    R, H = orientation.matrix_and_H(eps)
    D = _EYE6.copy()
    D[3:, 3:] = H
    return R, D


def as_pose(zeta, name: str = "zeta") -> np.ndarray:
    """Validate a pose (6,) or a batch of poses (..., 6): shape and finite values."""
    arr = np.asarray(zeta, dtype=float)
    if arr.shape[-1:] != (6,):
        raise ConfigurationError(f"{name}: expected shape (..., 6), got {arr.shape}")
    total = float(arr.sum())  # NaN or inf anywhere makes the sum non-finite
    if total - total != 0.0:
        raise ConfigurationError(f"{name}: contains NaN or inf: {arr}")
    return arr


@dataclass(frozen=True)
class InverseKinematics:
    """Cable variables at a pose (each (n,) or (N, n) in batch mode) and the full geometry."""

    lengths: np.ndarray  # [m]
    swivel: np.ndarray  # [rad]
    tangency: np.ndarray  # [rad]
    p_WA: np.ndarray  # anchors in world [m]
    geometry: cables.CableGeometry


@dataclass(frozen=True)
class Jacobians:
    """Proper Jacobians ``J = Xi D`` (Eqs. 2.51-2.53): ``l_dot = lengths @ zeta_dot``.

    ``xi_*`` are the kinematic Jacobians w.r.t. the twist v (Eqs. 2.48-2.50); D (6, 6).
    """

    lengths: np.ndarray  # (n, 6)
    swivel: np.ndarray
    tangency: np.ndarray
    xi_lengths: np.ndarray  # (n, 6)
    xi_swivel: np.ndarray
    xi_tangency: np.ndarray
    D: np.ndarray


@dataclass(frozen=True)
class SecondDerivatives:
    """Second time derivatives (Eqs. 2.61, 2.69, 2.78) and the first ones, each (n,)."""

    lengths: np.ndarray
    swivel: np.ndarray
    tangency: np.ndarray
    lengths_dot: np.ndarray
    swivel_dot: np.ndarray
    tangency_dot: np.ndarray


class Robot:
    """An under-actuated cable-driven parallel robot (n < 6 cables)."""

    def __init__(
        self,
        platform: Platform,
        pulleys: PulleySpec,
        orientation_name: str = "rpy",
        controlled=None,
        name: str = "robot",
        home_pose=None,
        tension_limits=None,
        urdf_path=None,
    ):
        self.urdf_path = urdf_path  # platform URDF (viewer visuals); None when unknown
        self.platform = platform
        self.pulleys = pulleys
        self.name = name
        self.orientation = orientation.get(orientation_name)
        self.controlled = coordinates.resolve_controlled(
            controlled, pulleys.n_cables, self.orientation.name
        )
        self.free = tuple(i for i in range(6) if i not in self.controlled)
        self.home_pose = as_pose(home_pose if home_pose is not None else [0, 0, -1.0, 0, 0, 0])
        self.tension_limits = tuple(tension_limits) if tension_limits else (0.0, np.inf)

    # -- basic properties ---------------------------------------------------------------
    @property
    def n_cables(self) -> int:
        return self.pulleys.n_cables

    @property
    def n_free(self) -> int:
        return 6 - self.n_cables

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return coordinates.coordinate_names(self.orientation.name)

    @property
    def p_PA(self) -> np.ndarray:
        """Anchor points in the platform frame (n, 3) [m] (from Pinocchio)."""
        return self.platform.p_PA

    def configuration(self, zeta) -> np.ndarray:
        """Pinocchio free-flyer configuration q (7,) of the pose zeta."""
        zeta = as_pose(zeta)
        return Platform.configuration(zeta[:3], self.orientation.matrix(zeta[3:]))

    def pose_from_configuration(self, q) -> np.ndarray:
        """Pose zeta (6,) of a free-flyer configuration q (7,)."""
        import pinocchio as pin

        q = np.asarray(q, dtype=float)
        R = pin.Quaternion(q[6], q[3], q[4], q[5]).normalized().toRotationMatrix()
        return np.concatenate([q[:3], self.orientation.from_matrix(R)])

    def D(self, zeta) -> np.ndarray:
        """D(eps) = blockdiag(I, H(eps)) (6, 6), ``v = D zeta_dot`` (Eq. 2.27)."""
        D = _EYE6.copy()
        D[3:, 3:] = self.orientation.H(np.asarray(zeta)[3:])
        return D

    def _geometry(self, p_WA, check=True) -> cables.CableGeometry:
        pul = self.pulleys
        return cables.geometry(p_WA, pul.p_WD, pul.R_WD, pul.radius, check=check)

    # -- single pose: Pinocchio -----------------------------------------------------------
    def inverse_kinematics(self, zeta) -> InverseKinematics:
        """Lengths (Eq. 2.23), swivel (Eq. 2.10) and tangency (Eq. 2.18) angles at zeta."""
        self.platform.update(self.configuration(zeta))
        p_WA = self.platform.anchor_positions()
        g = self._geometry(p_WA)
        return InverseKinematics(g.lengths, g.swivel, g.tangency, p_WA, g)

    def kinematics(self, zeta) -> tuple[InverseKinematics, Jacobians]:
        """Inverse kinematics and Jacobians with one Pinocchio update."""
        zeta = as_pose(zeta)
        R, D = _rotation_and_D(self.orientation, zeta[3:])
        platform, pul = self.platform, self.pulleys
        platform.update(Platform.configuration(zeta[:3], R))
        p_WA = platform.anchor_positions()
        g, rates = cables.pose_geometry(p_WA, pul.p_WD, pul.R_WD, pul.radius)
        # Xi rows (n, 3, 6): sigma, psi, l, composed with the anchor Jacobians (n, 3, 6) w.r.t. v
        xi = rates @ platform.anchor_jacobians(R)
        J = xi @ D
        jac = Jacobians(J[:, 2], J[:, 0], J[:, 1], xi[:, 2], xi[:, 0], xi[:, 1], D)
        return InverseKinematics(g.lengths, g.swivel, g.tangency, p_WA, g), jac

    def jacobians(self, zeta) -> Jacobians:
        """Proper and kinematic Jacobians (Eqs. 2.48-2.53) at zeta."""
        return self.kinematics(zeta)[1]

    def second_derivatives(self, zeta, zeta_dot, zeta_ddot) -> SecondDerivatives:
        """sigma_ddot, psi_ddot, l_ddot from (zeta, zeta_dot, zeta_ddot) (Eqs. 2.61-2.82).

        The anchor velocity and classical acceleration come from Pinocchio (Eqs. 2.29,
        2.60) with ``v = D zeta_dot`` and ``v_dot = D zeta_ddot + D_dot zeta_dot`` (Eq. 2.56).
        """
        zeta, zd, zdd = (
            as_pose(x, n)
            for x, n in ((zeta, "zeta"), (zeta_dot, "zeta_dot"), (zeta_ddot, "zeta_ddot"))
        )
        v, v_dot = self.twist(zeta, zd, zdd)
        R = self.orientation.matrix(zeta[3:])
        q = Platform.configuration(zeta[:3], R)
        self.platform.update(
            q, Platform.body_velocity(R, v), Platform.body_acceleration(R, v, v_dot)
        )
        g = self._geometry(self.platform.anchor_positions())
        a_dot = self.platform.anchor_velocities()
        a_ddot = self.platform.anchor_accelerations()
        first, second = cables.second_derivatives(g, self.pulleys.radius, a_dot, a_ddot)
        return SecondDerivatives(second[2], second[0], second[1], first[2], first[0], first[1])

    def twist(self, zeta, zeta_dot, zeta_ddot=None):
        """Twist v (6,) and its derivative v_dot (Eqs. 2.27, 2.56) from pose derivatives."""
        eps, eps_d = np.asarray(zeta)[3:], np.asarray(zeta_dot)[3:]
        H = self.orientation.H(eps)
        v = np.concatenate([zeta_dot[:3], H @ eps_d])
        if zeta_ddot is None:
            return v
        H_dot = self.orientation.H_dot(eps, eps_d)
        v_dot = np.concatenate([zeta_ddot[:3], H @ zeta_ddot[3:] + H_dot @ eps_d])
        return v, v_dot

    def free_controlled(self, zeta) -> coordinates.FreeControlledSplit:
        """Permutation, J_c, J_f, nullspace and free-twist basis (Eqs. 2.83-2.99)."""
        jac = self.jacobians(zeta)
        return coordinates.split(jac.lengths, jac.D, self.controlled)

    # -- batches: closed forms, no per-pose Pinocchio call --------------------------------
    def anchors_batch(self, zetas) -> tuple[np.ndarray, np.ndarray]:
        """Rotations (N, 3, 3) and anchors ``p_WA`` (N, n, 3) of many poses."""
        zetas = as_pose(zetas, "zetas").reshape(-1, 6)
        R = self.orientation.matrix(zetas[:, 3:])
        a_rel = np.einsum("Nij,nj->Nni", R, self.p_PA)
        return R, zetas[:, None, :3] + a_rel

    def inverse_kinematics_batch(self, zetas, check: bool = True) -> InverseKinematics:
        """Inverse kinematics of N poses (N, 6): arrays (N, n)."""
        _, p_WA = self.anchors_batch(zetas)
        g = self._geometry(p_WA, check=check)
        return InverseKinematics(g.lengths, g.swivel, g.tangency, p_WA, g)

    def kinematics_batch(self, zetas, check: bool = True):
        """Inverse kinematics and Jacobians (N, n, 6) of N poses (closed forms, Eq. 2.34...)."""
        zetas = as_pose(zetas, "zetas").reshape(-1, 6)
        _, p_WA = self.anchors_batch(zetas)
        g = self._geometry(p_WA, check=check)
        xs, xp, xl, _ = closed_forms.xi_vectors(g, p_WA - zetas[:, None, :3])
        D = np.zeros((len(zetas), 6, 6))
        D[:, :3, :3] = np.eye(3)
        D[:, 3:, 3:] = self.orientation.H(zetas[:, 3:])
        jac = Jacobians(xl @ D, xs @ D, xp @ D, xl, xs, xp, D)
        return InverseKinematics(g.lengths, g.swivel, g.tangency, p_WA, g), jac

    def __repr__(self) -> str:
        controlled = [self.coordinate_names[i] for i in self.controlled]
        return (
            f"Robot({self.name!r}, n_cables={self.n_cables}, "
            f"orientation={self.orientation.name!r}, controlled={controlled})"
        )
