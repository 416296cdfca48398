"""The thesis formulations on the sparse unknown vector X (Ch. 3, App. A), solved by SciPy
TRF or the sparse-LU Schur Levenberg-Marquardt: the three published algorithms (with the
velocity equations G_k), and the previous implementation of the improved formulation
(``solver="schur"`` or ``"trf"`` with an ``ml_*`` method: kept as the benchmark's "old"
solver and for robust SciPy losses).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from cdpr_pin.calibration import improved, thesis
from cdpr_pin.calibration.consistency import CHI2_RATIO_MAX, Consistency
from cdpr_pin.calibration.guess import initial_guess, solve_controlled
from cdpr_pin.calibration.observability import Observability
from cdpr_pin.calibration.problem import (
    Data,
    Formulation,
    Layout,
    NoiseModel,
    check_log,
    make_layout,
    unpack,
)
from cdpr_pin.calibration.residuals import Residuals
from cdpr_pin.calibration.result import CalibrationResult, Timings
from cdpr_pin.calibration.solvers import (
    SparseOutcome,
    global_diagnostics,
    solve_schur,
    solve_trf,
)
from cdpr_pin.exceptions import CdprError, ConfigurationError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from cdpr_pin.experiments.logs import MeasurementLog
    from cdpr_pin.model.robot import Robot

STAGES = (1e-4,)  # [m] intermediate length-model tolerances (homotopy)
FALLBACK_STAGES = (None, 1e-4)  # None: the length-change sd; tried if STAGES fails


def formulation_for(method: str, log: MeasurementLog, noise: NoiseModel | None = None,
                    velocity_equations: bool | None = None,
                    order: int = 7) -> Formulation:  # fmt: skip
    """The :class:`Formulation` of a named method."""
    noise = noise or NoiseModel()
    if method in thesis.THESIS_METHODS:
        ve = True if velocity_equations is None else velocity_equations
        return thesis.formulation(method, noise, ve, order)
    if method in improved.IMPROVED_METHODS:
        ve = False if velocity_equations is None else velocity_equations
        return improved.formulation(method, noise, log, ve, order)
    raise ConfigurationError(f"unknown calibration method {method!r}")


def build(
    robot: Robot, log: MeasurementLog, formulation: Formulation
) -> tuple[Data, Layout, Residuals]:
    """Check the log and build (data, layout, residuals) for a formulation."""
    data = check_log(robot, log, formulation)
    layout = make_layout(robot, data, formulation)
    return data, layout, Residuals(robot, data, layout, formulation)


def project_poses(robot: Robot, data: Data, layout: Layout, x: np.ndarray) -> np.ndarray:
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


def _continuation(robot: Robot, data: Data, layout: Layout, form: Formulation, x0: np.ndarray,
                  max_iterations: int,
                  options: dict[str, Any]) -> tuple[SparseOutcome, Residuals, int]:  # fmt: skip
    """Solve, tightening the length-model tolerance from the dl noise to its final value
    (homotopy on the weights; thesis formulations: a single stage)."""
    final = form.length_sd or form.noise.length_model_sd
    stages = [form.noise.length_change_sd if sd is None else sd for sd in options["stages"]]
    stages = [sd for sd in stages if sd > final] + [final]
    x, total = x0, 0
    for i, sd in enumerate(stages):
        res = Residuals(robot, data, layout, form.with_options(length_sd=sd))
        if options["solver"] == "trf":
            out = solve_trf(res.evaluate, res.jacobian, x, max_nfev=max_iterations,
                            loss=options["loss"])  # fmt: skip
        else:
            out = solve_schur(
                res.evaluate, res.jacobian, x, layout.n_pose_unknowns, max_iterations,
                ftol=1e-9 if i == len(stages) - 1 else 1e-6,
                project=lambda x: project_poses(robot, data, layout, x),
                callback=options["progress"],
            )  # fmt: skip
        x, total = out.x, total + out.iterations
    return out, res, total


def calibrate_legacy(robot: Robot, log: MeasurementLog, method: str, form: Formulation,
                     initial_lengths: ArrayLike | None, solver: str, max_iterations: int,
                     loss: str, progress: Callable[..., object] | None,
                     ) -> CalibrationResult:  # fmt: skip
    """Solve one formulation on the sparse unknown vector (module docstring)."""
    data, layout, res = build(robot, log, form)
    x0 = initial_guess(robot, data, layout, form, initial_lengths)
    start = time.perf_counter()
    options = {"solver": solver, "loss": loss, "progress": progress, "stages": STAGES}
    out, res, total = _continuation(robot, data, layout, form, x0, max_iterations, options)
    if not out.converged and solver == "schur":  # a longer homotopy from the same guess
        options["stages"] = FALLBACK_STAGES
        other, res2, total2 = _continuation(robot, data, layout, form, x0, max_iterations,
                                            options)  # fmt: skip
        total += total2
        if (other.converged, -other.cost) > (out.converged, -out.cost):
            out, res = other, res2
    return _result(method, out, total, data, layout, res, time.perf_counter() - start)


def _names(layout: Layout) -> tuple[str, ...]:
    n = layout.n_cables
    names = [f"sigma0[{i + 1}]" for i in range(n)] if layout.has_sigma0 else []
    names += [f"l0[{i + 1}]" for i in range(n)]
    if layout.has_deltas:
        names += [f"segment_changes[s{s}, {i}]" for s in range(1, layout.n_segments)
                  for i in range(n)]  # fmt: skip
    return tuple(names)


def _result(method: str, out: SparseOutcome, iterations: int, data: Data, layout: Layout,
            res: Residuals, elapsed: float) -> CalibrationResult:  # fmt: skip
    u = unpack(out.x, layout, data)
    sv, rank, cov, V = global_diagnostics(out.jac, layout.n_pose_unknowns, res.n_rows, out.cost)
    g0 = layout.l0_slice.start - layout.n_pose_unknowns
    l0s = slice(g0, g0 + layout.n_cables)
    std = np.sqrt(np.abs(np.diag(cov)))
    dof = max(res.n_rows - layout.size, 1)
    chi2 = 2.0 * out.cost
    consistent = chi2 / dof <= CHI2_RATIO_MAX
    reasons = () if consistent else (
        f"misfit chi2/dof = {chi2 / dof:.3g} (> {CHI2_RATIO_MAX:g})",)  # fmt: skip
    cons = Consistency(consistent, chi2, float(dof), (), reasons, (), np.zeros((0, 2), int))
    obs = Observability(rank, layout.n_globals, sv, V, _names(layout))
    s0 = layout.sigma0_slice.start - layout.n_pose_unknowns
    ok = bool(out.converged and consistent)
    status = "converged" if ok else "; ".join(
        ([] if out.converged else [f"not converged: {out.message}"]) + list(reasons))  # fmt: skip
    return CalibrationResult(
        method=method, ok=ok, status=status, converged=bool(out.converged),
        iterations=int(iterations), message=out.message, initial_lengths=u.l0.copy(),
        std=std[l0s], std_variants={"scaled": std[l0s], "reported": std[l0s]}, covariance=cov,
        global_names=_names(layout), sigma0=None if u.sigma0 is None else u.sigma0.copy(),
        sigma0_std=std[s0 : s0 + layout.n_cables] if layout.has_sigma0 else None,
        nuisances={}, noise=(), observability=obs, consistency=cons,
        timings=Timings(elapsed, solve_s=elapsed), poses=u.poses,
        segment_length_changes=u.segment_changes, cost=float(out.cost),
        n_equations=res.n_rows, n_unknowns=layout.size,
        n_eff=np.full(layout.n_cables, np.nan),
    )  # fmt: skip
