"""Data-driven initial guess of the globals and poses (the nominal home pose is one
candidate among many, never the only one).

A hanging UACDPR is below its pulleys. Candidate first-row poses: the platform level with
roll/pitch of the first inclinometer reading, yaw from a short list, its reference point
below the centroid of the pulley points at drops log-spaced from 5 % to 300 % of the pulley
span, and offset by 0 or +-20 % of the span in x and y; plus the robot's home pose, the pose
of the given ``initial_lengths`` and, for ``l_i`` logs, of the first readings. A candidate
pose zeta_c gives ``l0 = l(zeta_c)`` and, with incremental encoders,
``sigma0 = sigma(zeta_c) - dsigma_0``.

* Stage 1 screens every candidate in ONE batched pose solve: the candidate globals are
  folded into the readings of a few rows spread over the log (absolute lengths
  ``l0_c + dl``, absolute swivel ``sigma0_c + dsigma``), tiled once per candidate, each row
  started at the pose with its lengths (Eq. 2.92 fit) and solved for a few iterations.
* Stage 2 runs the best few candidates to convergence (variable projection) on a larger
  subset of rows and keeps the lowest cost: a short iteration cap picks wrong minima on
  static-hold logs. With a length model looser than SOFT_LENGTH_SD, stage 2 runs twice,
  with the given and with a stiff (SOFT_LENGTH_SD) length model, and the stiff results
  take a few steps on the given one; they win with a 10 % lower cost: each model alone
  reaches the wrong basin on one of the embedded robots (``grab3`` loose, ``offset``
  stiff). All stage-2 runs go in lockstep (:func:`~.varpro.solve_many`, one batched pose
  solve for all); a run that cannot reach 1/DROP_RATIO of the cost of a converged run of
  the same model (its cost minus its Newton decrement) is dropped.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.layout import LOCAL, GlobalLayout
from cdpr_pin.calibration.model import Problem, newton_lengths
from cdpr_pin.calibration.schur import solve_poses
from cdpr_pin.calibration.varpro import DROPPED, solve_many
from cdpr_pin.kinematics.orientation import get as get_orientation
from cdpr_pin.model.length_fit import fit_controlled

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from cdpr_pin.calibration.data import CalibrationData
    from cdpr_pin.model.robot import Robot

DROPS = np.geomspace(0.05, 3.0, 12)  # [pulley span]
YAWS = (0.0, 0.5 * np.pi, np.pi, -0.5 * np.pi)
OFFSETS = ((0.0, 0.0), (0.2, 0.0), (-0.2, 0.0), (0.0, 0.2), (0.0, -0.2))  # [pulley span]
COARSE_ROWS = 12  # stage 1a: every candidate, a few rows, a few pose iterations
COARSE_ITERATIONS = 4
FINE_CANDIDATES = 24  # stage 1b: the best of 1a on more rows
SCREEN_ROWS = 40
SCREEN_ITERATIONS = 10
REFINE_ROWS = 80  # stage 2: the best KEEP to convergence
REFINE_ITERATIONS = 25
REFINE_DECREMENT = 1e-6  # chi-square (a looser one stops on plateaus of far starts)
GUESS_SEGMENTS = 8  # the guess uses at most this many segments (spread over the log)
FIT_ITERATIONS = 8  # Newton steps that move a start pose to its lengths (Eq. 2.92)
FIT_HALVINGS = 8  # step halvings of the careful length fit (a start pose, not a solution)
KEEP = 3
DROP_RATIO = 2.0  # stage 2 drops a start that cannot reach half a converged start's cost
JUDGE_ITERATIONS = 5  # steps of a stiff-model refinement on the actual length model
STIFF_GAIN = 0.9  # a stiff-model start replaces the given model's only with 10 % less cost
DROP_SPREAD = 0.03  # stage 2 candidates differ by 3 % in mean length
SOFT_LENGTH_SD = 1e-4  # [m] length model of the guess stages
LOG = logging.getLogger("cdpr_pin.calibration")


#: a screened candidate: (profiled cost, first-row pose (6,), globals (G,))
Candidate = tuple[float, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class Guess:
    """Initial globals and poses, and the screening report (cost per candidate)."""

    g: np.ndarray
    poses: np.ndarray
    candidates: int
    best_cost: float  # profiled cost of the chosen candidate on the refinement rows
    refine_rows: int
    elapsed_s: float


def _pose(robot: Robot, xyz: ArrayLike, rp: ArrayLike, yaw: float) -> np.ndarray:
    R = get_orientation("rpy").matrix(np.array([rp[0], rp[1], yaw]))
    return np.r_[xyz, robot.orientation.from_matrix(R)]


def candidate_poses(
    robot: Robot, data: CalibrationData, extra: Sequence[ArrayLike] = ()
) -> np.ndarray:
    """(C, 6) candidate first-row poses (module docstring)."""
    p_WD = robot.pulleys.p_WD
    centre = p_WD.mean(0)
    span = float(np.max(np.linalg.norm(p_WD - centre, axis=1))) or 1.0
    up = -np.asarray(robot.platform.gravity, float)
    up = up / np.linalg.norm(up)
    rp0 = data.roll_pitch[0] if data.roll_pitch is not None else np.zeros(2)
    out = [np.asarray(robot.home_pose, dtype=float)] + [np.asarray(p, float) for p in extra]
    for yaw in YAWS:
        for d in DROPS:
            for ox, oy in OFFSETS:
                xyz = centre - d * span * up + span * np.array([ox, oy, 0.0])
                out.append(_pose(robot, xyz, rp0, yaw))
    return np.array(out)


def pose_for_lengths(robot: Robot, data: CalibrationData, lengths: ArrayLike) -> np.ndarray | None:
    """The first-row pose with the given lengths, from the home pose (None if not found)."""
    start = np.asarray(robot.home_pose, dtype=float).copy()
    if data.roll_pitch is not None and robot.n_free == 2 and set(robot.free) == {3, 4}:
        start[3:5] = data.roll_pitch[0]
    fit = fit_controlled(robot, start[None], np.asarray(lengths, float)[None], max_iter=50)
    return fit.zeta[0] if fit.converged[0] else None


def candidate_globals(problem: Problem, pose: np.ndarray, template: np.ndarray) -> np.ndarray:
    """Globals that make ``pose`` the first row's pose (l0, sigma0); others from template."""
    lay, data = problem.layout, problem.data
    ik = problem.robot.inverse_kinematics_batch(pose[None], check=False)
    values = lay.unpack(template)
    values["l0"] = ik.lengths[0]
    if lay.has("sigma0") and data.swivel_kind == "incremental":
        values["sigma0"] = ik.swivel[0] - data.swivel[0]
    return lay.pack(values)


def spread_rows(data: CalibrationData, count: int) -> np.ndarray:
    """About ``count`` rows spread over the log, at least the first row of every segment."""
    N = data.n_samples
    even = np.linspace(0, N - 1, min(count, N)).astype(int)
    firsts = np.array([np.argmax(data.segment == s) for s in range(data.n_segments)])
    return np.unique(np.concatenate([even, firsts, [0]]))


def many_start_poses(problem: Problem, poses: Sequence[np.ndarray], rows: np.ndarray,
                     gs: Sequence[np.ndarray]) -> list[np.ndarray]:  # fmt: skip
    """Per candidate (pose, g): the poses of ``rows`` at their lengths ``l0 + changes``
    from ``pose`` (module docstring); one batched length fit for all candidates."""
    if not len(gs):
        return []
    lengths = np.concatenate([problem.length_terms(problem.layout.unpack(g), rows) for g in gs])
    start = np.repeat(np.array(poses, dtype=float), len(rows), axis=0)
    fitted = fitted_poses(problem, start, np.tile(rows, len(gs)), lengths)
    return list(fitted.reshape(len(gs), len(rows), 6))


def fitted_poses(problem: Problem, poses: ArrayLike, rows: np.ndarray, lengths: np.ndarray,
                 careful: bool = True) -> np.ndarray:  # fmt: skip
    """``poses`` (k, 6) of data rows ``rows`` moved to the given lengths (k, n) with each
    row's inclinometer roll/pitch: one batched length fit with line search (``careful``,
    the start where it fails), else a few plain Newton steps (the screening)."""
    robot, data = problem.robot, problem.data
    poses = np.array(poses, dtype=float)
    if (
        data.roll_pitch is not None
        and set(robot.free) == {3, 4}
        and robot.orientation.name == "rpy"
    ):
        poses[:, 3:5] = data.roll_pitch[rows]
    if not careful:
        return newton_lengths(robot, poses, lengths, iterations=FIT_ITERATIONS, max_step=0.2)
    finite = np.all(np.isfinite(lengths), axis=1)
    if finite.any():
        fit = fit_controlled(robot, poses[finite], lengths[finite], max_iter=15, max_step=0.2,
                             max_halvings=FIT_HALVINGS)  # fmt: skip
        good = np.all(np.isfinite(fit.zeta), axis=1)
        poses[np.flatnonzero(finite)[good]] = fit.zeta[good]
    return poses


def spread_poses(
    problem: Problem, rows: np.ndarray, sub_poses: np.ndarray, g: np.ndarray
) -> np.ndarray:
    """Poses of every row from the solved poses of ``rows``: the nearest solved row (in time)
    of the same segment, or of any segment if it has none, moved to the row's lengths."""
    data = problem.data
    N = data.n_samples
    start = np.empty((N, 6))
    for s in range(data.n_segments):
        mine = np.flatnonzero(data.segment == s)
        solved = np.flatnonzero(data.segment[rows] == s)
        if not len(solved):
            solved = np.arange(len(rows))
        t_solved = data.t[rows[solved]]
        nearest = np.abs(data.t[mine][:, None] - t_solved[None, :]).argmin(axis=1)
        start[mine] = sub_poses[solved[nearest]]
    lengths = problem.length_terms(problem.layout.unpack(g), np.arange(N))
    return fitted_poses(problem, start, np.arange(N), lengths)


def guess_segments(data: CalibrationData, count: int) -> np.ndarray:
    """Segment 0 and up to ``count - 1`` others spread over the log."""
    S = data.n_segments
    if S <= count:
        return np.arange(S)
    return np.unique(np.round(np.linspace(0, S - 1, count)).astype(int))


def restricted(problem: Problem, segments: np.ndarray) -> tuple[Problem, np.ndarray]:
    """The problem on the rows of ``segments`` only (relabelled 0..k-1, their segment
    changes kept), and those rows' indices: the guess's cost does not grow with S."""
    data, lay = problem.data, problem.layout
    if len(segments) == data.n_segments:
        return problem, np.arange(data.n_samples)
    rows = np.flatnonzero(np.isin(data.segment, segments))
    sub = data.subset(rows)
    relabel = np.full(data.n_segments, -1)
    relabel[segments] = np.arange(len(segments))
    seg_dl = None if data.segment_dl is None else data.segment_dl[segments]
    sub = replace(sub, segment=relabel[sub.segment], segment_dl=seg_dl)
    prior = lay.local_prior
    if lay.local and prior is not None:
        keep = np.asarray(segments[1:]) - 1
        prior = (prior[0][keep], prior[1][keep])
    sub_lay = replace(lay, n_segments=len(segments), local_prior=prior)
    out = Problem(problem.robot, sub, sub_lay, problem.sd, problem.tau_ref, lag0=problem.lag0)
    out.R0 = problem.R0
    return out, rows


def expand_globals(
    problem: Problem, sub: Problem, segments: np.ndarray, g_sub: np.ndarray
) -> np.ndarray:
    """Globals of ``problem`` from those of the restricted problem: the segment changes of
    the other segments at their measured values."""
    lay = problem.layout
    values = sub.layout.unpack(g_sub)
    if lay.local:
        full = np.vstack([np.zeros(problem.data.n_cables), lay.local_prior[0]])
        full[segments] = values[LOCAL]
        values[LOCAL] = full
    return lay.pack(values)


def _folded(problem: Problem, rows: np.ndarray, globals_list: Sequence[np.ndarray]) -> Problem:
    """A problem without globals whose readings hold the candidate globals (stage 1)."""
    data, lay = problem.data, problem.layout
    sub = data.subset(rows)
    C = len(globals_list)
    lengths, swivel = [], []
    for g in globals_list:
        values = lay.unpack(g)
        lengths.append(problem.length_terms(values, rows))
        sw = sub.swivel + (values["sigma0"] if "sigma0" in values else 0.0)
        swivel.append(sw)
    tile = lambda a: None if a is None else np.concatenate([a] * C)  # noqa: E731
    N = len(rows) * C
    tiled = replace(
        sub, t=np.arange(N, dtype=float), segment=np.zeros(N, dtype=int),
        run=np.arange(N), swivel=np.concatenate(swivel), length_changes=np.concatenate(lengths),
        roll_pitch=tile(sub.roll_pitch), yaw=tile(sub.yaw), tensions=tile(sub.tensions),
        valid=tile(sub.valid), length_source="l", segment_dl=None,
    )  # fmt: skip
    held = GlobalLayout((), data.n_cables, held={"l0": np.zeros(data.n_cables)})
    flat = Problem(problem.robot, tiled, held, problem.sd, tau_ref=problem.tau_ref)
    flat.dtau = np.zeros_like(flat.dtau)  # stretch already folded into the lengths
    return flat


def screen(problem: Problem, poses: Sequence[np.ndarray], gs: Sequence[np.ndarray],
           rows: np.ndarray, iterations: int, careful: bool) -> list[Candidate]:  # fmt: skip
    """[(cost, pose, g)] sorted by the profiled cost on ``rows`` after ``iterations`` pose
    iterations of every candidate (one batched solve; ``careful``: start poses by the
    length fit with line search)."""
    flat = _folded(problem, rows, gs)
    tiled_rows = np.tile(rows, len(gs))
    p0 = fitted_poses(problem, np.repeat(np.array(poses), len(rows), axis=0), tiled_rows,
                      flat.data.length_changes, careful=careful)  # fmt: skip
    out = solve_poses(flat, np.zeros(0), p0, iterations=iterations, retract=False)
    total = np.nan_to_num(out.costs.reshape(len(gs), len(rows)).sum(1), nan=np.inf)
    ranked = sorted(zip(total, range(len(gs))), key=lambda c: c[0])
    return [(float(c), poses[j], gs[j]) for c, j in ranked if np.isfinite(c)]


def _candidates(problem: Problem, template: np.ndarray, extra: Sequence[ArrayLike],
                initial_lengths: ArrayLike | None,
                ) -> tuple[list[np.ndarray], list[np.ndarray]]:  # fmt: skip
    """Candidate (poses, globals): the grid of :func:`candidate_poses`, the extra poses and,
    if given, the user's lengths (with the pose that has them)."""
    robot, data, lay = problem.robot, problem.data, problem.layout
    cands = candidate_poses(robot, data, extra)
    ik = robot.inverse_kinematics_batch(cands, check=False)
    poses, gs = [], []
    for k, pose in enumerate(cands):
        values = lay.unpack(template)
        values["l0"] = ik.lengths[k]
        if lay.has("sigma0") and data.swivel_kind == "incremental":
            values["sigma0"] = ik.swivel[k] - data.swivel[0]
        g = lay.pack(values)
        if np.all(np.isfinite(g)):
            poses.append(pose)
            gs.append(g)
    if initial_lengths is not None:
        pose = pose_for_lengths(robot, data, initial_lengths)
        pose = robot.home_pose if pose is None else pose
        values = problem.layout.unpack(candidate_globals(problem, pose, template))
        values["l0"] = np.asarray(initial_lengths, dtype=float)
        poses.append(pose)
        gs.append(problem.layout.pack(values))
    return poses, gs


def diverse(layout: GlobalLayout, ranked: Sequence[Candidate], count: int,
            spread: float = DROP_SPREAD) -> list[Candidate]:  # fmt: skip
    """The best ``count`` candidates whose mean length (the platform's drop, the main
    unknown of a far start) differs by more than ``spread`` (relative) from those kept: the
    best few of a screening often share one wrong basin."""
    out = []
    for c in ranked:
        mean = float(np.mean(layout.unpack(c[2])["l0"]))
        if all(abs(mean - m) > spread * m for m, _ in out):
            out.append((mean, c))
        if len(out) == count:
            break
    return [c for _, c in out]


def soft(problem: Problem, stiff: bool = False) -> Problem:
    """The same problem with a length model no tighter than SOFT_LENGTH_SD (the guess
    stages: a stiff constant-length valley is hard to enter from afar); ``stiff``: exactly
    SOFT_LENGTH_SD (the second refinement of a loose length model, module docstring)."""
    sd = problem.sd.copy()
    rows = problem.rows.lengths
    target = np.maximum(sd[rows], SOFT_LENGTH_SD)
    if stiff:
        target = np.full_like(target, SOFT_LENGTH_SD)
    if np.array_equal(sd[rows], target):
        return problem
    sd[rows] = target
    out = Problem(problem.robot, problem.data, problem.layout, sd, problem.tau_ref,
                  lag0=problem.lag0)  # fmt: skip
    out.R0 = problem.R0
    return out


def _refine(models: Sequence[Problem], judge: Problem, ranked: Sequence[Candidate],
            deadline: float | None) -> list[tuple | None]:  # fmt: skip
    """Stage 2: every candidate of ``ranked`` solved to convergence on each problem of
    ``models`` (the same rows, different length models), then, off ``judge``, a few steps on
    ``judge`` (the common length model), whose cost decides: the best (cost, g, poses) per
    model. All run in lockstep (:func:`~cdpr_pin.calibration.varpro.solve_many`: each as
    alone, one batched pose solve for all)."""
    rows = np.arange(judge.n_samples)
    gs = [c[2] for c in ranked]
    starts = many_start_poses(judge, [c[1] for c in ranked], rows, gs)
    outs = solve_many([m for m in models for _ in ranked], gs * len(models),
                      starts * len(models), max_iterations=REFINE_ITERATIONS,
                      inner_iterations=15, polish=False, deadline=deadline,
                      decrement_tol=REFINE_DECREMENT, drop_ratio=DROP_RATIO)  # fmt: skip
    off = [j for j, o in enumerate(outs) if models[j // len(ranked)] is not judge
           and np.isfinite(o.lin.cost) and o.message != DROPPED]  # fmt: skip
    judged = solve_many(judge, [outs[j].g for j in off], [outs[j].poses for j in off],
                        max_iterations=JUDGE_ITERATIONS, inner_iterations=15, polish=False,
                        deadline=deadline) if off else []  # fmt: skip
    for j, o in zip(off, judged):
        outs[j] = o
    bests: list[tuple | None] = []
    for i, model in enumerate(models):
        best = None  # (cost, g, poses of the refinement rows)
        for (c, _, g), out in zip(ranked, outs[i * len(ranked) : (i + 1) * len(ranked)]):
            LOG.debug("guess candidate (screen cost %.4g): l0 %s -> cost %.6g after %d its "
                      "(%s)", c, np.round(model.layout.unpack(g)["l0"], 4), out.lin.cost,
                      out.iterations, out.message)  # fmt: skip
            if np.isfinite(out.lin.cost) and (best is None or out.lin.cost < best[0]):
                best = (out.lin.cost, out.g, out.poses)
        bests.append(best)
    return bests


def initial_guess(problem: Problem, extra_poses: Sequence[ArrayLike] = (),
                  initial_lengths: ArrayLike | None = None,
                  deadline: float | None = None) -> Guess:  # fmt: skip
    """(g, poses) from the candidate scan (module docstring)."""
    from cdpr_pin.exceptions import ConvergenceError

    t0 = time.perf_counter()
    full_pr = soft(problem)
    segments = guess_segments(problem.data, GUESS_SEGMENTS)
    pr, sub_rows = restricted(full_pr, segments)
    robot, data = pr.robot, pr.data
    template = np.zeros(pr.layout.size)
    poses, gs = _candidates(pr, template, [p for p in extra_poses if p is not None],
                            initial_lengths)  # fmt: skip
    ranked = []
    if gs:
        coarse = screen(pr, poses, gs, spread_rows(data, COARSE_ROWS), COARSE_ITERATIONS, False)
        best = coarse[:FINE_CANDIDATES]
        fine = screen(pr, [c[1] for c in best], [c[2] for c in best],
                      spread_rows(data, SCREEN_ROWS), SCREEN_ITERATIONS, True)  # fmt: skip
        ranked = diverse(pr.layout, fine, KEEP)
        if not any(p is poses[0] for _, p, _ in ranked):  # the nominal home pose, too
            ranked.append((np.nan, poses[0], gs[0]))
    if initial_lengths is not None:  # the user's guess is always refined
        ranked.append((np.nan, poses[-1], gs[-1]))
    if not ranked:
        raise ConvergenceError(
            "no candidate pose gives finite residuals: is this log from this robot (pulley "
            "positions, units)?"
        )
    LOG.debug("guess: screened %d candidates in %.3f s", len(gs), time.perf_counter() - t0)
    rows = spread_rows(data, REFINE_ROWS)
    sub = Problem(robot, data.subset(rows), pr.layout, pr.sd, pr.tau_ref, lag0=pr.lag0)
    sub.R0 = pr.R0
    stiff = soft(sub, stiff=True)
    best, *other = _refine([sub] + ([stiff] if stiff is not sub else []), sub, ranked, deadline)
    if other and other[0] is not None and (best is None or other[0][0] < STIFF_GAIN * best[0]):
        best = other[0]
    if best is None:
        raise ConvergenceError("every candidate start diverged on the refinement rows")
    cost, g_sub, sub_poses = best
    g = expand_globals(full_pr, pr, segments, g_sub)
    start = spread_poses(full_pr, sub_rows[rows], sub_poses, g)
    full = solve_poses(full_pr, g, start, iterations=40)
    LOG.debug("guess: l0 %s, full poses cost %.6g (%d not settled)",
              np.round(full_pr.layout.unpack(g)["l0"], 4), full.costs.sum(),
              int((~full.stationary).sum()))  # fmt: skip
    return Guess(g, full.poses, len(gs), float(cost), len(rows), time.perf_counter() - t0)
