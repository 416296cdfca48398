"""Direct kinematics over many samples: warm-started series (logs) and a vectorized batch.

* :func:`direct_kinematics_series` / :func:`direct_kinematics_log`: samples solved in order,
  each warm-started from the previous converged pose (the solver of :mod:`cdpr_pin.dk`).
  A sample that fails is flagged and the next one restarts from the last converged pose.
* :func:`direct_kinematics_batch`: independent samples, all Gauss-Newton / Levenberg-Marquardt
  iterations at once with :meth:`Robot.kinematics_batch` (closed forms, Eqs. 2.34, 2.46),
  each sample with its own damping and convergence flag; for throughput.

Log input (:class:`cdpr_pin.experiments.logs.MeasurementLog`): lengths are ``l_0 + dl``
with the initial lengths ``l_0`` (e.g. from calibration, Ch. 3) and the log's ``dl_i``
columns; absolute swivel angles ``sigma_i`` (or ``sigma_0 + dsigma_i`` given
``initial_swivel``); ``roll``, ``pitch``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdpr_pin.dk.problem import CONTROLLED_RPY, SENSORS, DKProblem
from cdpr_pin.dk.solver import (
    SolverOptions,
    _problem,
    _solve_one,
    guess_to_rpy,
    raise_if_failed,
    rpy_to_robot,
)
from cdpr_pin.exceptions import ConfigurationError, ConvergenceError, SingularPoseError
from cdpr_pin.kinematics.cables import SINGULAR_TOL
from cdpr_pin.kinematics.fast import LeanKinematics
from cdpr_pin.kinematics.orientation import get as get_orientation
from cdpr_pin.kinematics.spatial import wrap_angle

__all__ = [
    "DKSeriesResult",
    "direct_kinematics_batch",
    "direct_kinematics_log",
    "direct_kinematics_series",
    "log_measurements",
]

_RPY = get_orientation("rpy")


@dataclass(frozen=True)
class DKSeriesResult:
    """Per-sample DK results, arrays with one row per sample (N)."""

    zeta: np.ndarray  # (N, 6) robot parametrization
    zeta_rpy: np.ndarray  # (N, 6)
    converged: np.ndarray  # (N,) bool
    iterations: np.ndarray  # (N,) int
    residual: np.ndarray  # (N, m) unweighted [m, rad]
    residual_norm: np.ndarray  # (N,) 2-norm of the weighted residual
    condition: np.ndarray  # (N,)
    singular: np.ndarray  # (N,) bool
    sensors: tuple[str, ...]
    t: np.ndarray | None = None  # (N,) [s] for logs

    @property
    def ok(self) -> np.ndarray:
        return self.converged & ~self.singular

    @property
    def n_failed(self) -> int:
        return int(np.count_nonzero(~self.ok))


def _series_inputs(n_samples, n_cables, **arrays) -> dict:
    out = {}
    for name, arr in arrays.items():
        if arr is None:
            continue
        arr = np.asarray(arr, dtype=float)
        size = 2 if name == "roll_pitch" else n_cables
        if arr.shape != (n_samples, size):
            raise ConfigurationError(
                f"{name}: expected shape ({n_samples}, {size}), got {arr.shape}"
            )
        out[name] = arr
    if not out:
        raise ConfigurationError("no measurements given (lengths, swivel and/or roll_pitch)")
    return out


def _n_samples(**arrays) -> int:
    sizes = {len(np.asarray(a)) for a in arrays.values() if a is not None}
    if not sizes:
        raise ConfigurationError("no measurements given (lengths, swivel and/or roll_pitch)")
    if len(sizes) != 1:
        raise ConfigurationError(f"measurement arrays have different numbers of samples {sizes}")
    return sizes.pop()


def direct_kinematics_series(
    robot,
    guess,
    lengths=None,
    swivel=None,
    roll_pitch=None,
    weights=None,
    *,
    roll_pitch_mode="fixed",
    raise_on_failure=False,
    progress=None,
    t=None,
    **options,
) -> DKSeriesResult:
    """Solve samples (N, n) / (N, 2) in order, each warm-started from the previous pose.

    ``guess`` (6,) is the guess for the first sample (robot parametrization). ``progress`` is
    an optional callable ``progress(done, total, label)`` called every 5 % of the samples.
    Other arguments as :func:`cdpr_pin.dk.direct_kinematics`.
    """
    n_samples = _n_samples(lengths=lengths, swivel=swivel, roll_pitch=roll_pitch)
    data = _series_inputs(
        n_samples, robot.n_cables, lengths=lengths, swivel=swivel, roll_pitch=roll_pitch
    )
    lengths, swivel, roll_pitch = (data.get(k) for k in SENSORS)
    opts, kin = SolverOptions(**options), LeanKinematics(robot)
    prev = np.asarray(guess, dtype=float)
    rows = []
    step = max(1, n_samples // 20)
    for k in range(n_samples):
        sample = [None if a is None else a[k] for a in (lengths, swivel, roll_pitch)]
        problem = _problem(robot, *sample, weights, roll_pitch_mode, kin)  # template reuse
        res = _solve_one(robot, problem, prev, opts)
        if raise_on_failure:
            try:
                raise_if_failed(res)
            except ConvergenceError as exc:
                raise ConvergenceError(f"sample {k}: {exc}", exc.diagnostics) from None
        if res.converged:
            prev = res.zeta
        rows.append(res)
        if progress is not None and ((k + 1) % step == 0 or k + 1 == n_samples):
            progress(k + 1, n_samples, "direct kinematics")
    return DKSeriesResult(
        zeta=np.array([r.zeta for r in rows]),
        zeta_rpy=np.array([r.zeta_rpy for r in rows]),
        converged=np.array([r.converged for r in rows]),
        iterations=np.array([r.iterations for r in rows]),
        residual=np.array([r.residual for r in rows]),
        residual_norm=np.array([r.residual_norm for r in rows]),
        condition=np.array([r.condition for r in rows]),
        singular=np.array([r.singular for r in rows]),
        sensors=rows[0].sensors if rows else (),
        t=None if t is None else np.asarray(t, dtype=float),
    )


def log_measurements(log, initial_lengths=None, initial_swivel=None, sensors=None) -> dict:
    """Measurement arrays of a :class:`MeasurementLog` (lengths = l_0 + dl, absolute swivel).

    ``sensors`` selects among ("lengths", "swivel", "roll_pitch"); default: all available.
    """
    wanted = SENSORS if sensors is None else tuple(sensors)
    bad = sorted(set(wanted) - set(SENSORS))
    if bad:
        raise ConfigurationError(f"sensors: unknown {bad}; use {SENSORS}")
    out = {}
    if "lengths" in wanted and log.length_changes is not None and initial_lengths is not None:
        l0 = np.asarray(initial_lengths, dtype=float)
        if l0.shape != (log.n_cables,):
            raise ConfigurationError(f"initial_lengths: expected {log.n_cables} values")
        out["lengths"] = l0 + log.length_changes
    if "swivel" in wanted:
        if log.swivel is not None:
            out["swivel"] = log.swivel
        elif initial_swivel is not None:
            out["swivel"] = np.asarray(initial_swivel, dtype=float) + log.swivel_increments
    if "roll_pitch" in wanted and log.roll_pitch is not None:
        out["roll_pitch"] = log.roll_pitch
    missing = sorted(set(wanted) - set(out)) if sensors is not None else []
    if missing:
        raise ConfigurationError(
            f"sensors {missing} not available (lengths need dl_i columns and initial_lengths; "
            "swivel needs sigma_i columns or dsigma_i plus initial_swivel)"
        )
    return out


def direct_kinematics_log(
    robot, log, initial_lengths=None, guess=None, *, initial_swivel=None, sensors=None, **kwargs
) -> DKSeriesResult:
    """Poses of every sample of a measurement log, warm-started sample to sample.

    ``guess`` (6,) for the first sample defaults to ``robot.home_pose``; other keyword
    arguments as :func:`direct_kinematics_series`.
    """
    meas = log_measurements(log, initial_lengths, initial_swivel, sensors)
    guess = robot.home_pose if guess is None else guess
    return direct_kinematics_series(robot, guess, **meas, t=log.t, **kwargs)


# -- vectorized batch over independent samples ---------------------------------------------
class _BatchProblem:
    """Stacked weighted residuals of N independent samples (RPY unknowns)."""

    def __init__(self, robot, data: dict, weights, roll_pitch_mode):
        probe = DKProblem(
            robot,
            **{k: v[0] for k, v in data.items()},
            weights=weights,
            roll_pitch_mode=roll_pitch_mode,
        )
        self.robot, self.data, self.probe = robot, data, probe
        self.cols = list(probe.unknowns)
        self.inv_std = probe.inv_std
        self.fixed_tilt = probe.fixed_tilt

    def pose(self, X):
        if not self.fixed_tilt:
            return X
        Z = np.empty((len(X), 6))
        Z[:, CONTROLLED_RPY] = X
        Z[:, 3:5] = self.data["roll_pitch"][self.index]
        return Z

    def evaluate(self, X, index):
        """r, rw (Na, m), J_w (Na, m, k), cost (Na,) at unknowns X of samples ``index``."""
        self.index = index
        Z = self.pose(X)
        eps_robot = (
            Z[:, 3:]
            if self.robot.orientation.name == "rpy"
            else (self.robot.orientation.from_matrix(_RPY.matrix(Z[:, 3:])))
        )
        ik, jac = self.robot.kinematics_batch(np.hstack([Z[:, :3], eps_robot]), check=False)
        D = np.zeros((len(Z), 6, 6))
        D[:, :3, :3] = np.eye(3)
        D[:, 3:, 3:] = _RPY.H(Z[:, 3:])
        res, rows = [], []
        if "lengths" in self.data:
            res.append(ik.lengths - self.data["lengths"][index])
            rows.append(jac.xi_lengths @ D)
        if "swivel" in self.data:
            res.append(wrap_angle(ik.swivel - self.data["swivel"][index]))
            rows.append(jac.xi_swivel @ D)
        if "roll_pitch" in self.data and not self.fixed_tilt:
            res.append(wrap_angle(Z[:, 3:5] - self.data["roll_pitch"][index]))
            rows.append(np.broadcast_to(np.eye(6)[3:5], (len(Z), 2, 6)))
        r = np.concatenate(res, axis=1)
        J = np.concatenate(rows, axis=1)[:, :, self.cols] * self.inv_std[:, None]
        rw = r * self.inv_std
        cost = 0.5 * np.einsum("nm,nm->n", rw, rw)
        g = ik.geometry  # singular poses (as cables.geometry's check): cost inf
        singular = (g.varrho_u.min(1) < SINGULAR_TOL) | ((g.rho_norm < SINGULAR_TOL).any(1))
        return r, rw, J, np.where(np.isfinite(cost) & ~singular, cost, np.inf)


def _solve_batch(A, b):
    """Batched solve of A x = b (Na, k, k), (Na, k); NaN rows where singular."""
    try:
        return np.linalg.solve(A, b[..., None])[..., 0]
    except np.linalg.LinAlgError:
        out = np.full(b.shape, np.nan)
        for i in range(len(A)):
            try:
                out[i] = np.linalg.solve(A[i], b[i])
            except np.linalg.LinAlgError:
                pass
        return out


def _clip_batch(dX, max_step):
    dp = np.linalg.norm(dX[:, :3], axis=1)
    da = np.linalg.norm(dX[:, 3:], axis=1)
    with np.errstate(divide="ignore"):
        scale = np.minimum(1.0, np.minimum(max_step[0] / dp, max_step[1] / da))
    return dX * scale[:, None]


def direct_kinematics_batch(
    robot,
    guesses,
    lengths=None,
    swivel=None,
    roll_pitch=None,
    weights=None,
    *,
    roll_pitch_mode="fixed",
    **options,
) -> DKSeriesResult:
    """Solve N independent samples at once (all iterations vectorized over the samples).

    ``guesses`` (N, 6) or (6,) in the robot's parametrization; measurements (N, n) / (N, 2).
    Same solver, options and flags as :func:`cdpr_pin.dk.direct_kinematics` (stop on the
    Gauss-Newton step size only; ``time_budget`` is not applied to the batch).
    """
    n_samples = _n_samples(lengths=lengths, swivel=swivel, roll_pitch=roll_pitch)
    data = _series_inputs(
        n_samples, robot.n_cables, lengths=lengths, swivel=swivel, roll_pitch=roll_pitch
    )
    lengths, swivel, roll_pitch = (data.get(k) for k in SENSORS)
    opts = SolverOptions(**options)
    guesses = np.broadcast_to(np.asarray(guesses, dtype=float), (n_samples, 6))
    guess_rpy = np.array([guess_to_rpy(robot, g) for g in guesses])
    bp = _BatchProblem(robot, data, weights, roll_pitch_mode)
    X = guess_rpy[:, bp.cols].copy()
    r, rw, J, cost = bp.evaluate(X, np.arange(n_samples))
    if not np.all(np.isfinite(cost)):
        raise SingularPoseError(
            f"singular cable geometry at guesses {np.flatnonzero(~np.isfinite(cost))}"
        )
    lam = np.zeros(n_samples)
    done = np.zeros(n_samples, bool)
    exhausted = np.zeros(n_samples, bool)
    iterations = np.zeros(n_samples, int)
    for _ in range(opts.max_iterations):
        act = np.flatnonzero(~done)
        if act.size == 0:
            break
        iterations[act] += 1
        Ja, rwa = J[act], rw[act]
        A = np.swapaxes(Ja, 1, 2) @ Ja
        g = np.einsum("nmk,nm->nk", Ja, rwa)
        dx_gn = _solve_batch(A, -g)
        small = np.isfinite(dx_gn).all(1) & (np.abs(dx_gn).max(1) <= opts.step_tol)
        fin = act[small]
        X[fin] += dx_gn[small]
        rw[fin] = rwa[small] + np.einsum("nmk,nk->nm", Ja[small], dx_gn[small])
        r[fin] = rw[fin] / bp.inv_std
        done[fin] = True
        keep = ~small
        act, A, g, dx = act[keep], A[keep], g[keep], dx_gn[keep]
        damped = (lam[act] > 0) | ~np.isfinite(dx).all(1)
        if damped.any():
            lam[act[damped]] = np.maximum(lam[act[damped]], 1e-9)
            Ad = A[damped]
            diag = np.einsum("nkk->nk", Ad) + 1e-12 * np.einsum("nkk->nk", Ad).max(1)[:, None]
            Ad = Ad + lam[act[damped], None, None] * (diag[:, :, None] * np.eye(A.shape[1]))
            dx[damped] = _solve_batch(Ad, -g[damped])
        ok_step = np.isfinite(dx).all(1)
        act, dx = act[ok_step], _clip_batch(dx[ok_step], opts.max_step)
        tr, trw, tJ, tcost = bp.evaluate(X[act] + dx, act)
        better = tcost <= cost[act] * (1.0 + 1e-12) + 1e-300
        acc = act[better]
        X[acc] += dx[better]
        r[acc], rw[acc], J[acc], cost[acc] = tr[better], trw[better], tJ[better], tcost[better]
        lam[acc] = np.where(lam[acc] < 1e-7, 0.0, lam[acc] / 10.0)
        rej = act[~better]
        lam[rej] = np.where(lam[rej] > 0, lam[rej] * 10.0, 1e-6)
        exhausted[rej[lam[rej] > 1e16]] = True  # no descent direction: not converged
        done |= exhausted
    converged = done & ~exhausted & np.isfinite(X).all(1)
    if J.shape[1] == J.shape[2]:  # square: a solution has a zero residual (not a local min)
        converged &= np.abs(rw).max(1) <= opts.square_residual_tol
    sv = np.linalg.svd(J, compute_uv=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = np.where(sv[:, -1] > 0, sv[:, 0] / sv[:, -1], np.inf)
    Z = _full_pose(X, data["roll_pitch"]) if bp.fixed_tilt else X
    converged &= _within_offset(guess_rpy, Z, opts.max_offset)
    zeta = np.array([rpy_to_robot(robot, z, g) for z, g in zip(Z, guesses)])
    return DKSeriesResult(
        zeta=zeta,
        zeta_rpy=Z,
        converged=converged,
        iterations=iterations,
        residual=r,
        residual_norm=np.sqrt(np.einsum("nm,nm->n", rw, rw)),
        condition=cond,
        singular=~(cond <= opts.near_singular),
        sensors=bp.probe.sensors,
    )


def _full_pose(X, roll_pitch):
    Z = np.empty((len(X), 6))
    Z[:, CONTROLLED_RPY] = X
    Z[:, 3:5] = roll_pitch
    return Z


def _within_offset(guess_rpy, Z, max_offset):
    """Samples whose solution lies within ``max_offset`` (m, rad) of their guess."""
    if max_offset is None:
        return np.ones(len(Z), bool)
    dp = np.linalg.norm(Z[:, :3] - guess_rpy[:, :3], axis=1)
    M = np.swapaxes(_RPY.matrix(guess_rpy[:, 3:]), 1, 2) @ _RPY.matrix(Z[:, 3:])
    cos_angle = np.clip(0.5 * (np.einsum("nii->n", M) - 1.0), -1.0, 1.0)
    return (dp <= max_offset[0]) & (np.arccos(cos_angle) <= max_offset[1])
