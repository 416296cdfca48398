"""The outcome of one direct-kinematics solve (:class:`DKResult`, see :mod:`cdpr_pin.dk`).

Also the rotation helpers of the result's ``offset_from_guess`` (:func:`rpy_matrix`,
:func:`rotation_angle`, :func:`rpy_rotation_angle`; re-exported by :mod:`cdpr_pin.dk.problem`).

The singular values of the final weighted Jacobian (an SVD, a few us) are computed on first
access of ``singular_values``, ``condition``, ``singular``, ``ok`` or ``status`` (the status
reports a near-singular system), not in the solver's loop; the residuals (``r_w + J_w dx`` of
the last Gauss-Newton step), the Jacobian and the per-sensor ``residuals`` views likewise, from
the solver's last ``[J_w | r_w]``. Every diagnostic is still there, with the same values.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dgesdd as _gesdd

__all__ = ["DKResult", "rotation_angle", "rpy_matrix", "rpy_rotation_angle", "singular_values"]

_UNSET = object()
sin, cos = math.sin, math.cos


def rpy_matrix(eps) -> np.ndarray:
    """``R = Rz(psi) Ry(theta) Rx(phi)`` (3, 3) of one RPY triple (Eq. 2.1, corrected)."""
    return np.array(_rpy_entries(*(float(e) for e in eps))).reshape(3, 3)


def _rpy_entries(phi: float, theta: float, psi: float) -> tuple:
    cf, sf, ct, st, cp, sp = cos(phi), sin(phi), cos(theta), sin(theta), cos(psi), sin(psi)
    return (
        cp * ct,
        cp * st * sf - sp * cf,
        cp * st * cf + sp * sf,
        sp * ct,
        sp * st * sf + cp * cf,
        sp * st * cf - cp * sf,
        -st,
        ct * sf,
        ct * cf,
    )


def rotation_angle(R_a, R_b) -> float:
    """Geodesic angle between two rotations (3, 3) [rad], accurate near 0 (atan2 form)."""
    M = R_a.T @ R_b
    s = 0.5 * math.sqrt(
        (M[2, 1] - M[1, 2]) ** 2 + (M[0, 2] - M[2, 0]) ** 2 + (M[1, 0] - M[0, 1]) ** 2
    )
    return math.atan2(s, 0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1.0))


def rpy_rotation_angle(eps_a, eps_b) -> float:
    """:func:`rotation_angle` of two RPY triples, in scalar arithmetic (a few us): with the rows
    a_k, b_k of R_a, R_b, ``trace(R_a^T R_b) = sum_k a_k . b_k`` and the axis part of
    ``R_a^T R_b`` is ``-sum_k a_k x b_k``."""
    eps_a = eps_a if type(eps_a) is list else list(map(float, eps_a))  # lists: Python floats
    eps_b = eps_b if type(eps_b) is list else list(map(float, eps_b))
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = _rpy_entries(*eps_a)
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = _rpy_entries(*eps_b)
    sx = a1 * b2 - a2 * b1 + a4 * b5 - a5 * b4 + a7 * b8 - a8 * b7
    sy = a2 * b0 - a0 * b2 + a5 * b3 - a3 * b5 + a8 * b6 - a6 * b8
    sz = a0 * b1 - a1 * b0 + a3 * b4 - a4 * b3 + a6 * b7 - a7 * b6
    trace = a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3 + a4 * b4 + a5 * b5 + a6 * b6 + a7 * b7 + a8 * b8
    return math.atan2(0.5 * math.sqrt(sx * sx + sy * sy + sz * sz), 0.5 * (trace - 1.0))


def singular_values(J: np.ndarray) -> tuple[np.ndarray, float]:
    """Singular values (descending) and 2-norm condition number (inf if rank deficient)."""
    sv = _gesdd(J, compute_uv=0)[1]
    return sv, (float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf)


class DKResult:
    """Outcome of one direct-kinematics solve (a plain record with slots, for speed).

    ``zeta`` is in the robot's parametrization, ``zeta_rpy`` in RPY (the solver's unknowns).
    ``sensors`` are the sensors used; ``residual`` (m,) is ``h(zeta) - y`` stacked over the
    residual blocks [m, rad] (``residuals``: per block; fixed roll/pitch has no block),
    ``weighted_residual`` the same divided by the standard deviations ``std``;
    ``cost = 1/2 ||weighted_residual||^2``. ``condition`` and ``singular_values`` are those of
    ``jacobian``, the weighted Jacobian of the unknowns ``unknowns`` at the solution;
    ``singular`` is set when ``condition`` exceeds ``near_singular`` (then ``status`` says so).
    """

    __slots__ = (
        "_J",
        "_M",
        "_blocks",
        "_condition",
        "_dx",
        "_inv_std",
        "_r",
        "_residuals",
        "_rw",
        "_status",
        "_sv",
        "converged",
        "iterations",
        "near_singular",
        "offset_from_guess",
        "sensors",
        "std",
        "unknowns",
        "zeta",
        "zeta_rpy",
    )

    def __init__(
        self,
        zeta,
        zeta_rpy,
        converged,
        iterations,
        arrays,
        status,
        sensors,
        unknowns,
        blocks,
        std,
        offset_from_guess=(0.0, 0.0),
        near_singular=1e4,
    ):
        """``arrays``: ``(M, dx, inv_std)``, the solver's last weighted ``[J_w | r_w]``, the
        final Gauss-Newton step (applied; None if not) and ``1 / std`` stacked."""
        self.zeta, self.zeta_rpy = zeta, zeta_rpy
        self.converged, self.iterations = converged, iterations
        self._status, self.sensors, self.unknowns = status, sensors, unknowns
        self._blocks, self._residuals, self.std = blocks, _UNSET, std
        self.offset_from_guess, self.near_singular = offset_from_guess, near_singular
        self._sv = self._condition = _UNSET
        self._M, self._dx, self._inv_std = arrays
        self._r = self._rw = self._J = _UNSET

    @property
    def weighted_residual(self) -> np.ndarray:
        """``h(zeta) - y`` divided by the standard deviations (m,)."""
        if self._rw is _UNSET:
            M, dx = self._M, self._dx
            self._rw = M[:, -1].copy() if dx is None else M.dot([*dx, 1.0])  # r_w + J_w dx
        return self._rw

    @property
    def residual(self) -> np.ndarray:
        """``h(zeta) - y`` (m,) [m, rad]."""
        if self._r is _UNSET:
            self._r = self.weighted_residual / self._inv_std
        return self._r

    @property
    def jacobian(self) -> np.ndarray:
        """Weighted Jacobian of the unknowns at the solution (m, k)."""
        if self._J is _UNSET:
            self._J = self._M[:, :-1].copy()
        return self._J

    def _svd(self) -> None:
        self._sv, self._condition = singular_values(self.jacobian)

    @property
    def singular_values(self) -> np.ndarray:
        """Singular values of ``jacobian``, descending."""
        if self._sv is _UNSET:
            self._svd()
        return self._sv

    @property
    def condition(self) -> float:
        """2-norm condition number of ``jacobian`` (inf when rank deficient)."""
        if self._condition is _UNSET:
            self._svd()
        return self._condition

    @property
    def singular(self) -> bool:
        """Near-singular system: ``condition`` above ``near_singular`` (or not finite)."""
        return not self.condition <= self.near_singular

    @property
    def status(self) -> str:
        """What happened ("converged", or why not), plus a note when near-singular."""
        if self.singular:
            return f"{self._status}; near-singular system (condition number {self.condition:.3g})"
        return self._status

    @property
    def residuals(self) -> dict:
        """Per-sensor views of ``residual``."""
        if self._residuals is _UNSET:
            self._residuals = {b.name: self.residual[b.rows] for b in self._blocks}
        return self._residuals

    @property
    def cost(self) -> float:
        """``1/2 ||weighted_residual||^2``."""
        rw = self.weighted_residual
        return 0.5 * float(rw.dot(rw))

    @property
    def ok(self) -> bool:
        """Converged near the guess and not near-singular."""
        return self.converged and not self.singular

    @property
    def estimate_std(self) -> np.ndarray:
        """First-order standard deviations of the unknowns [m, rad] given the sensors' ``std``:
        ``sqrt(diag((J_w^T J_w)^-1))``; inf when the system is singular."""
        if not self.condition < 1e12:
            return np.full(len(self.unknowns), np.inf)
        return np.sqrt(np.diag(np.linalg.inv(self.jacobian.T @ self.jacobian)))

    @property
    def residual_norm(self) -> float:
        """2-norm of the weighted residual (dimensionless, in standard deviations)."""
        return float(np.sqrt(2.0 * self.cost))

    _REPR = (
        "zeta",
        "zeta_rpy",
        "converged",
        "iterations",
        "residual",
        "weighted_residual",
        "cost",
        "condition",
        "singular_values",
        "singular",
        "status",
        "sensors",
        "unknowns",
        "offset_from_guess",
    )

    def __repr__(self) -> str:
        body = ", ".join(f"{k}={getattr(self, k)!r}" for k in self._REPR)
        return f"DKResult({body})"
