"""The maximum-likelihood calibration pipeline (issue 16): guess, solve, re-estimate the
noise, check, report.

1. :func:`~.data.build_data`: per-row arrays of the log (static holds, drifting lengths,
   missing readings, slack cables); :func:`~.options.make_layout`: the globals (l0, sigma0
   and the nuisances switched on); :func:`~.options.start_sd`: the sensor model's sd's.
2. :func:`~.screening.initial_guess`: data-driven candidates, batched screening.
3. Rounds of :func:`~.varpro.solve` and :func:`~.noise.reestimate` until the sd's settle.
4. :func:`~.consistency.check`; a clearly faulty channel is excluded (or outliers masked)
   and the data refitted, the result stays flagged.
5. :func:`~.uncertainty.covariances`, :func:`~.observability.observability`, the result.

Fast failure: a log that fits no candidate pose of this robot (implausible misfit, e.g. a
log of another robot or in the wrong units) stops after the guess; globals leaving their
plausible range stop the solve; every step honours the time budget.
"""

from __future__ import annotations

import logging
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from threadpoolctl import threadpool_limits

from cdpr_pin.calibration import noise as noise_mod
from cdpr_pin.calibration.consistency import SD_RATIO_MAX, CalibrationWarning, Consistency, check
from cdpr_pin.calibration.data import build_data, n_cables_check
from cdpr_pin.calibration.hold_finder import resolve as resolve_holds
from cdpr_pin.calibration.hold_finder import restore as restore_holds
from cdpr_pin.calibration.layout import LOCAL, UNITS, GlobalLayout
from cdpr_pin.calibration.model import Problem
from cdpr_pin.calibration.observability import observability
from cdpr_pin.calibration.options import CalibrationOptions, make_layout, start_sd
from cdpr_pin.calibration.result import CalibrationResult, ChannelNoise, Estimate, Timings
from cdpr_pin.calibration.screening import Guess, initial_guess, pose_for_lengths
from cdpr_pin.calibration.sensors import SensorModel
from cdpr_pin.calibration.static_holds import check_tension_offsets, use_equilibrium
from cdpr_pin.calibration.static_holds import detect as detect_holds
from cdpr_pin.calibration.systematic import systematic_covariance, with_systematic
from cdpr_pin.calibration.uncertainty import covariances, effective_sample_size
from cdpr_pin.calibration.varpro import SolveOutcome, solve
from cdpr_pin.experiments.log_checks import LENGTH_FACTOR, robot_size
from cdpr_pin.kinematics.spatial import wrap_angle

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from cdpr_pin.experiments.logs import MeasurementLog
    from cdpr_pin.model.robot import Robot

IMPLAUSIBLE_CHI2_PER_ROW = 1e4  # after the guess: residuals 100 sd on average
#: homotopy: a length model tighter than this is first solved at this sd (the curved valley
#: of a stiff constant-length model is hard to enter from afar; same minimizer at the end)
HOMOTOPY_LENGTH_SD = 1e-4
#: chi2/dof after the first solve beyond which the noise is not re-estimated: residuals five
#: times the sensor sd's on average, which the consistency check rejects anyway
GROSS_CHI2_RATIO = SD_RATIO_MAX**2
LOG = logging.getLogger("cdpr_pin.calibration")
#: ``plausible(g)``: None, or why the globals ``g`` are implausible
Plausible = Callable[[np.ndarray], str | None]
Progress = Callable[[int, float], None]


@dataclass
class _State:
    """Mutable state of one run (internal)."""

    problem: Problem
    g: np.ndarray
    poses: np.ndarray
    floor: np.ndarray
    estimate: np.ndarray
    nominal: np.ndarray
    dl_sd: np.ndarray | None
    dl_nominal: np.ndarray | None
    dl_floor: np.ndarray | None
    dl_estimate: np.ndarray | None
    iterations: int = 0
    outcome: object = None
    update: object = None
    static_holds: bool = False  # add the systematic covariance (.systematic)


def plausibility(robot: Robot, layout: GlobalLayout) -> Plausible:
    """``plausible(g)``: a reason when l0 leaves (0, LENGTH_FACTOR x robot size)."""
    bound = LENGTH_FACTOR * robot_size(robot)
    sl = layout.slices()["l0"]

    def plausible(g: np.ndarray) -> str | None:
        l0 = g[sl]
        if np.all((l0 > 0) & (l0 < bound)):
            return None
        return (
            f"diverging: l0 = {np.round(l0, 3).tolist()} m left the plausible range (0, "
            f"{bound:.3g}) m of robot {robot.name!r}: a log of another robot or units?"
        )

    return plausible


def _dl_model(
    layout: GlobalLayout, sensors: SensorModel, n: int
) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None, np.ndarray | None]:
    if not (layout.local and layout.local_prior is not None):
        return (None,) * 4
    chans = [sensors.channel("length_changes", f"dl_{i + 1}") for i in range(n)]
    sd = layout.local_prior[1][0].copy()
    nominal = np.array([c.sd for c in chans])
    floor = np.array([c.floor for c in chans])
    est = np.array([c.estimate for c in chans]) & np.isfinite(sd)
    return sd, nominal, floor, est


def _with_dl_sd(layout: GlobalLayout, sd: ArrayLike) -> GlobalLayout:
    mean, old = layout.local_prior
    new = np.where(np.isfinite(old), np.broadcast_to(sd, old.shape), old)
    return replace(layout, local_prior=(mean, new))


def _setup(robot: Robot, log: MeasurementLog, swivel: str | None, use_inclinometer: bool,
           sensors: SensorModel, opts: CalibrationOptions,
           exclude: Sequence[str]) -> tuple[Any, ...]:  # fmt: skip
    statics = use_equilibrium(log, opts.statics)
    data = build_data(log, swivel, sensors, statics, exclude, use_inclinometer)
    n_cables_check(data, robot)
    layout = make_layout(robot, data, sensors, replace(opts, exclude=tuple(exclude),
                                                       statics=statics))  # fmt: skip
    sd, floor, est = start_sd(data, sensors)
    if opts.noise == "fixed":
        est = np.zeros_like(est)
    problem = Problem(robot, data, layout, sd, mount0=sensors.mount, lag0=sensors.lag)
    dl = _dl_model(layout, sensors, data.n_cables)
    dl_est = None if dl[3] is None else (dl[3] & (opts.noise != "fixed"))
    return problem, floor, est, sd.copy(), dl[0], dl[1], dl[2], dl_est


def _solve(state: _State, opts: CalibrationOptions, deadline: float | None,
           plausible: Plausible | None, progress: Progress | None,
           polish: bool) -> None:  # fmt: skip
    pr = state.problem
    state.outcome = None  # its linearization is not needed any more (memory, issue 12)
    out = solve(pr, state.g, state.poses, max_iterations=opts.max_iterations, deadline=deadline,
                plausible=plausible, callback=progress, polish=polish)  # fmt: skip
    state.g, state.poses, state.outcome = out.g, out.poses, out
    state.iterations += out.iterations
    LOG.debug(
        "solve: %d iterations, cost %.6g, %s; l0 %s",
        out.iterations,
        out.lin.cost,
        out.message,
        np.round(pr.layout.unpack(out.g)["l0"], 5),
    )


def _fit(state: _State, opts: CalibrationOptions, deadline: float | None,
         plausible: Plausible | None, progress: Progress | None) -> None:  # fmt: skip
    """Rounds of solve / noise re-estimation (module docstring, step 3); the neighbour
    restarts of the poses (polish) run in the first and the last solve."""
    pr = state.problem
    groups = noise_mod.default_groups(pr.data.names, pr.rows.groups())
    any_est = bool(np.any(state.estimate)) or bool(np.any(state.dl_estimate))
    rounds = noise_mod.MAX_ROUNDS if any_est else 1
    lengths = pr.rows.lengths
    final = pr.sd.copy()
    if np.any(final[lengths] < HOMOTOPY_LENGTH_SD):
        pr.sd[lengths] = np.maximum(final[lengths], HOMOTOPY_LENGTH_SD)
        _solve(state, opts, deadline, plausible, progress, polish=True)
        pr.sd = final
    _solve(state, opts, deadline, plausible, progress, polish=True)
    gross = _gross_misfit(state)
    for rnd in range(rounds):
        out = state.outcome
        upd = noise_mod.reestimate(out.lin, pr.data.valid, pr.sd, state.floor, state.estimate,
                                   groups, state.dl_sd, state.dl_floor, state.dl_estimate,
                                   pr.data.n_cables, pr.rows.groups(),
                                   SD_RATIO_MAX * state.nominal,
                                   None if state.dl_nominal is None
                                   else SD_RATIO_MAX * state.dl_nominal)  # fmt: skip
        state.update = upd
        if out.failure or not any_est or gross:
            break
        change = max(noise_mod.relative_change(pr.sd, upd.sd),
                     noise_mod.relative_change(state.dl_sd if state.dl_sd is not None else [],
                                               upd.dl_sd))  # fmt: skip
        LOG.debug("noise round %d: change %.3g, sd %s", rnd, change, np.round(upd.sd, 6))
        pr.sd = upd.sd
        if state.dl_sd is not None and len(upd.dl_sd):
            state.dl_sd = upd.dl_sd
            pr.layout = _with_dl_sd(pr.layout, upd.dl_sd)
        if change == 0.0:
            break
        last = change < noise_mod.TOLERANCE or rnd == rounds - 1
        del out  # the previous linearization (memory, issue 12)
        _solve(state, opts, deadline, plausible, progress, polish=last)
        if last:
            break


def _gross_misfit(state: _State) -> bool:
    """chi2/dof at the sensor model's sd beyond GROSS_CHI2_RATIO: no re-estimation (the
    consistency check rejects these data whatever the sd's; fast failure)."""
    from cdpr_pin.calibration.uncertainty import degrees_of_freedom

    lin = state.outcome.lin
    dof = degrees_of_freedom(lin, state.problem.data.valid)
    ratio = 2.0 * lin.cost / max(dof, 1.0)
    if ratio > GROSS_CHI2_RATIO:
        LOG.debug("gross misfit chi2/dof = %.3g: noise kept at the sensor model", ratio)
    return ratio > GROSS_CHI2_RATIO


def _consistency(state: _State) -> Consistency:
    pr, lin = state.problem, state.outcome.lin
    from cdpr_pin.calibration.uncertainty import degrees_of_freedom

    dof = degrees_of_freedom(lin, pr.data.valid)
    return check(lin, pr.data.valid, list(pr.data.names), pr.rows.groups(), pr.sd,
                 state.nominal, dof, state.dl_sd, state.dl_nominal, state.floor,
                 state.dl_floor, pr.data.segment)  # fmt: skip


def _transfer(old: _State, new: _State) -> None:
    """Warm start ``new`` from ``old`` (globals by name, poses, noise)."""
    values = old.problem.layout.unpack(old.g)
    lay = new.problem.layout
    start = lay.unpack(np.zeros(lay.size))
    for name in lay.slices():
        if name in values and np.shape(values[name]) == np.shape(start[name]):
            start[name] = values[name]
    new.g = lay.pack(start)
    new.poses = old.poses.copy()
    if old.problem.data.names == new.problem.data.names:
        new.problem.sd = old.problem.sd.copy()


def calibrate_ml(robot: Robot, log: MeasurementLog, method: str, swivel: str | None = None,
                 use_inclinometer: bool = True, sensors: SensorModel | None = None,
                 options: CalibrationOptions | None = None,
                 initial_lengths: ArrayLike | None = None,
                 progress: Progress | None = None) -> CalibrationResult:  # fmt: skip
    """The pipeline of the module docstring; see :func:`cdpr_pin.calibration.calibrate`.

    BLAS is held to one thread (threadpoolctl): every dense solve is a batch of 6 x 6 pose
    blocks or one G x G reduced system, where threads only cost (issue 12)."""
    with threadpool_limits(limits=1, user_api="blas"):
        return _calibrate_ml(robot, log, method, swivel, use_inclinometer, sensors, options,
                             initial_lengths, progress)  # fmt: skip


def _calibrate_ml(robot: Robot, log: MeasurementLog, method: str, swivel: str | None,
                  use_inclinometer: bool, sensors: SensorModel | None,
                  options: CalibrationOptions | None, initial_lengths: ArrayLike | None,
                  progress: Progress | None) -> CalibrationResult:  # fmt: skip
    t0 = time.perf_counter()
    sensors = sensors or SensorModel()
    opts = options or CalibrationOptions()
    log, cut, static = resolve_holds(log, opts.holds)  # a continuous log cut into holds
    if cut.applied and initial_lengths is not None:
        initial_lengths = np.asarray(initial_lengths, dtype=float) - cut.length_shift
    # once: the equilibrium default and the systematic covariance (the finder's holds count)
    holds = replace(detect_holds(log), static=static)
    if opts.statics is None:
        opts = replace(opts, statics=holds.equilibrium)
    deadline = time.monotonic() + opts.time_budget
    state = _State(*_new_state(robot, log, swivel, use_inclinometer, sensors, opts, opts.exclude))
    state.static_holds = holds.static
    pr = state.problem
    plausible = plausibility(robot, pr.layout)
    extra = []
    if pr.data.first_lengths is not None:
        extra.append(pose_for_lengths(robot, pr.data, pr.data.first_lengths))
    guess = initial_guess(pr, extra, initial_lengths, deadline)
    state.g, state.poses = guess.g, guess.poses
    t_guess = time.perf_counter() - t0
    rows = float(np.sum(pr.data.valid))
    if 2.0 * guess.best_cost / max(guess.refine_rows * pr.m, 1) > IMPLAUSIBLE_CHI2_PER_ROW:
        return restore_holds(_implausible(method, state, guess, rows, t0, t_guess), cut)
    _fit(state, opts, deadline, plausible, progress)
    cons = _consistency(state)
    excluded, notes = list(opts.exclude), []
    if not cons.consistent and opts.auto_exclude and not state.outcome.failure:
        state, cons, excluded, notes = _refit_without_faults(
            robot, log, swivel, use_inclinometer, sensors, opts, state, cons, deadline,
            plausible, progress)  # fmt: skip
    t_solve = time.perf_counter() - t0 - t_guess
    result = _result(method, state, cons, excluded, notes, t0, t_guess, t_solve, opts)
    return restore_holds(result, cut)


def _new_state(robot: Robot, log: MeasurementLog, swivel: str | None, use_inclinometer: bool,
               sensors: SensorModel, opts: CalibrationOptions,
               exclude: Sequence[str]) -> tuple[Any, ...]:  # fmt: skip
    problem, floor, est, nominal, dl_sd, dl_nom, dl_floor, dl_est = _setup(
        robot, log, swivel, use_inclinometer, sensors, opts, exclude)  # fmt: skip
    g0 = np.zeros(problem.layout.size)
    return (problem, g0, None, floor, est, nominal, dl_sd, dl_nom, dl_floor, dl_est)


def _refit_without_faults(robot: Robot, log: MeasurementLog, swivel: str | None,
                          use_incl: bool, sensors: SensorModel, opts: CalibrationOptions,
                          state: _State, cons: Consistency, deadline: float | None,
                          plausible: Plausible | None, progress: Progress | None,
                          ) -> tuple[_State, Consistency, list[str], list[str]]:  # fmt: skip
    """Exclude the clearly faulty channels and mask the outliers, refit (warm start)."""
    excluded = list(opts.exclude) + [c for c in cons.faulty if c not in opts.exclude]
    new = _State(*_new_state(robot, log, swivel, use_incl, sensors, opts, excluded))
    valid = new.problem.data.valid.copy()
    outliers = cons.outlier_rows
    faulty_rows = [new.problem.data.names.index(c) for c in cons.faulty
                   if c in new.problem.data.names]  # fmt: skip
    if len(outliers):
        keep = ~np.isin(outliers[:, 1], faulty_rows)
        valid[outliers[keep, 0], outliers[keep, 1]] = False
    if not cons.faulty and not len(outliers):
        return state, cons, list(opts.exclude), []
    new.problem.data = new.problem.data.with_valid(valid)
    new.static_holds = state.static_holds
    _transfer(state, new)
    notes = []
    if cons.faulty:
        notes.append("re-estimated without " + ", ".join(cons.faulty))
    if len(outliers):
        notes.append(f"{len(outliers)} outlier readings masked")
    _fit(new, opts, deadline, plausible, progress)
    new.iterations += state.iterations
    after = _consistency(new)
    notes.append("then " + ("consistent" if after.consistent else "; ".join(after.reasons[:2])))
    flagged = replace(cons, faulty=cons.faulty, reasons=cons.reasons)
    return new, flagged, excluded, notes


def _implausible(method: str, state: _State, guess: Guess, rows: float, t0: float,
                 t_guess: float) -> CalibrationResult:  # fmt: skip
    """A result without solve: the log does not fit this robot (fast failure)."""
    pr = state.problem
    chi2 = 2.0 * guess.best_cost / max(guess.refine_rows * pr.m, 1)
    status = (f"the log does not fit robot {pr.robot.name!r}: the best of {guess.candidates} "
              f"candidate starts leaves residuals of {np.sqrt(chi2):.3g} sd per reading (wrong "
              "robot, units or channels?)")  # fmt: skip
    warnings.warn(status, CalibrationWarning, stacklevel=5)
    state.outcome = solve(pr, state.g, state.poses, max_iterations=1)
    cons = _consistency(state)
    cons = replace(cons, consistent=False, reasons=(status, *cons.reasons))
    return _result(method, state, cons, [], [status], t0, t_guess, 0.0, None, ok=False)


def _noise_report(state: _State) -> tuple[ChannelNoise, ...]:
    pr, upd = state.problem, state.update
    groups = pr.rows.groups()
    out = []
    for j, name in enumerate(pr.data.names):
        if not np.any(pr.data.valid[:, j]):
            continue
        out.append(ChannelNoise(name, str(groups[j]), float(state.nominal[j]), float(pr.sd[j]),
                                bool(state.estimate[j] and upd.estimable[j]),
                                bool(upd.estimable[j]), float(upd.redundancy[j])))  # fmt: skip
    if state.dl_sd is not None:
        for i in range(len(state.dl_sd)):
            est = bool(len(upd.dl_estimable) and upd.dl_estimable[i])
            red = float(upd.dl_redundancy[i]) if len(upd.dl_redundancy) else 0.0
            out.append(ChannelNoise(f"dl_{i + 1}", "length_changes", float(state.dl_nominal[i]),
                                    float(state.dl_sd[i]), est and bool(state.dl_estimate[i]),
                                    est, red))  # fmt: skip
    return tuple(out)


def _result(method: str, state: _State, cons: Consistency, excluded: Sequence[str],
            notes: Sequence[str], t0: float, t_guess: float, t_solve: float,
            opts: CalibrationOptions | None,
            ok: bool | None = None) -> CalibrationResult:  # fmt: skip
    t1 = time.perf_counter()
    pr, out = state.problem, state.outcome
    lin, lay = out.lin, pr.layout
    cov = covariances(lin, pr.data, pr.data.valid, None if opts is None else opts.blocks)
    if state.static_holds:
        cov = with_systematic(cov, systematic_covariance(pr, lin))
    obs = observability(lay, lin.S)
    values = lay.unpack(state.g)
    for name in ("sigma0", "yaw_offset"):  # angles: report on (-pi, pi]
        if name in values:
            values[name] = wrap_angle(values[name])
    sl = lay.slices()
    std = cov.std("reported")
    l0s = sl["l0"]
    variants = {k: cov.std(k)[l0s] for k in ("naive", "scaled", "sandwich", "jackknife",
                                              "cluster", "reported")}  # fmt: skip
    nuis = {}
    for b in lay.blocks:
        if b.name in ("l0", "sigma0"):
            continue
        scale, unit = UNITS[b.name]
        nuis[b.name] = Estimate(b.name, values[b.name], std[sl[b.name]], unit, scale, b.labels)
    seg = values[LOCAL] if lay.local else _measured_changes(pr)
    offsets = sl.get("tension_offsets")
    if offsets is not None:
        cons = check_tension_offsets(cons, values["tension_offsets"], std[offsets])
    status, warn = _status(out, cons, notes)
    is_ok = out.converged and cons.consistent and ok is not False
    for text in warn:
        warnings.warn(text, CalibrationWarning, stacklevel=5)
    n_rows = int(np.sum(pr.data.valid)) + len(lin.prior[0])
    timings = Timings(time.perf_counter() - t0, t_guess, t_solve, time.perf_counter() - t1)
    has_s0 = "sigma0" in sl
    return CalibrationResult(
        method=method, ok=bool(is_ok), status=status if not is_ok else "converged",
        converged=bool(out.converged), iterations=int(state.iterations), message=out.message,
        initial_lengths=values["l0"].copy(), std=std[l0s].copy(), std_variants=variants,
        covariance=cov.reported, global_names=tuple(lay.names()),
        sigma0=values["sigma0"].copy() if has_s0 else None,
        sigma0_std=std[sl["sigma0"]].copy() if has_s0 else None,
        nuisances=nuis, noise=_noise_report(state), observability=obs, consistency=cons,
        timings=timings, poses=state.poses, segment_length_changes=seg, cost=float(lin.cost),
        n_equations=n_rows, n_unknowns=6 * pr.n_samples + lay.size,
        n_eff=effective_sample_size(cov, pr.n_samples)[l0s], blocks=cov.n_blocks,
        block_kind=cov.block_kind, excluded=tuple(excluded), warnings=tuple(warn),
        extra={"sandwich_block_s": cov.sandwich_block_s, "chi2": cov.chi2, "dof": cov.dof,
               "sensor_sd": dict(zip(pr.data.names, pr.sd.tolist())), "notes": list(notes),
               "costs": list(out.costs)},
    )  # fmt: skip


def _measured_changes(pr: Problem) -> np.ndarray:
    data = pr.data
    if data.segment_dl is not None:
        return data.segment_dl.copy()
    return np.zeros((max(data.n_segments, 1), data.n_cables))


def _status(out: SolveOutcome, cons: Consistency, notes: Sequence[str]) -> tuple[str, list[str]]:
    parts, warn = [], []
    if not out.converged:
        parts.append(f"not converged: {out.message}")
    if not cons.consistent:
        text = "data inconsistent with the model: " + "; ".join(cons.reasons[:3])
        if cons.flagged:
            text += "; flagged channels: " + ", ".join(cons.flagged)
        if notes:
            text += " (" + "; ".join(notes) + ")"
        parts.append(text)
        warn.append(text)
    return "; ".join(parts) if parts else "converged", warn
