"""Result of the dynamic self-calibration ``ml_dynamic`` (frozen, SI units).

Field names follow the kinematic :class:`~cdpr_pin.calibration.CalibrationResult` where the
meaning is the same (``initial_lengths``, ``initial_lengths_std``, ``sigma0``, ``poses``,
``segment_length_changes``, ``converged``, ``iterations``, ``cost``, ``method``, ``elapsed``,
``global_singular_values``, ``rank``, ``n_globals``) plus the house convention ``ok`` /
``status``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cdpr_pin.calibration.dynamic.validation import Adequacy, SegmentModes


@dataclass(frozen=True)
class DynamicCalibrationResult:
    """Outcome of :func:`~cdpr_pin.calibration.dynamic.calibrate_dynamic`.

    Attributes
    ----------
    ok : the reported ``initial_lengths`` are an estimate to use: the dynamic fit converged
        and passed the adequacy check, or it did not and the method fell back to a converged
        kinematic result (``fallback``). False otherwise (``status`` says why).
    status : "converged: ..." / "fallback to <method>: <reason>" / what failed.
    converged, iterations, cost : of the dynamic Levenberg-Marquardt fit (all windows;
        ``cost`` = chi-square / 2 of the final window).
    fallback, fallback_reason : the dynamic model was inadequate (or did not converge) and
        ``initial_lengths`` is the kinematic estimate; the reason ("" without fallback).
    initial_lengths, initial_lengths_std : reported l0 (n,) [m] and its sd (the dynamic or,
        on fallback, the kinematic one).
    dynamic_lengths, dynamic_lengths_std : always the dynamic estimate and its sd (inverse
        Schur-reduced information, the Gaussian Cramer-Rao bound at the estimate).
    kinematic_lengths : the kinematic start's l0 (None if there was no kinematic fit);
        ``kinematic`` its :class:`~cdpr_pin.calibration.CalibrationResult` (poses, ...) and
        ``kinematic_method`` its method ("guess" without one).
    sigma0 : (n,) swivel offsets [rad] (incremental encoders), else None.
    segment_length_changes : (K, n) estimated length change of every swing [m].
    p_PG, I_G : estimated (or held) COG (3,) [m] and inertia about it (3, 3) [kg m^2];
        ``mass_std`` {name: sd} of the estimated mass properties [m, kg m^2];
        ``weak_directions``: eigen-directions of the data-only covariance of the mass
        properties (COG in mm, inertia relative) with sd > 1 (the data barely see them; the
        prior, if any, holds them): list of {"sd", "components" {name: weight}}.
    damping : Rayleigh damping beta [1/s] (every mode decays at beta / 2).
    covariance, global_names : covariance of the globals, in the order of the names.
    global_singular_values, rank, n_globals : singular values of the square root of the
        reduced information (largest first), numerical rank, size.
    adequacy : :class:`~cdpr_pin.calibration.dynamic.validation.Adequacy`.
    modes : swing frequencies and decay per segment, measured and predicted (or None).
    initial_states : (K, 13) fitted initial state of every swing (Pinocchio q, body twist).
    poses : (N, 6) pose of every sample on the fitted motion (robot parametrization).
    residuals : (K, S, c) weighted residuals of the fit per swing, sample and channel
        (``channels``); rows beyond a swing's length are 0.
    n_equations, n_unknowns : measurement residuals (samples x channels; the priors come on
        top) and unknowns (swing blocks + globals) of the dynamic fit.
    consistent : property, the dynamic model passed the adequacy check (False makes the CLI
        exit with its "inconsistent" status, as for the DK).
    """

    ok: bool
    status: str
    converged: bool
    iterations: int
    cost: float
    fallback: bool
    fallback_reason: str
    initial_lengths: np.ndarray
    initial_lengths_std: np.ndarray
    dynamic_lengths: np.ndarray
    dynamic_lengths_std: np.ndarray
    kinematic_lengths: np.ndarray | None
    kinematic_method: str
    sigma0: np.ndarray | None
    segment_length_changes: np.ndarray
    p_PG: np.ndarray
    I_G: np.ndarray
    damping: float
    estimated: tuple
    mass_std: dict
    weak_directions: list
    covariance: np.ndarray
    global_names: tuple
    global_singular_values: np.ndarray
    rank: int
    adequacy: Adequacy
    modes: SegmentModes | None
    initial_states: np.ndarray
    poses: np.ndarray
    residuals: np.ndarray
    channels: tuple
    elapsed: float
    elapsed_kinematic: float
    n_equations: int
    n_unknowns: int
    method: str = "ml_dynamic"
    kinematic: object = field(default=None, repr=False, compare=False)

    @property
    def n_globals(self) -> int:
        return len(self.global_names)

    @property
    def well_posed(self) -> bool:
        return self.rank == self.n_globals

    @property
    def condition(self) -> float:
        """Ratio of the largest to the smallest singular value of the reduced information's
        square root (inf if rank deficient)."""
        sv = self.global_singular_values
        return float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")

    @property
    def consistent(self) -> bool:
        return bool(self.adequacy.adequate)

    @property
    def l0(self) -> np.ndarray:
        """Short name of ``initial_lengths`` (the reported l0 (n,) [m])."""
        return self.initial_lengths

    @property
    def l0_std(self) -> np.ndarray:
        """Short name of ``initial_lengths_std`` [m]."""
        return self.initial_lengths_std

    @property
    def message(self) -> str:
        """Same as ``status`` (the kinematic result's name)."""
        return self.status

    def to_dict(self) -> dict:
        """JSON-friendly summary (arrays as lists; SI units)."""

        def plain(x: object) -> object:
            return x.tolist() if isinstance(x, np.ndarray) else x

        out = {
            name: plain(getattr(self, name))
            for name in (
                "method", "ok", "status", "converged", "iterations", "cost", "fallback",
                "fallback_reason", "initial_lengths", "initial_lengths_std", "dynamic_lengths",
                "dynamic_lengths_std", "kinematic_lengths", "kinematic_method", "sigma0",
                "segment_length_changes", "p_PG", "I_G", "damping", "estimated", "global_names",
                "rank", "n_globals", "well_posed", "elapsed", "elapsed_kinematic", "n_equations",
                "n_unknowns", "condition", "consistent",
            )
        }  # fmt: skip
        out["mass_std"] = {k: float(v) for k, v in self.mass_std.items()}
        out["weak_directions"] = self.weak_directions
        out["adequacy"] = self.adequacy.to_dict()
        if self.modes is not None:
            out["modes"] = {
                "channel": self.modes.channel,
                "measured": self.modes.measured.tolist(),
                "predicted": self.modes.predicted.tolist(),
                "resolved": self.modes.resolved.tolist(),
            }
        return out
