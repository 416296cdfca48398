"""Calibration result: initial lengths, swivel offsets, poses, uncertainty and diagnostics."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class CalibrationResult:
    """Outcome of :func:`cdpr_pin.calibration.calibrate`.

    Attributes
    ----------
    initial_lengths : (n,) estimated l^0 [m] (lengths of segment 0).
    initial_lengths_std : (n,) standard deviations of l^0 [m] from ``(J^T J)^-1`` of the final
        weighted Jacobian, scaled by the residual variance.
    sigma0 : (n,) swivel angles at row 0 [rad] (incremental encoders), else None.
    poses : (N, 6) pose of every sample.
    segment_length_changes : (S, n) estimated (or measured, if taken as exact) changes [m].
    converged, iterations, cost, message, method : solver outcome.
    global_singular_values : singular values of the Schur-reduced weighted Jacobian of the
        global unknowns (sigma^0, l^0, ...), largest first; ``rank`` its numerical rank and
        ``n_globals`` its size: rank < n_globals means l^0 is not observable from the log.
    """

    initial_lengths: np.ndarray
    initial_lengths_std: np.ndarray
    sigma0: np.ndarray | None
    poses: np.ndarray
    segment_length_changes: np.ndarray
    converged: bool
    iterations: int
    cost: float
    message: str
    method: str
    global_singular_values: np.ndarray
    rank: int
    n_globals: int
    n_equations: int
    n_unknowns: int
    elapsed: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def well_posed(self) -> bool:
        return self.rank == self.n_globals

    @property
    def condition(self) -> float:
        sv = self.global_singular_values
        return float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")

    def to_dict(self) -> dict:
        return {
            "method": self.method,
            "initial_lengths": self.initial_lengths,
            "initial_lengths_std": self.initial_lengths_std,
            "sigma0": self.sigma0,
            "segment_length_changes": self.segment_length_changes,
            "converged": self.converged,
            "iterations": self.iterations,
            "cost": self.cost,
            "message": self.message,
            "rank": self.rank,
            "n_globals": self.n_globals,
            "well_posed": self.well_posed,
            "condition": self.condition,
            "global_singular_values": self.global_singular_values,
            "n_equations": self.n_equations,
            "n_unknowns": self.n_unknowns,
            "elapsed_s": self.elapsed,
        }
