"""The outcome of one direct-kinematics solve (:class:`DKResult`, see :mod:`cdpr_pin.dk`).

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

__all__ = ["DKResult", "singular_values"]

_UNSET = object()
sin, cos = math.sin, math.cos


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
