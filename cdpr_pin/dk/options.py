"""Options of the direct-kinematics solver: iteration limits, tolerances, bounds and the
thresholds of the checks (one set for single, series and batch solves)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cdpr_pin.dk.problem import RPY_NAMES
from cdpr_pin.exceptions import ConfigurationError

__all__ = ["DEFAULTS", "SolverOptions", "bound_triples", "with_bounds"]


@dataclass(frozen=True)
class SolverOptions:
    """Iteration limits, tolerances and check thresholds shared by single, series and batch.

    ``bounds``: ``{name: (low, high)}`` on RPY coordinates ("x", "y", "z", "roll", "pitch",
    "yaw") [m, rad], e.g. ``{"yaw": (ref - pi/2, ref + pi/2)}``; stored as index triples.
    """

    max_iterations: int = 30
    tolerance: float = 1e-4  # [sd] on the Gauss-Newton step, ||J_w dx||
    step_tol: float = 1e-12  # [m or rad] zero-residual problems: error left after the step
    time_budget: float | None = None  # [s] per solve
    max_step: tuple[float, float] = (0.1, 0.25)  # per-iteration trust region [m, rad]
    max_offset: tuple[float, float] | None = (0.5, math.pi / 2)  # from the guess [m, rad]
    near_singular: float = 1e4  # condition number of the weighted Jacobian
    bounds: tuple = ()
    consistency_alpha: float = 1e-6  # chi-square test level
    channel_sd: float = 5.0  # [sd] standardized residual of one channel
    max_angle_sd: float = math.radians(7.0)  # [rad] ambiguity: sd of an angle (~max_step/2)
    max_position_sd: float = 0.05  # [m] ambiguity: sd of a position coordinate (max_step/2)
    root_sd: float = 3.0  # [sd] ambiguity: another root this close
    probe: bool = True  # run the root probe of the ambiguity check
    bound_index: tuple = field(default=(), repr=False, compare=False, init=False)  # (i, lo, hi)

    def __post_init__(self) -> None:
        if not isinstance(self.max_iterations, (int, np.integer)) or self.max_iterations < 1:
            raise ConfigurationError(f"max_iterations must be an integer >= 1, got "
                                     f"{self.max_iterations!r}")  # fmt: skip
        for name in ("tolerance", "near_singular", "consistency_alpha", "channel_sd", "root_sd"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigurationError(f"{name} must be a finite number > 0, got {value!r}")
        if self.time_budget is not None and not self.time_budget > 0:
            raise ConfigurationError(f"time_budget must be > 0 [s], got {self.time_budget!r}")
        for name in ("max_step", "max_offset"):
            value = getattr(self, name)
            if value is None and name == "max_offset":
                continue
            if len(tuple(value)) != 2 or not all(float(v) > 0 for v in value):
                raise ConfigurationError(f"{name} must be (position [m], angle [rad]) > 0")
            object.__setattr__(self, name, tuple(float(v) for v in value))
        object.__setattr__(self, "bound_index", bound_triples(self.bounds))

    def bound_triples(self, unknowns: Sequence[int]) -> list:
        """``[(position in x, low, high)]`` of the bounded coordinates among ``unknowns``."""
        return [(unknowns.index(i), lo, hi) for i, lo, hi in self.bound_index if i in unknowns]


def bound_triples(bounds: Any) -> tuple:
    items = bounds.items() if isinstance(bounds, dict) else bounds
    out = []
    for name, (lo, hi) in items:
        if name not in RPY_NAMES:
            raise ConfigurationError(f"bounds: unknown coordinate {name!r}; use {RPY_NAMES}")
        if not float(lo) < float(hi):
            raise ConfigurationError(f"bounds[{name!r}]: need low < high, got ({lo}, {hi})")
        out.append((RPY_NAMES.index(name), float(lo), float(hi)))
    return tuple(out)


DEFAULTS = SolverOptions()


def with_bounds(opts: SolverOptions, bounds: Any) -> SolverOptions:
    """``opts`` with other ``bounds`` (dataclasses.replace without re-validating the rest)."""
    new = object.__new__(SolverOptions)
    new.__dict__.update(opts.__dict__)
    object.__setattr__(new, "bounds", bounds)
    object.__setattr__(new, "bound_index", bound_triples(bounds))
    return new
