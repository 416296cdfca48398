"""The result of a geometrico-static problem and its classification.

An :class:`Equilibrium` holds the pose, the tensions and everything needed to judge it:
Newton convergence, the residual of the six equilibrium equations, slack or overloaded
cables against tension limits ``[tau_min, tau_max]``, and stability (the reduced stiffness
of :mod:`cdpr_pin.statics.stability` positive definite).

Default tension limits: the robot's own (``tension_limits`` in its YAML) if set, otherwise
``DEFAULT_TENSION_LIMITS = (1 N, inf)``: a cable at less than 1 N is treated as slack, since
a real cable that carries (almost) nothing is not taut enough to be modelled as straight.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from cdpr_pin.exceptions import ConfigurationError, ConvergenceError, SlackCableError
from cdpr_pin.statics import newton, stability, wrench

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


DEFAULT_TENSION_LIMITS = (1.0, np.inf)  # [N]
PACKAGE_DEFAULT_LIMITS = (0.0, np.inf)  # what Robot uses when the YAML sets none


def resolve_tension_limits(
    robot: Robot, tension_limits: Sequence[float] | None = None
) -> tuple[float, float]:
    """``(tau_min, tau_max)`` [N]: explicit, else the robot's if set, else the default."""
    if tension_limits is None:
        limits = tuple(float(x) for x in robot.tension_limits)
        tension_limits = DEFAULT_TENSION_LIMITS if limits == PACKAGE_DEFAULT_LIMITS else limits
    try:
        low, high = (float(x) for x in tension_limits)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(
            f"tension_limits: expected (min, max), got {tension_limits}"
        ) from exc
    if not (np.isfinite(low) and low >= 0.0 and high > low) or np.isnan(high):
        raise ConfigurationError(f"tension_limits: need 0 <= min < max, got ({low}, {high})")
    return low, high


def default_tolerance(robot: Robot) -> float:
    """Newton tolerance on the equilibrium residual [N, N m]: 1e-10 of the weight."""
    return 1e-10 * max(1.0, robot.platform.mass * float(np.linalg.norm(robot.platform.gravity)))


@dataclass(frozen=True)
class Equilibrium:
    """Static equilibrium: pose, tensions and diagnostics.

    ``residual`` is the norm of the six equilibrium equations [N, N m]; ``stable`` means a
    positive-definite reduced stiffness; ``slack`` a tension <= 0 or below ``tau_min``;
    ``over_limit`` a tension above ``tau_max``; ``status`` says why (``"converged"`` and the
    reasons it is not ``ok``, "; "-separated); ``ok``: converged, stable, tensions in limits.
    """

    zeta: np.ndarray  # (6,) [m, rad]
    tensions: np.ndarray  # (n,) [N]
    stable: bool
    converged: bool
    iterations: int
    residual: float
    status: str
    lengths: np.ndarray = field(repr=False)  # (n,) [m]
    slack: bool = False
    over_limit: bool = False
    stiffness_eigenvalues: np.ndarray | None = field(default=None, repr=False)  # (n_free,)
    tension_limits: tuple = DEFAULT_TENSION_LIMITS
    length_residual: float = 0.0  # direct problem: max |l - L| [m]

    @property
    def ok(self) -> bool:
        """Converged, stable and all tensions within the limits."""
        return self.converged and self.stable and not self.slack and not self.over_limit

    @property
    def feasible(self) -> bool:
        """Old name of :attr:`ok`."""
        return self.ok

    @property
    def message(self) -> str:
        """Old name of :attr:`status`."""
        return self.status


@dataclass(frozen=True)
class Classification:
    """Batch classification of candidate equilibria (arrays of shape (N,) / (N, n_free))."""

    residual: np.ndarray
    slack: np.ndarray
    over_limit: np.ndarray
    stable: np.ndarray
    eigenvalues: np.ndarray
    lengths: np.ndarray


def classify(
    robot: Robot,
    zeta: NDArray[np.float64],
    tensions: NDArray[np.float64],
    limits: tuple[float, float],
    external: NDArray[np.float64] | None = None,
) -> Classification:
    """Residual, slack/overload flags and stability of poses (N, 6) with tensions (N, n)."""
    terms = wrench.pose_terms(robot, zeta)
    res = np.linalg.norm(wrench.residual(terms, tensions, external), axis=-1)
    K, _, _ = stability.reduced_stiffness_batch(robot, terms, tensions, external)
    eig = stability.stiffness_eigenvalues_batch(K)
    with np.errstate(invalid="ignore"):
        stable = np.isfinite(eig).all(axis=1) & (eig[:, 0] > 0.0)
    slack = (tensions <= 0.0).any(axis=1) | (tensions < limits[0]).any(axis=1)
    over = (tensions > limits[1]).any(axis=1)
    return Classification(res, slack, over, stable, eig, terms.lengths)  # type: ignore[arg-type]


def build(
    robot: Robot,
    zeta: NDArray[np.float64],
    tensions: NDArray[np.float64],
    result: newton.NewtonResult,
    limits: tuple[float, float],
    external: NDArray[np.float64] | None = None,
    **extra: Any,
) -> list[Equilibrium]:
    """Equilibrium objects (list) from a batch solution."""
    c = classify(robot, zeta, tensions, limits, external)
    out = []
    for k in range(len(zeta)):
        converged = bool(result.converged[k])
        parts = [newton.STATUS_MESSAGES[int(result.status[k])]]
        if c.slack[k]:
            parts.append(f"slack cable(s) {_cables(tensions[k] < max(limits[0], 1e-300))}")
        if c.over_limit[k]:
            parts.append(
                f"tension above {limits[1]:g} N on cable(s) {_cables(tensions[k] > limits[1])}"
            )
        if converged and not c.stable[k]:
            parts.append("unstable (reduced stiffness not positive definite)")
        out.append(
            Equilibrium(
                zeta=zeta[k].copy(),
                tensions=tensions[k].copy(),
                stable=bool(c.stable[k]),
                converged=converged,
                iterations=int(result.iterations[k]),
                residual=float(c.residual[k]),
                status="; ".join(parts),
                lengths=c.lengths[k].copy(),
                slack=bool(c.slack[k]),
                over_limit=bool(c.over_limit[k]),
                stiffness_eigenvalues=c.eigenvalues[k].copy(),
                tension_limits=limits,
                **{key: float(v[k]) for key, v in extra.items()},
            )
        )
    return out


def _cables(mask: Any) -> list[int]:
    return [int(i) + 1 for i in np.flatnonzero(mask)]


def enforce(eq: Equilibrium, raise_on_failure: bool) -> Equilibrium:
    """Raise ConvergenceError / SlackCableError in strict mode, else return ``eq``."""
    if not raise_on_failure:
        return eq
    if not eq.converged:
        raise ConvergenceError(f"geometrico-static problem: {eq.status}", diagnostics=eq)
    if eq.slack:
        raise SlackCableError(
            f"equilibrium needs tensions {np.round(eq.tensions, 6).tolist()} N below "
            f"tau_min = {eq.tension_limits[0]:g} N: {eq.status}",
            tensions=eq.tensions,
        )
    return eq
