"""Calibration results (frozen dataclasses, package result convention).

``ok`` (usable: converged and the data consistent with the model) + ``status`` (the reason,
"converged" when ok), ``converged``, ``iterations``, ``initial_lengths`` and their ``std``
(the reported one, with the ``covariance`` of every global and the other ``std_variants``),
the named ``nuisances``, the re-estimated ``noise`` per channel, the ``observability``, the
``consistency`` checks and the ``timings``. ``raise_on_failure=True`` in
:func:`~cdpr_pin.calibration.calibrate` raises :class:`CalibrationError` (a
ConvergenceError whose ``diagnostics`` is the result) instead of returning ``ok=False``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cdpr_pin.calibration.consistency import Consistency
from cdpr_pin.calibration.observability import Observability
from cdpr_pin.exceptions import ConvergenceError


class CalibrationError(ConvergenceError):
    """A calibration result that is not ok (``diagnostics``: the CalibrationResult)."""


@dataclass(frozen=True)
class Estimate:
    """One named block of globals: value and reported std (SI) and its display unit."""

    name: str
    value: np.ndarray
    std: np.ndarray
    unit: str
    scale: float  # display value = scale * SI value
    labels: tuple[str, ...] = ()

    def display(self) -> str:
        parts = [
            f"{v * self.scale:.4g} +- {s * self.scale:.2g}" for v, s in zip(self.value, self.std)
        ]
        return f"{self.name} [{self.unit}]: " + ", ".join(parts)


@dataclass(frozen=True)
class ChannelNoise:
    """The noise of one channel: start value, final value, and whether the log made it
    estimable (redundancy fraction >= 0.2)."""

    name: str
    group: str
    start_sd: float
    sd: float
    estimated: bool  # re-estimated in this run
    estimable: bool  # redundant enough in this log
    redundancy: float  # fraction of its rows not absorbed by the unknowns


@dataclass(frozen=True)
class Timings:
    elapsed_s: float
    guess_s: float = 0.0
    solve_s: float = 0.0
    uncertainty_s: float = 0.0


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """Outcome of :func:`cdpr_pin.calibration.calibrate` (module docstring).

    * ``initial_lengths``: (n,) l0 [m], the lengths at the first reading (at the mean
      tension when the compliance is estimated); ``std``: (n,) its reported sd [m] (max of
      the misfit-scaled, block-sandwich and block-jackknife sd's); ``std_variants``: kind
      -> (n,) ("naive", "scaled", "sandwich", "jackknife", "cluster", "reported");
      ``covariance``: (G, G) reported covariance of every global (``global_names``).
    * ``sigma0``, ``sigma0_std``: (n,) swivel offsets [rad] (incremental encoders), else None.
    * ``nuisances``: name -> :class:`Estimate` (mount, lag, yaw_offset, compliance, ...).
    * ``noise``: one :class:`ChannelNoise` per channel; ``n_eff``: (n,) effective sample
      size of l0.
    * ``poses``: (N, 6) pose of every sample; ``segment_length_changes``: (S, n) [m].
    """

    method: str
    ok: bool
    status: str
    converged: bool
    iterations: int
    message: str
    initial_lengths: np.ndarray
    std: np.ndarray
    std_variants: dict
    covariance: np.ndarray
    global_names: tuple[str, ...]
    sigma0: np.ndarray | None
    sigma0_std: np.ndarray | None
    nuisances: dict
    noise: tuple[ChannelNoise, ...]
    observability: Observability
    consistency: Consistency | None
    timings: Timings
    poses: np.ndarray
    segment_length_changes: np.ndarray
    cost: float
    n_equations: int
    n_unknowns: int
    n_eff: np.ndarray
    blocks: int = 0
    block_kind: str = ""
    excluded: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    extra: dict = field(default_factory=dict)

    # -- derived (names kept from the previous result class) -----------------------------
    @property
    def initial_lengths_std(self) -> np.ndarray:
        return self.std

    @property
    def consistent(self) -> bool:
        return self.consistency is None or self.consistency.consistent

    @property
    def elapsed(self) -> float:
        return self.timings.elapsed_s

    @property
    def rank(self) -> int:
        return self.observability.rank

    @property
    def n_globals(self) -> int:
        return self.observability.n_globals

    @property
    def global_singular_values(self) -> np.ndarray:
        return self.observability.singular_values

    @property
    def well_posed(self) -> bool:
        return self.observability.well_posed

    @property
    def condition(self) -> float:
        sv = self.global_singular_values
        return float(sv[0] / sv[-1]) if len(sv) and sv[-1] > 0 else float("inf")

    def noise_sd(self) -> dict:
        """channel name -> final sd [SI]."""
        return {c.name: c.sd for c in self.noise}

    def to_dict(self) -> dict:
        out = {
            "method": self.method, "ok": self.ok, "status": self.status,
            "converged": self.converged, "iterations": self.iterations, "message": self.message,
            "initial_lengths": self.initial_lengths, "initial_lengths_std": self.std,
            "std_variants": self.std_variants, "sigma0": self.sigma0,
            "sigma0_std": self.sigma0_std,
            "nuisances": {k: {"value": e.value, "std": e.std, "unit": e.unit, "scale": e.scale}
                          for k, e in self.nuisances.items()},
            "noise": {c.name: {"start_sd": c.start_sd, "sd": c.sd, "estimated": c.estimated,
                               "estimable": c.estimable, "redundancy": c.redundancy}
                      for c in self.noise},
            "observability": self.observability.to_dict(),
            "consistency": None if self.consistency is None else self.consistency.to_dict(),
            "segment_length_changes": self.segment_length_changes, "cost": self.cost,
            "rank": self.rank, "n_globals": self.n_globals, "well_posed": self.well_posed,
            "condition": self.condition, "global_singular_values": self.global_singular_values,
            "n_equations": self.n_equations, "n_unknowns": self.n_unknowns,
            "n_eff": self.n_eff, "blocks": self.blocks, "block_kind": self.block_kind,
            "excluded": list(self.excluded), "warnings": list(self.warnings),
            "holds": self.extra.get("holds"),
            "elapsed_s": self.timings.elapsed_s,
            "timings": {"elapsed_s": self.timings.elapsed_s, "guess_s": self.timings.guess_s,
                        "solve_s": self.timings.solve_s,
                        "uncertainty_s": self.timings.uncertainty_s},
        }  # fmt: skip
        return out


def raise_if_failed(result: CalibrationResult, raise_on_failure: bool) -> CalibrationResult:
    """Raise :class:`CalibrationError` for a result that is not ok (when asked)."""
    if raise_on_failure and not result.ok:
        raise CalibrationError(f"calibration failed: {result.status}", result)
    return result
