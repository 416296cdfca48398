"""Outcomes of direct-kinematics solves: :class:`DKResult` (one pose) and
:class:`DKSeriesResult` (one row per sample), frozen dataclasses.

Package result convention: ``ok`` (usable: converged and no check failed) + ``status`` (the
reason, "converged" when ok), ``converged``, ``iterations``, the residuals (stacked and per
sensor) and ``std`` (first-order standard deviations of the estimated coordinates, scaled by
the misfit when the consistency check rejects the data). Every other diagnostic (cost,
chi-square, standardized residuals, condition number, offset from the guess) is computed from
the fields.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from cdpr_pin.exceptions import ConvergenceError, SingularPoseError
from cdpr_pin.kinematics.spatial import rpy_rotation_angle
from cdpr_pin.model.coordinates import condition_number

__all__ = ["DKError", "DKResult", "DKSeriesResult", "raise_if_failed"]


class DKError(ConvergenceError, SingularPoseError):
    """A direct-kinematics result that is not ok (``diagnostics``: the :class:`DKResult`).

    A :class:`ConvergenceError`; also a :class:`SingularPoseError` so that code catching
    near-singular systems that way keeps working."""


@dataclass(frozen=True, eq=False)
class DKResult:
    """Outcome of one direct-kinematics solve.

    Attributes
    ----------
    zeta : (6,) pose in the robot's parametrization [m, rad]; zeta_rpy : (6,) the same in RPY.
    ok : converged and every check passed; status : "converged" or the reasons why not.
    converged : the iteration reached a solution (a zero of the gradient; for square systems a
        zero residual) near the guess and inside the bounds.
    singular, ambiguous, consistent : the checks (see :mod:`cdpr_pin.dk.checks`).
    iterations : Gauss-Newton iterations.
    sensors : sensors used; unknowns : names of the estimated RPY coordinates (k); channels :
        names of the residual rows (m), e.g. ``l_1``, ``sigma_2``, ``roll``.
    weighted_residual : (m,) ``(h(zeta) - y) / sd``; sensor_std : (m,) the sd's [m, rad].
    jacobian : (m, k) weighted Jacobian of the unknowns at the solution.
    singular_values : (k,) of ``jacobian``, descending.
    std : (k,) first-order standard deviations of the unknowns [m, rad]
        (``sqrt(diag((J^T J)^-1))``, times ``sqrt(chi2 / dof)`` when the data are rejected as
        inconsistent; inf when singular).
    guess_rpy : (6,) the guess, in RPY.
    root_distance : predicted distance to another solution along the weakest direction, in
        standard deviations of the estimate (inf if none predicted within the trust region).
    """

    zeta: np.ndarray
    zeta_rpy: np.ndarray
    ok: bool
    status: str
    converged: bool
    iterations: int
    sensors: tuple[str, ...]
    unknowns: tuple[str, ...]
    channels: tuple[str, ...]
    weighted_residual: np.ndarray
    sensor_std: np.ndarray
    jacobian: np.ndarray
    singular_values: np.ndarray
    std: np.ndarray
    guess_rpy: np.ndarray
    singular: bool = False
    ambiguous: bool = False
    consistent: bool = True
    root_distance: float = math.inf

    @classmethod
    def build(cls, **fields: Any) -> DKResult:
        """The result with every field given (the frozen ``__init__`` without its per-field
        ``object.__setattr__`` calls: the single-solve hot path)."""
        if len(fields) != len(_FIELDS):
            return cls(**fields)
        new = object.__new__(cls)
        new.__dict__.update(fields)
        return new

    @property
    def residual(self) -> np.ndarray:
        """``h(zeta) - y`` (m,) [m, rad]."""
        return self.weighted_residual * self.sensor_std

    @cached_property
    def residuals(self) -> dict:
        """Per-sensor views of ``residual`` (fixed angles have no block)."""
        out, r = {}, self.residual
        for k, ch in enumerate(self.channels):
            out.setdefault(_sensor_of(ch), []).append(r[k])
        return {name: np.array(v) for name, v in out.items()}

    @property
    def cost(self) -> float:
        """``1/2 ||weighted_residual||^2``."""
        return 0.5 * float(self.weighted_residual.dot(self.weighted_residual))

    @property
    def residual_norm(self) -> float:
        """2-norm of the weighted residual (dimensionless, in standard deviations)."""
        return math.sqrt(2.0 * self.cost)

    @property
    def dof(self) -> int:
        """Degrees of freedom of the fit: measurements minus unknowns."""
        return len(self.channels) - len(self.unknowns)

    @property
    def chi2(self) -> float:
        """Normalized cost ``||weighted_residual||^2`` (chi-square with ``dof`` degrees of
        freedom when the model and the sd's are right)."""
        return 2.0 * self.cost

    @cached_property
    def standardized_residuals(self) -> np.ndarray:
        """Per channel ``r_w,i / sqrt(1 - h_ii)`` (``h`` the hat matrix ``J (J^T J)^-1 J^T``):
        unit variance under the model; 0 where a channel fixes its own unknown (h = 1)."""
        from cdpr_pin.dk.checks import standardized

        return standardized(self.jacobian, self.weighted_residual)

    @property
    def condition(self) -> float:
        """2-norm condition number of ``jacobian`` (inf when numerically rank deficient;
        :func:`cdpr_pin.model.coordinates.condition_number`)."""
        return float(condition_number(self.jacobian))

    @property
    def estimate_std(self) -> np.ndarray:
        """Alias of ``std``."""
        return self.std

    @property
    def offset_from_guess(self) -> tuple[float, float]:
        """Distance (position [m], rotation angle [rad]) of the solution from the guess."""
        g, z = self.guess_rpy.tolist(), self.zeta_rpy.tolist()
        return math.dist(g[:3], z[:3]), rpy_rotation_angle(g[3:], z[3:])

    def __repr__(self) -> str:
        keys = ("zeta", "ok", "status", "iterations", "residual_norm", "condition", "std")
        return "DKResult(" + ", ".join(f"{k}={getattr(self, k)!r}" for k in keys) + ")"


_FIELDS = tuple(DKResult.__dataclass_fields__)


def _sensor_of(channel: str) -> str:
    if channel.startswith("l_"):
        return "lengths"
    if channel.startswith("sigma_"):
        return "swivel"
    return "attitude" if channel.startswith("imu_") else "roll_pitch"


def raise_if_failed(result: DKResult | DKSeriesResult, where: str = "direct kinematics") -> None:
    """:class:`DKError` (a ConvergenceError, with the result as diagnostics) unless ok."""
    if not result.ok:
        raise DKError(f"{where}: {result.status}", diagnostics=result)


class SeriesResiduals:
    """Residual views shared by the per-sample series and the smoother results (fields
    ``weighted_residual`` (N, m), ``sensor_std`` (m,), ``ok`` (N,))."""

    weighted_residual: np.ndarray
    sensor_std: np.ndarray
    ok: np.ndarray

    @property
    def residual(self) -> np.ndarray:
        """(N, m) unweighted residuals [m, rad]."""
        return self.weighted_residual * self.sensor_std

    @property
    def residual_norm(self) -> np.ndarray:
        """(N,) 2-norm of the weighted residual."""
        return np.sqrt(np.einsum("nm,nm->n", self.weighted_residual, self.weighted_residual))

    @property
    def n_failed(self) -> int:
        return int(np.count_nonzero(~self.ok))


@dataclass(frozen=True, eq=False)
class DKSeriesResult(SeriesResiduals):
    """Per-sample DK results, one row per sample (N); fields as :class:`DKResult`.

    ``failures`` maps the index of every sample that is not ok to its reason; ``restarts`` are
    the samples where the solver restarted from a fresh guess (segment starts, retries).
    """

    zeta: np.ndarray  # (N, 6) robot parametrization
    zeta_rpy: np.ndarray  # (N, 6)
    ok: np.ndarray  # (N,) bool
    converged: np.ndarray  # (N,) bool
    iterations: np.ndarray  # (N,) int
    weighted_residual: np.ndarray  # (N, m)
    sensor_std: np.ndarray  # (m,)
    std: np.ndarray  # (N, k)
    condition: np.ndarray  # (N,) (NaN where not computed: batch samples not flagged)
    singular: np.ndarray  # (N,) bool
    ambiguous: np.ndarray  # (N,) bool
    consistent: np.ndarray  # (N,) bool
    failures: Mapping  # {sample index: reason} (formatted on access)
    sensors: tuple[str, ...]
    unknowns: tuple[str, ...]
    channels: tuple[str, ...]
    t: np.ndarray | None = None  # (N,) [s] for logs
    restarts: tuple[int, ...] = ()

    @property
    def status(self) -> list[str]:
        """Per sample "converged" or the reason it is not ok."""
        return [self.failures.get(k, "converged") for k in range(len(self.ok))]

    def raise_if_failed(self, where: str = "direct kinematics") -> None:
        """:class:`DKError` naming the first failed sample and its reason, unless all ok."""
        if self.n_failed:
            k = min(self.failures)
            raise DKError(
                f"{where}: {self.n_failed} samples not ok; sample {k}: {self.failures[k]}",
                diagnostics=self,
            )
