"""Locked-winch dynamics: the platform as a rigid body with n holonomic cable constraints.

State: Pinocchio free-flyer configuration ``q`` (7,) and body twist ``v_b`` (6,) (linear and
angular velocity in platform axes, Pinocchio's generalized velocity). With locked winches the
lengths are constant, ``l_i(q) = L_i``, and the equations of motion are the KKT system

.. math::

    M \\dot v_b + h(q, v_b) = f - J^T \\tau, \\qquad J \\dot v_b = -\\gamma,

with ``M`` (``crba``) and ``h`` (``nonLinearEffects``) from Pinocchio (via
:class:`~cdpr_pin.model.platform.Platform`), ``J`` (n, 6) the length Jacobian w.r.t. the body twist
and ``gamma = J_dot v_b`` the drift. The cable force on the platform is ``-tau_i t_i``
(docs/conventions.md, signs of forces and tensions), whose generalized force is ``-J^T tau``:
the multipliers are the tensions.

Body-frame Jacobian: ``l_dot = t . a_dot`` (Eq. 2.46) and ``a_dot = R (v + omega x a'_P)``
give ``J_i = [t_P, a'_P x t_P]`` with ``t_P = R^T t`` (computed by the shared scalar kernel
:meth:`~cdpr_pin.kinematics.fast.FastKinematics.locked_cables`). Drift (Eq. 2.78 with Eq. 2.60):
``l_ddot = t . a_ddot + sin(psi) varrho_u sigma_dot^2 + |rho| psi_dot^2`` with the
classical anchor acceleration ``a_ddot = R (v_dot + alpha x a'_P + omega x v + omega x
(omega x a'_P))``, so that ``gamma_i = t_P . (omega x a_dot_P) + sin(psi) varrho_u
sigma_dot^2 + |rho| psi_dot^2``, ``a_dot_P = v + omega x a'_P`` (the terms of Eq. 2.78
without ``v_dot``; the thesis writes them as ``v^T xi'_l v``, Eq. 2.81, which needs the
erratum on ``A_t``, docs/errata.md).

Pinocchio: ``M`` and ``h`` come from :class:`~cdpr_pin.model.platform.Platform`; only the
stateless Lie-group helpers ``pinocchio.XYZQUATToSE3`` / ``pinocchio.integrate`` are called
here.

The mass matrix of one rigid body in body-twist coordinates does not depend on ``q``; it is
taken from Pinocchio once (and tested to be constant).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import lapack

from cdpr_pin.exceptions import ConfigurationError, SingularPoseError
from cdpr_pin.kinematics import cables
from cdpr_pin.kinematics.spatial import cross

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


def quaternion_matrix(q: NDArray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) from free-flyer configurations (..., 7) (xyzw; complex-step
    safe)."""
    x, y, z, w = (q[..., k] for k in range(3, 7))
    s = 2.0 / (x * x + y * y + z * z + w * w)
    R = np.empty((*np.shape(x), 3, 3), dtype=np.result_type(s, float))
    R[..., 0, 0] = 1 - s * (y * y + z * z)
    R[..., 0, 1] = s * (x * y - z * w)
    R[..., 0, 2] = s * (x * z + y * w)
    R[..., 1, 0] = s * (x * y + z * w)
    R[..., 1, 1] = 1 - s * (x * x + z * z)
    R[..., 1, 2] = s * (y * z - x * w)
    R[..., 2, 0] = s * (x * z - y * w)
    R[..., 2, 1] = s * (y * z + x * w)
    R[..., 2, 2] = 1 - s * (x * x + y * y)
    return R


class CableState(NamedTuple):
    """Cable quantities at one state: lengths (n,), body Jacobian (n, 6), drift (n,)."""

    lengths: np.ndarray
    J: np.ndarray
    drift: np.ndarray | None


class LockedCableDynamics:
    """KKT dynamics of the platform with locked cable lengths ``L`` (n,) [m].

    Parameters
    ----------
    robot : the :class:`~cdpr_pin.model.robot.Robot`.
    locked_lengths : (n,) cable lengths held by the locked winches [m].
    damping : viscous damping on the body twist, scalar or (6,) [N s/m, N m s/rad]
        (generalized force ``-damping * v_b``); 0 conserves energy.
    """

    def __init__(self, robot: Robot, locked_lengths: ArrayLike, damping: float = 0.0) -> None:
        robot.require_under_actuated("locked-winch dynamics (n >= 6 locked cables hold it)")
        self.robot = robot
        self.platform = robot.platform
        L = np.asarray(locked_lengths, dtype=float)
        if L.shape != (robot.n_cables,) or not np.all(np.isfinite(L)) or np.any(L <= 0):
            raise ConfigurationError(
                f"locked_lengths: need {robot.n_cables} positive lengths, got {locked_lengths}"  # type: ignore[str-bytes-safe]
            )
        self.locked_lengths = L
        damping = np.broadcast_to(np.asarray(damping, dtype=float), (6,)).copy()
        if np.any(damping < 0) or not np.all(np.isfinite(damping)):
            raise ConfigurationError(f"damping must be finite and >= 0, got {damping}")
        self.damping = damping
        self._damped = bool(np.any(damping > 0))
        q0 = robot.configuration(robot.home_pose)
        self.M = self.platform.mass_matrix(q0)
        self.M_inv = np.linalg.inv(self.M)
        self._kernel = robot.fast_kinematics

    # -- cable constraints -------------------------------------------------------------
    def cables(self, q: NDArray[np.float64], v_b: NDArray[np.float64] | None = None) -> CableState:
        """Lengths, body-twist Jacobian and (if ``v_b`` is given) drift ``J_dot v_b``, from
        the scalar kernel :meth:`~cdpr_pin.kinematics.fast.FastKinematics.locked_cables`."""
        return self._cable_state(pin.XYZQUATToSE3(q).rotation.tolist(), q, v_b)

    def _cable_state(
        self, R: list, q: NDArray[np.float64], v_b: NDArray[np.float64] | None
    ) -> CableState:
        p = [float(q[0]), float(q[1]), float(q[2])]
        vb = None if v_b is None else np.asarray(v_b, dtype=float).tolist()
        L, J, drift = self._kernel.locked_cables(R, p, vb)
        n = len(L)
        return CableState(
            np.array(L), np.array(J).reshape(n, 6), None if drift is None else np.array(drift)
        )

    # -- KKT solve ---------------------------------------------------------------------
    def accelerations(
        self,
        q: NDArray[np.float64],
        v_b: NDArray[np.float64],
        baumgarte: tuple[float, float] | None = None,
        R: list[Any] | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], CableState]:
        """Body acceleration ``v_b_dot`` (6,), tensions ``tau`` (n,) [N] and the cable state.

        ``baumgarte = (alpha, beta)`` [1/s] adds ``2 alpha l_dot + beta^2 (l - L)`` to the
        constraint acceleration (None by default: the integrator projects instead). ``R``:
        the rotation of ``q`` as a nested list, if known.
        """
        cs = self.cables(q, v_b) if R is None else self._cable_state(R, q, v_b)
        f = -self.platform.nonlinear_effects(q, v_b)
        if self._damped:
            f -= self.damping * v_b
        MiJt = self.M_inv @ cs.J.T  # (6, n)
        A = cs.J @ MiJt
        gamma = cs.drift
        if baumgarte is not None:
            alpha, beta = baumgarte
            error = cs.lengths - self.locked_lengths
            gamma = gamma + 2.0 * alpha * (cs.J @ v_b) + beta**2 * error  # type: ignore[operator,unused-ignore]
        a_free = self.M_inv @ f
        _, tau, info = lapack.dposv(A, cs.J @ a_free + gamma)
        if info != 0:
            raise SingularPoseError(
                f"cable constraint Jacobian is rank deficient (LAPACK dposv info {info})"
            )
        return a_free - MiJt @ tau, tau, cs

    def project(
        self,
        q: NDArray[np.float64],
        v_b: NDArray[np.float64],
        tol: float = 1e-12,
        max_iter: int = 5,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
        """Mass-weighted projection of (q, v_b) onto ``l(q) = L`` and ``J v_b = 0``.

        Gauss-Newton steps ``dq = -M^-1 J^T (J M^-1 J^T)^-1 (l - L)`` on SE(3)
        (``pinocchio.integrate``); returns (q, v_b, residual [m]).
        """
        model = self.platform.model
        for _ in range(max_iter):
            cs = self.cables(q)
            res = cs.lengths - self.locked_lengths
            MiJt = self.M_inv @ cs.J.T
            if np.abs(res).max() <= tol:
                break
            q = pin.integrate(model, q, -MiJt @ np.linalg.solve(cs.J @ MiJt, res))
        else:
            cs = self.cables(q)
            MiJt = self.M_inv @ cs.J.T
            res = cs.lengths - self.locked_lengths
        v_b = v_b - MiJt @ np.linalg.solve(cs.J @ MiJt, cs.J @ v_b)
        return q, v_b, float(np.abs(res).max())

    # -- many states at once (the samples of a trajectory) ---------------------------
    def cables_batch(
        self, Q: NDArray[np.float64], V: NDArray[np.float64] | None = None
    ) -> CableState:
        """:meth:`cables` of N states ``Q`` (N, 7), ``V`` (N, 6), from the numpy reference
        (:func:`~cdpr_pin.kinematics.cables.geometry`, ``first_derivatives``,
        ``length_accelerations``): lengths (N, n), J (N, n, 6), drift (N, n)."""
        R = quaternion_matrix(Q)
        a_P = self.robot.p_PA
        a_rel = np.einsum("Nij,nj->Nni", R, a_P)
        pul = self.robot.pulleys
        p_WA = Q[:, None, :3] + a_rel
        g = cables.geometry(p_WA, pul.p_WD, pul.R_WD, pul.radius, check=False, angles=False)
        t_P = np.einsum("Nji,Nnj->Nni", R, g.t)  # R^T t
        J = np.concatenate([t_P, cross(a_P, t_P)], axis=-1)
        if V is None:
            return CableState(g.lengths, J, None)
        omega = V[:, None, 3:]
        a_dot_P = V[:, None, :3] + cross(omega, a_P)
        a_dot = np.einsum("Nij,Nnj->Nni", R, a_dot_P)
        a_ddot = np.einsum("Nij,Nnj->Nni", R, cross(omega, a_dot_P))  # v_dot-free part
        sigma_d, psi_d, _ = cables.first_derivatives(g, a_dot)
        return CableState(g.lengths, J, cables.length_accelerations(g, (sigma_d, psi_d), a_ddot))

    def accelerations_batch(
        self, Q: NDArray[np.float64], V: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], CableState]:
        """:meth:`accelerations` of N states: body accelerations (N, 6), tensions (N, n) and
        the cable state (Pinocchio's bias forces state by state)."""
        cs = self.cables_batch(Q, V)
        f = -np.array([self.platform.nonlinear_effects(q, v) for q, v in zip(Q, V)])
        if self._damped:
            f -= self.damping * V
        MiJt = self.M_inv @ np.swapaxes(cs.J, 1, 2)  # (N, 6, n)
        a_free = f @ self.M_inv.T
        rhs = np.einsum("Nni,Ni->Nn", cs.J, a_free) + cs.drift
        tau = np.linalg.solve(cs.J @ MiJt, rhs[..., None])[..., 0]
        return a_free - np.einsum("Nin,Nn->Ni", MiJt, tau), tau, cs

    def project_batch(
        self, Q: NDArray[np.float64], V: NDArray[np.float64], tol: float = 1e-12, max_iter: int = 4
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`project` of N states (Gauss-Newton steps for all at once); returns
        (Q, V, residual (N,) [m])."""
        model = self.platform.model
        Q, V = np.array(Q, dtype=float), np.array(V, dtype=float)
        for _ in range(max_iter):
            cs = self.cables_batch(Q)
            res = cs.lengths - self.locked_lengths
            todo = np.flatnonzero(np.abs(res).max(axis=1) > tol)
            if todo.size == 0:
                break
            MiJt = self.M_inv @ np.swapaxes(cs.J[todo], 1, 2)
            dq = -np.einsum(
                "Nin,Nn->Ni", MiJt, np.linalg.solve(cs.J[todo] @ MiJt, res[todo][..., None])[..., 0]
            )
            for k, d in zip(todo, dq):
                Q[k] = pin.integrate(model, Q[k], d)
        cs = self.cables_batch(Q)
        res = np.abs(cs.lengths - self.locked_lengths).max(axis=1)
        MiJt = self.M_inv @ np.swapaxes(cs.J, 1, 2)
        lv = np.einsum("Nni,Ni->Nn", cs.J, V)
        V = V - np.einsum("Nin,Nn->Ni", MiJt, np.linalg.solve(cs.J @ MiJt, lv[..., None])[..., 0])
        return Q, V, res

    def state_derivative(self, y: NDArray[np.float64]) -> np.ndarray:
        """d/dt of ``y = [p (3), quaternion xyzw (4), v_b (6)]`` (13,) (quaternion normalized
        first): ``p_dot = R v``, ``quat_dot = q (0, omega) / 2``, ``v_b_dot`` of
        :meth:`accelerations` (the right-hand side for SciPy's integrators)."""
        q = y[:7].copy()
        q[3:] /= math.sqrt(q[3:] @ q[3:])
        v = y[7:]
        R = pin.XYZQUATToSE3(q).rotation.tolist()
        a = self.accelerations(q, v, R=R)[0]
        x, yq, z, w = q[3:].tolist()
        vx, vy, vz, wx, wy, wz = v.tolist()
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
        return np.array([
            r00 * vx + r01 * vy + r02 * vz, r10 * vx + r11 * vy + r12 * vz,
            r20 * vx + r21 * vy + r22 * vz,
            0.5 * (w * wx + yq * wz - z * wy), 0.5 * (w * wy + z * wx - x * wz),
            0.5 * (w * wz + x * wy - yq * wx), -0.5 * (x * wx + yq * wy + z * wz),
            *a.tolist(),
        ])  # fmt: skip

    # -- energy ------------------------------------------------------------------------
    def energy(self, q: NDArray[np.float64], v_b: NDArray[np.float64]) -> np.ndarray:
        """Kinetic + gravitational energy [J] of states (..., 7), (..., 6) (vectorized)."""
        q, v_b = np.asarray(q), np.asarray(v_b)
        kinetic = 0.5 * np.einsum("...i,ij,...j->...", v_b, self.M, v_b)
        R = quaternion_matrix(q)
        p_WG = q[..., :3] + np.einsum("...ij,j->...i", R, self.platform.p_PG)
        potential = -self.platform.mass * (p_WG @ self.platform.gravity)
        return kinetic + potential
