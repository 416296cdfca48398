"""Initial-pose self-calibration of UACDPRs from free-motion data (thesis Ch. 3, App. A).

``calibrate(robot, log, method=None)`` estimates the initial cable lengths l^0 (and the
swivel offsets sigma^0 with incremental encoders) and the pose of every sample from a
:class:`~cdpr_pin.experiments.logs.MeasurementLog` of free swings. Methods:

* thesis, as published: ``"incremental_swivel"`` (Sec. 3.1), ``"absolute_swivel"``
  (Sec. 3.2), ``"swivel_inclinometer"`` (Sec. 3.3), solved by SciPy TRF;
* improved (maximum likelihood, :mod:`.improved`): ``"ml_incremental"``, ``"ml_absolute"``,
  ``"ml_inclinometer"``, solved by Schur-complement Levenberg-Marquardt.

``method=None`` picks the most accurate improved method for the columns of the log.
"""

from __future__ import annotations

import time
from os import PathLike

import numpy as np

from cdpr_pin.calibration import improved, thesis
from cdpr_pin.calibration.guess import initial_guess, solve_controlled
from cdpr_pin.calibration.problem import Formulation, NoiseModel, check_log, make_layout, unpack
from cdpr_pin.calibration.residuals import Residuals
from cdpr_pin.calibration.result import CalibrationResult
from cdpr_pin.calibration.solvers import global_diagnostics, solve_schur, solve_trf
from cdpr_pin.exceptions import CdprError, ConfigurationError
from cdpr_pin.experiments.logs import read_log

METHODS = thesis.THESIS_METHODS + improved.IMPROVED_METHODS
STAGES = (1e-4,)  # [m] intermediate length-model tolerances (homotopy)
FALLBACK_STAGES = (None, 1e-4)  # None: the length-change sd; tried if STAGES fails

__all__ = ["METHODS", "CalibrationResult", "Formulation", "NoiseModel", "build", "calibrate"]


def formulation_for(method, log, noise=None, velocity_equations=None, order=7) -> Formulation:
    """The :class:`Formulation` of a named method."""
    noise = noise or NoiseModel()
    if method in thesis.THESIS_METHODS:
        ve = True if velocity_equations is None else velocity_equations
        return thesis.formulation(method, noise, ve, order)
    if method in improved.IMPROVED_METHODS:
        ve = False if velocity_equations is None else velocity_equations
        return improved.formulation(method, noise, log, ve, order)
    raise ConfigurationError(f"unknown calibration method {method!r}; use one of {METHODS}")


def build(robot, log, formulation: Formulation):
    """Check the log and build (data, layout, residuals) for a formulation."""
    data = check_log(robot, log, formulation)
    layout = make_layout(robot, data, formulation)
    return data, layout, Residuals(robot, data, layout, formulation)


def calibrate(
    robot,
    log,
    method=None,
    *,
    initial_lengths=None,
    noise=None,
    velocity_equations=None,
    order=7,
    solver=None,
    max_iterations=100,
    formulation=None,
    loss="linear",
    progress=None,
) -> CalibrationResult:
    """Estimate l^0 (and sigma^0, the poses) from a free-motion log.

    Parameters
    ----------
    robot : cdpr_pin.Robot
    log : cdpr_pin.experiments.logs.MeasurementLog, or the path of a CSV log
    method : one of :data:`METHODS`, or None for the best one for the log's columns.
    initial_lengths : (n,) guess of l^0 [m]; default: lengths at the robot's home pose.
    noise : :class:`NoiseModel` of the sensors (residual weights); default: thesis values.
    velocity_equations : use G_k (default: on for thesis methods, off for improved ones).
    order : order N of the backward differences in G_k (App. A).
    solver : "trf" (SciPy, default for thesis methods) or "schur" (default for improved).
    formulation : a custom :class:`Formulation` (overrides method's); method names it.
    loss : robust loss of the SciPy solver ("linear", "soft_l1", "huber", ...; residuals are
        already normalized by their sd, so ``f_scale = 1``); needs ``solver="trf"``.
    progress : callable ``progress(iteration, cost)`` called by the Schur solver.

    Returns
    -------
    CalibrationResult
        ``converged`` is False if the solver stopped on its iteration limit; check
        ``well_posed`` (rank of the reduced Jacobian) before trusting ``initial_lengths``.
    """
    if isinstance(log, (str, PathLike)):
        log = read_log(log)
    method = method or improved.best_method(log)
    form = formulation or formulation_for(method, log, noise, velocity_equations, order)
    if initial_lengths is not None:
        initial_lengths = np.asarray(initial_lengths, dtype=float)
        if initial_lengths.shape != (robot.n_cables,) or not np.all(np.isfinite(initial_lengths)):
            raise ConfigurationError(f"initial_lengths must be {robot.n_cables} finite values")
    solver = solver or ("trf" if method in thesis.THESIS_METHODS else "schur")
    if solver not in ("trf", "schur"):
        raise ConfigurationError(f"solver must be 'trf' or 'schur', not {solver!r}")
    data, layout, res = build(robot, log, form)
    x0 = initial_guess(robot, data, layout, form, initial_lengths)
    start = time.perf_counter()
    if loss != "linear" and solver != "trf":
        raise ConfigurationError("robust losses need solver='trf'")
    options = {"solver": solver, "loss": loss, "progress": progress, "stages": STAGES}
    out, res = _continuation(robot, data, layout, form, x0, max_iterations, options)
    if not out["converged"] and solver == "schur":  # a longer homotopy from the same guess
        options["stages"] = FALLBACK_STAGES
        other, res = _continuation(robot, data, layout, form, x0, max_iterations, options)
        if (other["converged"], -other["cost"]) > (out["converged"], -out["cost"]):
            out = other
    elapsed = time.perf_counter() - start
    return _result(method, out, data, layout, res, elapsed)


def project_poses(robot, data, layout, x):
    """Return every pose of X onto l(zeta_k) = l^0 + delta_s(k), free coordinates held."""
    u = unpack(x, layout, data)
    lengths = u.l0 + u.segment_changes[data.segment_index]
    try:
        poses = solve_controlled(robot, u.poses, lengths, iterations=3, strict=False)
    except CdprError:
        return x
    if not np.all(np.isfinite(poses)):
        return x
    out = x.copy()
    out[: layout.n_pose_unknowns] = poses[:, list(layout.pose_cols)].ravel()
    return out


def _continuation(robot, data, layout, form, x0, max_iterations, options):
    """Solve, tightening the length-model tolerance from the dl noise to its final value.

    A far guess with the final (10 um) tolerance leaves the solver in a narrow curved valley;
    each stage starts from the previous solution (homotopy on the weights, same minimizer at
    the end). Too loose a first stage lets a weakly observable l^0 drift away (Config A), so
    the default is short and the long homotopy is a fallback. Thesis formulations weight the
    lengths by the dl noise: a single stage.
    """
    final = form.length_sd or form.noise.length_model_sd
    stages = [form.noise.length_change_sd if sd is None else sd for sd in options["stages"]]
    stages = [sd for sd in stages if sd > final] + [final]
    x, total = x0, 0
    for i, sd in enumerate(stages):
        res = Residuals(robot, data, layout, form.with_options(length_sd=sd))
        if options["solver"] == "trf":
            out = solve_trf(
                res.evaluate, res.jacobian, x, max_nfev=max_iterations, loss=options["loss"]
            )
        else:
            out = solve_schur(
                res.evaluate,
                res.jacobian,
                x,
                layout.n_pose_unknowns,
                max_iterations,
                ftol=1e-9 if i == len(stages) - 1 else 1e-6,
                project=lambda x: project_poses(robot, data, layout, x),
                callback=options["progress"],
            )
        x, total = out["x"], total + out["iterations"]
    out["iterations"] = total
    return out, res


def _result(method, out, data, layout, res, elapsed) -> CalibrationResult:
    u = unpack(out["x"], layout, data)
    sv, rank, cov = global_diagnostics(out["jac"], layout.n_pose_unknowns, res.n_rows, out["cost"])
    g0 = layout.l0_slice.start - layout.n_pose_unknowns
    std = np.sqrt(np.diag(cov)[g0 : g0 + layout.n_cables])
    return CalibrationResult(
        initial_lengths=u.l0.copy(),
        initial_lengths_std=std,
        sigma0=None if u.sigma0 is None else u.sigma0.copy(),
        poses=u.poses,
        segment_length_changes=u.segment_changes,
        converged=bool(out["converged"]),
        iterations=int(out["iterations"]),
        cost=float(out["cost"]),
        message=out["message"],
        method=method,
        global_singular_values=sv,
        rank=rank,
        n_globals=layout.n_globals,
        n_equations=res.n_rows,
        n_unknowns=layout.size,
        elapsed=elapsed,
    )
