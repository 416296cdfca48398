"""Improved (maximum-likelihood) self-calibration formulations.

Differences from the thesis (Ch. 3), each motivated by what carries information:

* maximum-likelihood weights: every residual is divided by the standard deviation of its
  error (uniform errors of half-width e have sd e / sqrt(3));
* the length equations are the constant-length model within a segment, not a measurement:
  they get the small model tolerance ``length_model_sd`` (10 um by default), so every pose
  lies on the constant-length manifold (6 - n = 2 free coordinates per sample);
* the measured length changes between segments are noisy measurements: the true changes
  are unknowns with a prior (``delta_s - dl_s``)/sd_dl, instead of being imposed exactly
  (in the thesis a 4 mm error of dl becomes a 4 mm error of the equations of a whole swing);
* the velocity equations G_k are off by default: on exact data they are implied by the
  length equations (d/dt of a constant), on noisy data they only add the finite-difference
  noise of the poses;
* roll and pitch are unknowns with inclinometer residuals rather than fixed data;
* the block-arrow structure is exploited by Schur-complement Levenberg-Marquardt
  (:func:`cdpr_pin.calibration.solvers.solve_schur`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from cdpr_pin.calibration.problem import Formulation, NoiseModel

if TYPE_CHECKING:
    from cdpr_pin.experiments.logs import MeasurementLog

IMPROVED_METHODS = ("ml_incremental", "ml_absolute", "ml_inclinometer")


def formulation(method: str, noise: NoiseModel, log: MeasurementLog,
                velocity_equations: bool = False, order: int = 7) -> Formulation:  # fmt: skip
    """The :class:`Formulation` of an improved method; ``ml_inclinometer`` uses absolute
    swivel angles when the log has them, increments otherwise."""
    common = dict(
        length_changes="prior", velocity_equations=velocity_equations, order=order, noise=noise
    )
    if method == "ml_incremental":
        return Formulation(swivel="incremental", **common)
    if method == "ml_absolute":
        return Formulation(swivel="absolute", **common)
    if method == "ml_inclinometer":
        swivel = "absolute" if log.swivel is not None else "incremental"
        return Formulation(swivel=swivel, inclinometer_residuals=True, **common)
    raise KeyError(method)


def best_method(log: MeasurementLog) -> str:
    """Most accurate formulation for the columns present in ``log``."""
    if log.roll_pitch is not None:
        return "ml_inclinometer"
    return "ml_absolute" if log.swivel is not None else "ml_incremental"
