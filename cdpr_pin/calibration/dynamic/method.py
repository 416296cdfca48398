"""``ml_dynamic``: dynamics-aware self-calibration of a UACDPR from free swings (issue 17).

Pipeline of :func:`calibrate_dynamic`, one function per step:

1. start (:mod:`.start`): the kinematic method's l0, sigma0, length changes and poses;
2. each swing's initial state from its first poses, put on the locked-cable manifold
   (:func:`initial_estimate`, :mod:`.chart`);
3. time-window continuation (:func:`fit`): the swing states are fitted on short windows
   first (mass properties held), then on whole swings with every unknown, so that phase
   errors of the start cannot trap the Schur Levenberg-Marquardt (:mod:`.solver`);
4. validation (:mod:`.validation`): chi-square and whiteness against the kinematic fit,
   swing frequencies per segment; an inadequate (or unconverged) dynamic fit falls back to
   the kinematic result (:func:`verdict`), and the result says so.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from os import PathLike
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.dynamic import body, solver, validation
from cdpr_pin.calibration.dynamic.chart import initial_states, make_chart
from cdpr_pin.calibration.dynamic.problem import (
    ESTIMABLE,
    DynamicOptions,
    make_layout,
    swing_data,
)
from cdpr_pin.calibration.dynamic.residuals import DynamicModel, Estimate
from cdpr_pin.calibration.dynamic.result import DynamicCalibrationResult
from cdpr_pin.calibration.dynamic.start import Start, start_from, swing_start_states
from cdpr_pin.calibration.problem import NoiseModel
from cdpr_pin.exceptions import ConvergenceError
from cdpr_pin.experiments.logs import read_log
from cdpr_pin.kinematics import complex_step as cs
from cdpr_pin.simulation.dynamics import quaternion_matrix

if TYPE_CHECKING:
    from cdpr_pin.calibration.dynamic.problem import Layout, SwingData
    from cdpr_pin.calibration.dynamic.solver import SolveResult

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from cdpr_pin.calibration.result import CalibrationResult
    from cdpr_pin.experiments.logs import MeasurementLog
    from cdpr_pin.model.robot import Robot

HELD_STAGE_ITERATIONS = 12  # LM iterations of every window but the last
WEAK_SD = 1.0  # [1 mm COG, 10 % inertia] data-only sd beyond which a direction is "weak"


def calibrate_dynamic(
    robot: Robot,
    log: MeasurementLog | str | PathLike,
    initial: CalibrationResult | ArrayLike | None = None,
    estimate: Sequence[str] = ESTIMABLE,
    *,
    noise: NoiseModel | None = None,
    options: DynamicOptions | None = None,
    raise_on_failure: bool = False,
    progress: Callable[[int, float], object] | None = None,
) -> DynamicCalibrationResult:
    """Estimate l0 (and sigma0, the mass properties) by fitting the free-motion model.

    Parameters
    ----------
    robot : cdpr_pin.Robot (under-actuated).
    log : :class:`~cdpr_pin.experiments.logs.MeasurementLog` of free swings (one segment per
        swing, winches locked), or the path of a CSV log.
    initial : None (run the kinematic method from the home-pose lengths), a kinematic
        :class:`~cdpr_pin.calibration.CalibrationResult` of the same log, or a guess of l0
        (n,) [m] (the kinematic method starts from it; with ``options.start="guess"`` or
        without swivel encoders the poses come from it directly).
    estimate : which of "cog", "inertia", "damping" are unknown (the mass is fixed).
    noise : :class:`~cdpr_pin.calibration.NoiseModel` (residual weights; thesis default).
    options : :class:`~cdpr_pin.calibration.dynamic.DynamicOptions`.
    raise_on_failure : raise :class:`~cdpr_pin.exceptions.ConvergenceError` (diagnostics:
        the result) instead of returning ``ok=False``.
    progress : callable ``progress(iteration, cost)`` of the solver.
    """
    if isinstance(log, (str, PathLike)):
        log = read_log(log)
    robot.require_under_actuated("dynamic calibration")
    options = (options or DynamicOptions()).resolved(log)
    noise = noise or NoiseModel()
    start = start_from(robot, log, options, noise, initial)
    t0 = time.perf_counter()
    model, est = initial_estimate(robot, log, options, estimate, noise, start)
    out, iterations = fit(model, est, progress)
    result = _result(model, out, iterations, start, time.perf_counter() - t0)
    if raise_on_failure and not result.ok:
        raise ConvergenceError(f"ml_dynamic: {result.status}", result)
    return result


def initial_estimate(
    robot: Robot,
    log: MeasurementLog,
    options: DynamicOptions,
    estimate: Sequence[str],
    noise: NoiseModel,
    start: Start,
) -> tuple[DynamicModel, Estimate]:
    """The model and the starting point (steps 1-2 of the pipeline)."""
    data = swing_data(log, options, robot.n_cables)
    layout = make_layout(options, estimate, robot.n_cables, data.n_swings)
    model = DynamicModel(robot, data, options, layout, noise)
    x_ref = swing_start_states(robot, log, start.poses)
    chart = make_chart(model.cables, x_ref, model.W)
    u_dot = chart.velocity_coordinates(x_ref[:, 7:])
    K, n = data.n_swings, robot.n_cables
    deltas = np.array(start.deltas if layout.has_deltas else data.dl, dtype=float)
    deltas[0] = 0.0
    sigma0 = None
    if layout.has_sigma0:
        sigma0 = np.zeros(n) if start.sigma0 is None else np.array(start.sigma0, dtype=float)
    nominal = model.nominal
    est = Estimate(chart, u_dot, np.zeros((K, n)), deltas, np.array(start.l0, dtype=float),
                   sigma0, nominal.p_PG.copy(), nominal.inertia_parameters, 0.0)  # fmt: skip
    x0, _ = initial_states(model.cables, chart, np.arange(K), np.zeros((K, layout.n_free)),
                           u_dot, est.lengths)  # fmt: skip
    return model, model.recentre(est, x0)


def _held(model: DynamicModel) -> DynamicModel:
    """The same model with the mass properties and the damping held."""
    lay = replace(model.layout, estimate=())
    return DynamicModel(model.robot, model.data, model.options, lay, model.noise)


def fit(
    model: DynamicModel, est: Estimate, progress: Callable[[int, float], object] | None = None
) -> tuple[solver.SolveResult, int]:
    """Time-window continuation (step 3): the last :class:`~.solver.SolveResult` and the
    total number of iterations."""
    opt = model.options
    windows = list(opt.windows)
    iterations, out = 0, None
    for i, window in enumerate(windows):
        last = i == len(windows) - 1
        full = last or i >= len(windows) - 2
        out = solver.solve(
            model if full else _held(model),
            est,
            window,
            opt.max_iterations if last else HELD_STAGE_ITERATIONS,
            ftol=1e-10 if last else 1e-6,
            atol=opt.cost_tolerance if last else max(opt.cost_tolerance, 0.1),
            progress=progress,
        )
        est, iterations = out.estimate, iterations + out.iterations
    return out, iterations


def verdict(
    converged: bool, solve_status: str, adequacy: validation.Adequacy, start: Start
) -> tuple[bool, bool, str, str]:
    """(ok, fallback, fallback_reason, status) of a fit (module docstring, step 4)."""
    problems = []
    if not converged:
        problems.append(f"dynamic fit did not converge ({solve_status})")
    if not adequacy.adequate:
        problems.append(f"dynamic model inadequate for the data: {adequacy.reason}")
    if not problems:
        return True, False, "", f"converged ({solve_status})"
    problem = "; ".join(problems)
    kinematic_ok = start.result is not None and bool(start.result.converged)
    if kinematic_ok:
        return True, True, problem, f"fallback to {start.method}: {problem}"
    return False, False, "", problem


def _covariance(S: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    S = 0.5 * (S + S.T)
    sv = np.sqrt(np.clip(np.linalg.eigvalsh(S)[::-1], 0.0, None))
    rank = int(np.sum(sv > sv[0] * 1e-7)) if sv[0] > 0 else 0
    cov = np.linalg.inv(S) if rank == len(sv) else np.linalg.pinv(S)
    return cov, sv, rank


def _inertia_jacobian(params: np.ndarray) -> np.ndarray:
    """d [I_xx .. I_yz] / d (log-Cholesky parameters) (6, 6), by complex step."""
    z = cs.seed(params, np.eye(6))
    return cs.tangent(body.inertia_vector(body.inertia_from_parameters(z))).T


def _mass_block(
    model: DynamicModel, est: Estimate
) -> tuple[np.ndarray, list[str], np.ndarray, np.ndarray]:
    """Indices of the estimated mass globals, their physical names, the Jacobian of the
    physical quantities w.r.t. the parameters and the scales of :data:`WEAK_SD`."""
    sl = model.layout.global_slices()
    names, blocks, scale = [], [], []
    if "cog" in sl:
        names += list(body.COG_NAMES)
        blocks.append(np.eye(3))
        scale += [1e-3] * 3
    if "inertia" in sl:
        names += list(body.INERTIA_NAMES)
        blocks.append(_inertia_jacobian(est.inertia))
        scale += [0.1 * np.trace(model.nominal.I_G) / 3] * 6
    keys = [k for k in ("cog", "inertia") if k in sl]
    idx = np.concatenate([np.arange(sl[k].start, sl[k].stop) for k in keys]) if keys else []
    G = np.zeros((len(names), len(names)))
    i = 0
    for b in blocks:
        G[i : i + len(b), i : i + len(b)] = b
        i += len(b)
    return np.asarray(idx, dtype=int), names, G, np.array(scale)


def mass_diagnostics(
    model: DynamicModel, est: Estimate, S: np.ndarray, cov: np.ndarray
) -> tuple[dict, list]:
    """({name: sd} of the estimated mass properties, weak directions) (result docstring)."""
    idx, names, G, scale = _mass_block(model, est)
    if not names:
        return {}, []
    cov_phys = G @ cov[np.ix_(idx, idx)] @ G.T
    std = dict(zip(names, np.sqrt(np.clip(np.diag(cov_phys), 0, None)).tolist()))
    info = S - _prior_information(model)  # data only
    rest = np.setdiff1d(np.arange(len(S)), idx)
    A, B, C = info[np.ix_(idx, idx)], info[np.ix_(idx, rest)], info[np.ix_(rest, rest)]
    marginal = A - B @ np.linalg.solve(C, B.T)  # the other globals eliminated
    Gi = np.linalg.inv(G) * scale[None, :]  # scaled physical quantities -> parameters
    scaled = Gi.T @ marginal @ Gi
    eig, vec = np.linalg.eigh(0.5 * (scaled + scaled.T))
    weak = []
    for lam, v in zip(eig, vec.T):
        sd = 1.0 / np.sqrt(lam) if lam > 0 else np.inf
        if sd > WEAK_SD:
            parts = {n: float(c) for n, c in zip(names, v) if abs(c) > 0.3}
            weak.append({"sd": float(sd), "components": parts})
    return std, weak


def _prior_information(model: DynamicModel) -> np.ndarray:
    ng, sl = model.layout.n_globals, model.layout.global_slices()
    out = np.zeros((ng, ng))
    for name, sd in model.prior_sds().items():
        idx = np.arange(sl[name].start, sl[name].stop)
        out[idx, idx] = 1.0 / sd**2
    return out


def _sample_poses(robot: Robot, data: SwingData, states: np.ndarray) -> np.ndarray:
    poses = np.empty((sum(len(r) for r in data.rows), 6))
    for k, rows in enumerate(data.rows):
        x = states[k, : len(rows)]
        poses[rows] = np.column_stack(
            [x[:, :3], robot.orientation.from_matrix(quaternion_matrix(x[:, :7]))]
        )
    return poses


def _result(model: DynamicModel, out: SolveResult, iterations: int, start: Start,
            elapsed: float) -> DynamicCalibrationResult:  # fmt: skip
    est, lay = out.estimate, model.layout
    S = solver.reduced_information(out.ne)
    cov, sv, rank = _covariance(S)
    l0_std = np.sqrt(np.clip(np.diag(cov)[lay.global_slices()["l0"]], 0, None))
    adequacy = validation.adequacy(model, out.lin, start)
    ok, fallback, reason, status = verdict(out.converged, out.status, adequacy, start)
    if rank < lay.n_globals:
        status += f"; globals not all observable (rank {rank} of {lay.n_globals})"
    predicted, states, _ = model.prediction(est)
    modes = validation.segment_modes(model.data, predicted) if model.options.modes else None
    mass_std, weak = mass_diagnostics(model, est, S, cov)
    kin = start.result
    kin_l0 = None if kin is None else np.array(kin.initial_lengths, dtype=float)
    c = len(model.channels)
    return DynamicCalibrationResult(
        ok=ok,
        status=status,
        converged=out.converged,
        iterations=iterations,
        cost=out.cost,
        fallback=fallback,
        fallback_reason=reason,
        initial_lengths=(kin_l0 if fallback else est.l0).copy(),
        initial_lengths_std=np.array(kin.initial_lengths_std) if fallback else l0_std,
        dynamic_lengths=est.l0.copy(),
        dynamic_lengths_std=l0_std,
        kinematic_lengths=kin_l0,
        kinematic_method=start.method,
        sigma0=None if est.sigma0 is None else est.sigma0.copy(),
        segment_length_changes=est.deltas.copy(),
        p_PG=est.p_PG.copy(),
        I_G=est.I_G,
        damping=est.damping,
        estimated=lay.estimate,
        mass_std=mass_std,
        weak_directions=weak,
        covariance=cov,
        global_names=global_names(lay),
        global_singular_values=sv,
        rank=rank,
        adequacy=adequacy,
        modes=modes,
        initial_states=out.lin.x0.copy(),
        poses=_sample_poses(model.robot, model.data, states),
        residuals=out.lin.r.reshape(model.data.n_swings, -1, c),
        channels=model.channels,
        elapsed=elapsed + start.elapsed,
        elapsed_kinematic=start.elapsed,
        n_equations=int(model.data.n_samples.sum()) * c,
        n_unknowns=lay.n_unknowns,
        kinematic=kin,
    )


def global_names(layout: Layout) -> tuple:
    """Names of the global unknowns, in the order of the covariance."""
    n, names = layout.n_cables, [f"l0_{i + 1}" for i in range(layout.n_cables)]
    if layout.has_sigma0:
        names += [f"sigma0_{i + 1}" for i in range(n)]
    if "cog" in layout.estimate:
        names += list(body.COG_NAMES)
    if "inertia" in layout.estimate:
        names += list(body.INERTIA_PARAMETERS)
    if "damping" in layout.estimate:
        names.append("damping")
    return tuple(names)
