"""Direct kinematics over a series of samples (a log), in order and warm-started.

Every sample is solved by the one solver loop (:func:`~cdpr_pin.dk.solver.solve_loop`) from
the previous sample's pose; the checks that do not steer the warm start (near-singular,
consistency, ambiguity) then run vectorized over all samples (:func:`~cdpr_pin.dk.batch.
finish_batch`, the batch's). Around the loop:

* **Segment restarts.** At the first sample of every segment (e.g. a new swing centre after
  the winches moved) the solver restarts from that segment's guess: for logs, the
  geometrico-static equilibrium of the segment's lengths (:func:`segment_guesses`), the pose
  the platform swings about; never the previous segment's last pose.
* **Warm start after a failure.** The warm start is refreshed only by converged, consistent
  samples. A sample that fails from the warm start is retried once from the segment guess.
* **Branch check.** The yaw of every sample must stay within ``branch_window`` (90 deg by
  default; None disables) of the segment guess's yaw: iterates are kept inside that window
  and a solution on its edge is flagged, so a series cannot drift silently to the yaw + 180
  deg branch (lengths + roll/pitch on compact robots).
* Per failed sample the reason is kept (``DKSeriesResult.failures``).

Log input (:class:`cdpr_pin.experiments.logs.MeasurementLog`): lengths are ``l_0 + dl`` with
the initial lengths ``l_0`` (e.g. from calibration, Ch. 3) and the log's ``dl_i`` columns;
absolute swivel angles ``sigma_i`` (or ``sigma_0 + dsigma_i`` given ``initial_swivel``);
``roll``, ``pitch``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.dk import checks
from cdpr_pin.dk.assess import bounds_reason, offset, offset_reason
from cdpr_pin.dk.batch import BatchProblem, finish_batch
from cdpr_pin.dk.options import with_bounds
from cdpr_pin.dk.problem import SENSORS, measurement_arrays
from cdpr_pin.dk.result import DKSeriesResult
from cdpr_pin.dk.solver import DKSolver, rpy_guess, solve_loop
from cdpr_pin.exceptions import CdprError, ConfigurationError
from cdpr_pin.kinematics.orientation import convert_pose

if TYPE_CHECKING:
    from cdpr_pin.dk.problem import DKProblem
    from cdpr_pin.experiments.logs import MeasurementLog
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.reporting import ProgressCallback


__all__ = [
    "direct_kinematics_log",
    "direct_kinematics_series",
    "log_measurements",
    "segment_guesses",
    "segment_starts",
]


def _starts(segment: Any, n_samples: int) -> np.ndarray:
    """Indices of the first sample of every segment (a change of the segment id)."""
    if segment is None:
        return np.array([0] if n_samples else [], int)
    segment = np.asarray(segment)
    if segment.shape != (n_samples,):
        raise ConfigurationError(f"segment: expected shape ({n_samples},), got {segment.shape}")
    return np.flatnonzero(np.r_[True, segment[1:] != segment[:-1]]) if n_samples else segment


def segment_starts(segment: ArrayLike | None, n_samples: int) -> NDArray[np.intp]:
    """Indices of the first sample of every segment (where the id ``segment`` (N,) changes;
    None: one segment)."""
    return _starts(segment, n_samples)


def direct_kinematics_series(
    robot: Robot,
    guess: ArrayLike,
    lengths: ArrayLike | None = None,
    swivel: ArrayLike | None = None,
    roll_pitch: ArrayLike | None = None,
    weights: Mapping[str, Any] | None = None,
    *,
    attitude: ArrayLike | None = None,
    roll_pitch_mode: str = "fixed",
    raise_on_failure: bool = False,
    progress: ProgressCallback | None = None,
    t: ArrayLike | None = None,
    segment: ArrayLike | None = None,
    branch_window: float | None = math.pi / 2,
    **options: Any,
) -> DKSeriesResult:
    """Solve samples (N, n) / (N, 2) / (N, 3) in order, each warm-started from the previous
    pose, with the restarts, retries and branch check of the module doc.

    ``guess``: (6,) the guess of the first sample, or (S, 6) one per segment (robot
    parametrization); ``segment`` (N,): segment ids (restart where the id changes).
    ``progress(done, total, label)`` is called every 5 % of the samples. ``raise_on_failure``
    raises :class:`~cdpr_pin.dk.result.DKError` naming the first failed sample. Other
    arguments as :func:`cdpr_pin.dk.direct_kinematics`.
    """
    n_samples, data = measurement_arrays(
        robot.n_cables, lengths=lengths, swivel=swivel, roll_pitch=roll_pitch, attitude=attitude
    )
    starts = _starts(segment, n_samples)
    guesses = np.asarray(guess, dtype=float)
    if guesses.shape == (6,):
        guesses = np.vstack([guesses[None], np.full((max(len(starts) - 1, 0), 6), np.nan)])
    if guesses.shape != (len(starts), 6):
        raise ConfigurationError(
            f"guess: expected shape (6,) or ({len(starts)}, 6) (one per segment), got "
            f"{guesses.shape}"
        )
    solver = DKSolver(
        robot, sensors=tuple(k for k in SENSORS if k in data), weights=weights,
        roll_pitch_mode=roll_pitch_mode, **options,
    )  # fmt: skip
    template = solver.template
    window = branch_window if 5 in template.unknowns else None
    k_unknowns, m = len(template.unknowns), template.n_measurements
    X, M = np.empty((n_samples, k_unknowns)), np.empty((n_samples, m, k_unknowns + 1))
    G_rpy = np.empty((n_samples, 6))
    iterations, code = np.zeros(n_samples, int), np.zeros(n_samples, int)
    messages, restarts, step = {}, [], max(1, n_samples // 20)
    seg_of = np.searchsorted(starts, np.arange(n_samples), side="right") - 1
    start_set = set(starts.tolist())
    columns = [data.get(name) for name in SENSORS]  # per-sample rows, in template order
    chi2_max = checks.chi2_threshold(m - k_unknowns, solver.opts.consistency_alpha)
    prev = restart = opts = None
    for k in range(n_samples):
        if k in start_set:
            g = guesses[seg_of[k]]
            restart = g if np.all(np.isfinite(g)) else (prev if prev is not None else g)
            prev = restart
            opts = with_bounds(solver.opts, _branch_bounds(robot, restart, window) or ())
            restarts.append(k)
        problem = template.with_measurements(*(None if c is None else c[k] for c in columns))
        out = _solve(robot, problem, prev, opts)
        if out[-1] is not None and prev is not restart:  # retry from the segment's guess
            retry = _solve(robot, problem, restart, opts)
            if retry[-1] is None:
                out = retry
                restarts.append(k)
        x, Mk, it, g_rpy, zeta, reason = out
        X[k], M[k], iterations[k], G_rpy[k] = x, Mk, it, g_rpy
        if reason is not None:
            code[k], messages[k] = 1, reason
        elif float(Mk[:, -1].dot(Mk[:, -1])) <= chi2_max:  # consistent: a good warm start
            prev = zeta
        if progress is not None and ((k + 1) % step == 0 or k + 1 == n_samples):
            progress(k + 1, n_samples, "direct kinematics")
    bp = BatchProblem(robot, template, data)
    guesses_robot = G_rpy
    if robot.orientation.name != "rpy":
        guesses_robot = convert_pose(G_rpy, "rpy", robot.orientation, G_rpy)
    result = finish_batch(
        robot, bp, X, M, iterations, code, guesses_robot, G_rpy, solver.opts,
        messages=messages, t=t, restarts=restarts,
    )  # fmt: skip
    if raise_on_failure:
        result.raise_if_failed()
    return result


def _solve(robot: Robot, problem: DKProblem, guess: Any, opts: Any) -> tuple:
    """One sample: the solver loop from ``guess`` and the checks a warm start depends on
    (within max_offset of the guess, inside the bounds); the others run vectorized after the
    series (:func:`~cdpr_pin.dk.batch.finish_batch`). Returns ``(x, [J_w | r_w + J_w dx],
    iterations, RPY guess, solution in the robot's parametrization, reason or None)``."""
    guess, g = rpy_guess(robot, guess)
    out = solve_loop(problem, [g[i] for i in problem.unknowns], opts)[0]
    x, M, _, dx, it, converged, status = out
    if dx is not None:
        M = M.copy()
        M[:, -1] = M.dot([*dx, 1.0])
    zeta_rpy = problem.pose_list(x)
    reason = None if converged else status
    if converged:
        dp, da = offset(g, zeta_rpy, opts.max_offset[1] if opts.max_offset else math.inf)
        reason = offset_reason(dp, da, opts.max_offset) or bounds_reason(zeta_rpy, opts)
    zeta = np.array(zeta_rpy)
    if robot.orientation.name != "rpy":
        zeta = convert_pose(zeta, "rpy", robot.orientation, guess)
    return x, M, it, g, zeta, reason


def _branch_bounds(robot: Robot, reference: Any, window: Any) -> dict[str, Any] | None:
    """``{"yaw": (psi_ref - window, psi_ref + window)}`` around the RPY yaw of the reference."""
    if window is None or reference is None:
        return None
    psi = float(convert_pose(reference, robot.orientation, "rpy")[5])
    return {"yaw": (psi - window, psi + window)}


def log_measurements(
    log: MeasurementLog,
    initial_lengths: ArrayLike | None = None,
    initial_swivel: ArrayLike | None = None,
    sensors: Sequence[str] | None = None,
) -> dict:
    """Measurement arrays of a :class:`MeasurementLog` (lengths = l_0 + dl, absolute swivel).

    ``sensors`` selects among ("lengths", "swivel", "roll_pitch"); default: all available.
    """
    log_sensors = SENSORS[:3]
    wanted = log_sensors if sensors is None else tuple(sensors)
    bad = sorted(set(wanted) - set(log_sensors))
    if bad:
        raise ConfigurationError(f"sensors: unknown {bad}; use {log_sensors}")
    out = {}
    if "lengths" in wanted and log.length_changes is not None and initial_lengths is not None:
        l0 = np.asarray(initial_lengths, dtype=float)
        if l0.shape != (log.n_cables,):
            raise ConfigurationError(
                f"initial_lengths: expected {log.n_cables} values (the log has "
                f"{log.n_cables} cables), got {l0.size}"
            )
        out["lengths"] = l0 + log.length_changes
    if "swivel" in wanted:
        if log.swivel is not None:
            out["swivel"] = log.swivel
        elif initial_swivel is not None:
            s0 = np.asarray(initial_swivel, dtype=float)
            if s0.shape != (log.n_cables,):
                raise ConfigurationError(
                    f"initial_swivel: expected {log.n_cables} values, got {s0.size}"
                )
            out["swivel"] = s0 + log.swivel_increments
    if "roll_pitch" in wanted and log.roll_pitch is not None:
        out["roll_pitch"] = log.roll_pitch
    missing = sorted(set(wanted) - set(out)) if sensors is not None else []
    if missing:
        raise ConfigurationError(
            f"sensors {missing} not available (lengths need dl_i columns and initial_lengths; "
            "swivel needs sigma_i columns or dsigma_i plus initial_swivel)"
        )
    return out


def segment_guesses(
    robot: Robot,
    log: MeasurementLog,
    lengths: NDArray[np.float64] | None = None,
    guess: ArrayLike | None = None,
) -> np.ndarray:
    """One guess per segment (S, 6): the geometrico-static equilibrium of the segment's first
    lengths (the centre the platform swings about: a stable equilibrium) when lengths are
    measured, else NaN (the series then continues from the last good pose); ``guess``
    (if given) for segment 0."""
    rows = [r[0] for r in log.segments]
    out = np.full((len(rows), 6), np.nan)
    if lengths is not None:
        from cdpr_pin.statics import direct_geometrico_static

        for j, row in enumerate(rows):
            try:
                eq = direct_geometrico_static(robot, lengths[row])
            except CdprError:  # no equilibrium found: continue from the last good pose
                continue
            if eq.converged and eq.stable:  # a swing centre (a cable may push: noisy l0)
                out[j] = eq.zeta
    if guess is not None:
        out[0] = guess
    elif not np.all(np.isfinite(out[0])):
        out[0] = robot.home_pose
    return out


def direct_kinematics_log(
    robot: Robot,
    log: MeasurementLog,
    initial_lengths: ArrayLike | None = None,
    guess: ArrayLike | None = None,
    *,
    initial_swivel: ArrayLike | None = None,
    sensors: Sequence[str] | None = None,
    **kwargs: Any,
) -> DKSeriesResult:
    """Poses of every sample of a measurement log: :func:`direct_kinematics_series` restarted
    at every segment from :func:`segment_guesses` (``guess``, default the equilibrium or
    ``robot.home_pose``, for segment 0). Keyword arguments as the series."""
    meas = log_measurements(log, initial_lengths, initial_swivel, sensors)
    if log.n_cables != robot.n_cables:
        raise ConfigurationError(
            f"the log has {log.n_cables} cables, the robot {robot.name!r} {robot.n_cables}"
        )
    guesses = segment_guesses(robot, log, meas.get("lengths"), guess)
    return direct_kinematics_series(robot, guesses, **meas, t=log.t, segment=log.segment, **kwargs)
