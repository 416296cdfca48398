"""Direct kinematics of N independent samples at once: the steps of
:func:`cdpr_pin.dk.solver.iterate` (Gauss-Newton, convergence relative to the noise, trust
region, bounds, Levenberg-Marquardt after a failed step) and the checks of
:func:`cdpr_pin.dk.solver.finish`, vectorized over the samples (no per-sample Python work);
each sample has its own damping, flags and status.

The rows come from the vectorized numpy reference of the cable model, evaluated in RPY angles
for the unknown columns only (:func:`cdpr_pin.kinematics.closed_forms.pose_rows`):
``xi_l = [t, a' x t]``, ``xi_sigma = [w, a' x w] / (u . varrho)`` (Eqs. 2.34, 2.46) times the
RPY columns of ``D = blockdiag(I, H)`` (Eq. 2.27).
Conditioning: ``std``, the standardized residuals and the weakest direction (the ambiguity
probe, by power iteration) come from ``(J^T J)^-1``; eigenvalues (the condition number) are
computed only for samples flagged by the bound ``cond <= sqrt(tr(A) tr(A^-1))`` or when asked.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.dk import checks, small
from cdpr_pin.dk.assess import confirm, isolate_fault
from cdpr_pin.dk.options import SolverOptions
from cdpr_pin.dk.problem import (
    RPY_NAMES,
    SENSORS,
    DKProblem,
    measurement_arrays,
)
from cdpr_pin.dk.result import DKSeriesResult
from cdpr_pin.exceptions import SingularPoseError
from cdpr_pin.kinematics import cables
from cdpr_pin.kinematics.closed_forms import pose_rows
from cdpr_pin.kinematics.orientation import convert_pose
from cdpr_pin.kinematics.orientation import get as get_orientation
from cdpr_pin.kinematics.spatial import wrap_angle
from cdpr_pin.model.coordinates import condition_number

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


__all__ = ["BatchProblem", "direct_kinematics_batch", "finish_batch"]
_RPY = get_orientation("rpy")
_MOVED = ("direct_kinematics_log", "direct_kinematics_series", "log_measurements")


def __getattr__(name: str) -> Any:
    """The series functions, importable from here as before (their home: dk.series)."""
    if name in _MOVED:
        from cdpr_pin.dk import series

        return getattr(series, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class BatchProblem:
    """Stacked weighted ``[J_w | r_w]`` of N samples of one sensor set (RPY unknowns)."""

    def __init__(self, robot: Robot, template: DKProblem, data: dict) -> None:
        self.template, self.data = template, data
        self.cols = list(template.unknowns)
        self.inv_std = template.inv_std
        pul = robot.pulleys
        self.p_PA, self.pulleys = robot.p_PA, (pul.p_WD, pul.R_WD, pul.radius)
        self.variables = tuple(name for name in SENSORS[:2] if name in data)
        self.fixed = template.fixed
        self.soft = [(b.name, b.rows) for b in template.blocks if b.name not in SENSORS[:2]]

    def sample(self, i: int) -> list:
        """Measurements of sample i in :data:`SENSORS` order (None where not measured)."""
        return [None if name not in self.data else self.data[name][i] for name in SENSORS]

    def rows(self, name: str, index: NDArray[np.intp] | None) -> NDArray[np.float64]:
        """The measurements ``name`` of the samples ``index`` (None: all, no copy)."""
        return self.data[name] if index is None else self.data[name][index]

    def pose(self, X: NDArray[np.float64], index: NDArray[np.intp] | None) -> NDArray[np.float64]:
        """Full RPY poses (Na, 6) of the unknowns X (Na, k) of samples ``index`` (None: all)."""
        if self.fixed is None:
            return X
        Z = np.empty((len(X), 6))
        Z[:, self.cols] = X
        angles = self.rows(self.fixed, index)
        Z[:, 3 : 3 + angles.shape[1]] = angles
        return Z

    def evaluate(
        self, X: NDArray[np.float64], index: NDArray[np.intp], jacobian: bool = True
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(M, cost)``: ``M = [J_w | r_w]`` (Na, m, k + 1) (or ``r_w`` (Na, m) without
        ``jacobian``) and the cost (Na,), inf at singular poses; ``index``: the samples (None:
        all)."""
        Z = self.pose(X, index)
        with np.errstate(divide="ignore", invalid="ignore"):  # singular poses: flagged below
            g, *_, J = pose_rows(Z, self.p_PA, self.pulleys, _RPY, False,
                                 self.variables if jacobian else (), "swivel" in self.data,
                                 self.cols, all_vectors=False)  # fmt: skip
        singular = cables.singular(g, self.pulleys[2]).any(axis=1)
        res, rows = [], [J[name] for name in self.variables if jacobian]
        if "lengths" in self.data:
            res.append(g.lengths - self.rows("lengths", index))
        if "swivel" in self.data:
            res.append(wrap_angle(g.swivel - self.rows("swivel", index)))
        for name, _ in self.soft:
            idx = [3, 4, 5][: self.data[name].shape[1]]
            res.append(wrap_angle(Z[:, idx] - self.rows(name, index)))
        rw = np.concatenate(res, axis=1) * self.inv_std
        cost = 0.5 * np.einsum("nm,nm->n", rw, rw)
        cost = np.where(np.isfinite(cost) & ~singular, cost, np.inf)
        if not jacobian:
            return rw, cost
        k, m = len(self.cols), len(self.inv_std)
        Mt = np.zeros((k + 1, len(Z), m))  # component-major [J_w | r_w], then one transpose
        start = 0
        for block in rows:  # (k, Na, n)
            Mt[:k, :, start : start + block.shape[2]] = block
            start += block.shape[2]
        for name, rows_slice in self.soft:
            for j, i in enumerate([3, 4, 5][: self.data[name].shape[1]]):
                Mt[self.cols.index(i), :, rows_slice.start + j] = 1.0
        Mt[:k] *= self.inv_std
        Mt[k] = rw
        return np.ascontiguousarray(Mt.transpose(1, 2, 0)), cost


def _solve(A: NDArray[np.float64], b: NDArray[np.float64]) -> Any:
    """Batched solve of A x = b (Na, k, k), (Na, k); NaN rows where singular."""
    return small.solve(A, b)


def _clip(dX: NDArray[np.float64], max_step: Any) -> Any:
    dp = np.linalg.norm(dX[:, :3], axis=1)
    da = np.linalg.norm(dX[:, 3:], axis=1)
    with np.errstate(divide="ignore"):
        scale = np.minimum(1.0, np.minimum(max_step[0] / dp, max_step[1] / da))
    return dX * scale[:, None]


def _gram(M: NDArray[np.float64]) -> Any:
    """``G = M^T M`` (Na, k + 1, k + 1)."""
    return np.swapaxes(M, 1, 2) @ M


def _iterate(
    bp: BatchProblem, X: NDArray[np.float64], opts: SolverOptions, n_samples: int
) -> tuple[Any, ...]:
    """The loop of :func:`cdpr_pin.dk.solver.iterate`, vectorized; returns ``(X, M,
    iterations, converged, status codes)`` (codes: :data:`_STATUS`)."""
    M, cost = bp.evaluate(X, None)
    if not np.all(np.isfinite(cost)):
        bad = np.flatnonzero(~np.isfinite(cost))
        raise SingularPoseError(f"singular cable geometry at guesses {bad[:10].tolist()}")
    X0, prev, pressed = X.copy(), np.full(n_samples, np.inf), np.zeros(n_samples, int)
    k = X.shape[1]
    bounds = opts.bound_triples(tuple(bp.cols))
    lam, iterations = np.zeros(n_samples), np.zeros(n_samples, int)
    code = np.full(n_samples, 1)  # 1: no convergence in max_iterations
    done = np.zeros(n_samples, bool)
    diverged = 3.0 * opts.max_offset[0] if opts.max_offset is not None else np.inf
    for _ in range(opts.max_iterations):
        act = np.flatnonzero(~done)
        if act.size == 0:
            break
        every = act.size == n_samples  # all samples active: no fancy-index copies
        iterations[act] += 1
        G = _gram(M if every else M[act])
        A, g = G[:, :k, :k], G[:, :k, k]
        dx = _solve(A, -g)
        finite = np.isfinite(dx).all(1)
        dec2 = np.where(finite, -np.einsum("nk,nk->n", dx, np.where(finite[:, None], g, 0)), np.inf)
        step = np.where(finite, np.abs(np.nan_to_num(dx)).max(1), np.inf)
        small = finite & _converged_step(dec2, cost[act], step, prev[act], opts, M.shape[1] == k)
        fin = act[small]
        if every and small.all():  # the last iteration of a well-posed batch: no copies
            X += dx
            M[:, :, -1] += np.einsum("nmk,nk->nm", M[:, :, :k], dx)  # r_w + J_w dx
            code[:], done[:] = 0, True
            break
        X[fin] += dx[small]
        M[fin, :, -1] += np.einsum("nmk,nk->nm", M[fin, :, :k], dx[small])  # r_w + J_w dx
        code[fin], done[fin] = 0, True
        if small.all():  # the last samples converged: no empty evaluation
            break
        keep = ~small
        act, A, g, dx, dec2 = act[keep], A[keep], g[keep], dx[keep], dec2[keep]
        step = step[keep]
        damped = (lam[act] > 0) | ~np.isfinite(dx).all(1)
        full = ~damped
        if damped.any():
            lam[act[damped]] = np.maximum(lam[act[damped]], 1e-9)
            Ad = A[damped]
            diag = np.einsum("nkk->nk", Ad) + 1e-12 * np.einsum("nkk->nk", Ad).max(1)[:, None]
            Ad = Ad + lam[act[damped], None, None] * (diag[:, :, None] * np.eye(k))
            dx[damped] = _solve(Ad, -g[damped])
        ok_step = np.isfinite(dx).all(1)
        code[act[~ok_step]], done[act[~ok_step]] = 2, True
        act, dec2, step, full = act[ok_step], dec2[ok_step], step[ok_step], full[ok_step]
        clipped = _clip(dx[ok_step], opts.max_step)
        full &= (clipped == dx[ok_step]).all(1)
        dx = clipped
        cut = np.zeros(len(act), bool)
        for i, lo, hi in bounds:
            target = X[act, i] + dx[:, i]
            crossing = (target < lo) | (target > hi)
            cut |= crossing
            dx[:, i] = np.where(crossing, np.clip(target, lo, hi) - X[act, i], dx[:, i])
        full &= ~cut
        pressed[act] = np.where(cut, pressed[act] + 1, 0)
        blocked = (np.abs(dx).max(1) == 0.0) | (pressed[act] > 2)
        code[act[blocked]], done[act[blocked]] = 5, True
        keep = ~blocked
        act, dx, dec2, step, full = act[keep], dx[keep], dec2[keep], step[keep], full[keep]
        every = act.size == n_samples
        tM, tcost = bp.evaluate((X if every else X[act]) + dx, None if every else act)
        better = tcost <= cost[act] * (1.0 + 1e-12) + 1e-300
        acc = act[better]
        prev[acc] = np.where(full[better] & (lam[acc] == 0.0), step[better], np.inf)
        if every and better.all():  # no fancy-index copies
            X += dx
            M, cost = tM, tcost
        else:
            X[acc] += dx[better]
            M[acc], cost[acc] = tM[better], tcost[better]
        lam[acc] = np.where(lam[acc] < 1e-7, 0.0, lam[acc] / 10.0)
        far = acc[np.linalg.norm(X[acc, :3] - X0[acc, :3], axis=1) > diverged]
        code[far], done[far] = 4, True
        rej, rdec = act[~better], dec2[~better]
        lam[rej] = np.where(lam[rej] > 0, lam[rej] * 10.0, 1e-6)
        exhausted = lam[rej] > 1e16
        floor = exhausted & (rdec <= 1e-4)  # at the noise floor: a solution (as iterate)
        code[rej[exhausted]], done[rej[exhausted]] = 3, True
        if floor.any():
            fin, fdx = rej[floor], None
            G = _gram(M[fin])
            fdx = _solve(G[:, :k, :k], -G[:, :k, k])
            X[fin] += fdx
            M[fin, :, -1] += np.einsum("nmk,nk->nm", M[fin, :, :k], fdx)
            code[fin] = 0
    return X, M, iterations, code


def _converged_step(
    dec2: Any, cost: Any, step: Any, prev_step: Any, opts: SolverOptions, square: bool
) -> Any:
    """:func:`cdpr_pin.dk.solver.converged_step`, vectorized (the same rule)."""
    tol2 = opts.tolerance * opts.tolerance
    noise_limited = (2.0 * cost > tol2) | (step <= opts.step_tol)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        quadratic = (step <= 1e-4) & (step <= 0.1 * prev_step)
        quadratic &= step * step * (step / (prev_step * prev_step)) <= opts.step_tol
        q = step / prev_step
        linear_left = (q / (1.0 - q)) ** 2 * dec2 <= tol2
    small = dec2 <= tol2
    return (small & noise_limited) | (quadratic & (small | (square & linear_left)))


_STATUS = {
    1: "no convergence in {max_iterations} iterations",
    2: "linear system not solvable (singular Jacobian)",
    3: "damping exhausted: no descent direction (singular or flat problem)",
    4: "diverging: iterate more than 3 max_offset from the guess",
    5: "stopped at a bound",
}


def _offset_ok(guess_rpy: NDArray[np.float64], Z: NDArray[np.float64], max_offset: Any) -> Any:
    """Samples whose solution lies within ``max_offset`` (m, rad) of their guess."""
    if max_offset is None:
        return np.ones(len(Z), bool)
    from cdpr_pin.kinematics.orientation import get

    rpy = get("rpy")
    dp = np.linalg.norm(Z[:, :3] - guess_rpy[:, :3], axis=1)
    ok = dp <= max_offset[0]
    bound = np.abs(Z[:, 3:] - guess_rpy[:, 3:]).sum(1)  # >= the rotation angle
    check = np.flatnonzero(ok & (bound > max_offset[1]))
    if check.size:
        M = np.swapaxes(rpy.matrix(guess_rpy[check, 3:]), 1, 2) @ rpy.matrix(Z[check, 3:])
        cos_angle = np.clip(0.5 * (np.einsum("nii->n", M) - 1.0), -1.0, 1.0)
        ok[check] = np.arccos(cos_angle) <= max_offset[1]
    return ok


def direct_kinematics_batch(
    robot: Robot,
    guesses: ArrayLike,
    lengths: ArrayLike | None = None,
    swivel: ArrayLike | None = None,
    roll_pitch: ArrayLike | None = None,
    weights: Mapping[str, Any] | None = None,
    *,
    attitude: ArrayLike | None = None,
    roll_pitch_mode: str = "fixed",
    condition: bool = False,
    **options: Any,
) -> DKSeriesResult:
    """Solve N independent samples at once (all iterations vectorized over the samples).

    ``guesses`` (N, 6) or (6,) in the robot's parametrization; measurements (N, n), (N, 2),
    (N, 3). Same solver, options, checks and flags as :func:`cdpr_pin.dk.direct_kinematics`
    (``time_budget`` is not applied to the batch). ``condition``: compute the condition
    number of every sample (an eigen-decomposition each); by default only of the samples whose
    cheap bound ``sqrt(tr(A) tr(A^-1))`` exceeds ``near_singular`` (NaN for the others).
    """
    n_samples, data = measurement_arrays(
        robot.n_cables, lengths=lengths, swivel=swivel, roll_pitch=roll_pitch, attitude=attitude
    )
    opts = SolverOptions(**options)
    first = {k: v[0] for k, v in data.items()}
    template = DKProblem(robot, **first, weights=weights, roll_pitch_mode=roll_pitch_mode)
    guesses = np.broadcast_to(np.asarray(guesses, dtype=float), (n_samples, 6))
    guess_rpy = convert_pose(guesses, robot.orientation, "rpy")
    bp = BatchProblem(robot, template, data)
    X, M, iterations, code = _iterate(bp, guess_rpy[:, bp.cols].copy(), opts, n_samples)
    return finish_batch(robot, bp, X, M, iterations, code, guesses, guess_rpy, opts, condition)


def finish_batch(
    robot: Robot,
    bp: BatchProblem,
    X: NDArray[np.float64],
    M: NDArray[np.float64],
    iterations: NDArray[np.intp],
    code: NDArray[np.intp],
    guesses: NDArray[np.float64],
    guess_rpy: NDArray[np.float64],
    opts: SolverOptions,
    condition: bool = False,
    messages: Mapping[int, str] | None = None,
    t: ArrayLike | None = None,
    restarts: Sequence[int] = (),
) -> DKSeriesResult:
    """The checks of :func:`cdpr_pin.dk.assess.finish`, vectorized over the samples (also
    used by the series after its sequential loop): ``X`` (N, k) the solutions, ``M`` (N, m,
    k + 1) the last ``[J_w | r_w]`` with the final step applied to ``r_w``, ``code`` (N,) 0
    where the loop converged, ``messages`` ``{sample: reason}`` of the others (default: the
    batch loop's reasons). The confirmation and fault isolation re-solves run per sample,
    only for the samples that need them."""
    n_samples, k = X.shape
    template, idx = bp.template, np.arange(len(X))
    J, rw = M[:, :, :k], M[:, :, k]
    A = np.swapaxes(J, 1, 2) @ J
    cov, bound = checks.covariance(A)  # no eigen-decomposition unless flagged or asked
    cond = np.full(n_samples, np.nan)
    flagged = np.flatnonzero(~(bound <= opts.near_singular) | condition)
    if flagged.size:
        cond[flagged] = condition_number(J[flagged])
    singular = cond > opts.near_singular
    std = np.sqrt(np.maximum(np.einsum("nkk->nk", cov), 0.0))
    Z = bp.pose(X, idx)
    converged = (code == 0) & np.isfinite(X).all(1)
    far = converged & ~_offset_ok(guess_rpy, Z, opts.max_offset)
    out_of_bounds = np.zeros(n_samples, bool)
    for i, lo, hi in opts.bound_index:
        out_of_bounds |= converged & ((Z[:, i] < lo - 1e-12) | (Z[:, i] > hi + 1e-12))
    converged &= ~far & ~out_of_bounds
    std = np.where(singular[:, None], np.inf, std)
    live = converged & ~singular
    dof = template.n_measurements - k
    chi2 = np.einsum("nm,nm->n", rw, rw)
    z = checks.standardized_cov(J, rw, cov)
    worst = np.argmax(np.abs(z), axis=1) if dof > 0 else np.zeros(n_samples, int)
    zmax = np.abs(z[idx, worst])
    rejected = (
        live
        & (dof > 0)
        & ((chi2 > checks.chi2_threshold(dof, opts.consistency_alpha)) | (zmax > opts.channel_sd))
    )
    std = np.where(
        rejected[:, None], std * np.sqrt(np.maximum(1.0, chi2 / max(dof, 1)))[:, None], std
    )
    names = [RPY_NAMES[i] for i in bp.cols]
    angle = np.array([n not in ("x", "y", "z") for n in names])
    limits = np.where(angle, opts.max_angle_sd, opts.max_position_sd)
    ill = live & (std > limits).any(1)
    distance = np.full(n_samples, np.inf)
    if opts.probe and live.any():
        if live.all():  # no fancy-index copies
            distance = _probe(bp, X, None, cov, J, opts)
        else:
            sel = np.flatnonzero(live)
            distance[sel] = _probe(bp, X[sel], sel, cov[sel], J[sel], opts)
    ambiguous = live & (ill | np.isfinite(distance))
    culprits, unconfirmed = {}, {}
    if live.any() and (rejected.any() or opts.max_step is not None):
        beyond = live & ~ambiguous & ~_offset_ok(guess_rpy, Z, opts.max_step)
        for i in np.flatnonzero(rejected | beyond).tolist():
            problem = bp.template.with_measurements(*bp.sample(i))
            g = guess_rpy[i].tolist()
            if rejected[i]:
                culprits[i] = isolate_fault(problem, g, opts)
            elif beyond[i]:
                reason = confirm(problem, X[i].tolist(), g, opts)
                if reason:
                    unconfirmed[i] = reason
                    ambiguous[i] = True
    ok = live & ~rejected & ~ambiguous
    zeta = convert_pose(Z, "rpy", robot.orientation, guesses)
    notes = {"messages": messages or {}, "culprits": culprits, "unconfirmed": unconfirmed}
    failures = Reasons(
        ok, code, far, out_of_bounds, singular, rejected, ill, distance, cond,
        chi2, dof, worst, z, template.channels, opts, notes, std, names, limits,
    )  # fmt: skip
    return DKSeriesResult(
        zeta=zeta, zeta_rpy=Z, ok=ok, converged=converged, iterations=iterations,
        weighted_residual=rw, sensor_std=1.0 / template.inv_std, std=std, condition=cond,
        singular=singular, ambiguous=ambiguous, consistent=~rejected, failures=failures,
        sensors=template.sensors, unknowns=tuple(names), channels=template.channels, t=t,
        restarts=tuple(restarts),
    )  # fmt: skip


def _probe(
    bp: Any,
    X: NDArray[np.float64],
    index: Any,
    cov: NDArray[np.float64],
    J: NDArray[np.float64],
    opts: SolverOptions,
) -> Any:
    """:func:`checks.root_distance` of the samples (one extra evaluation each)."""
    s, v = checks.weakest(cov)
    names = [RPY_NAMES[i] for i in bp.cols]
    delta = checks.probe_step(v, names, opts.max_step)
    eps = 0.1 * delta
    M1, cost = bp.evaluate(X + eps[:, None] * v, index)
    Jv = np.einsum("nmk,nk->nm", J, v)
    dJv = np.einsum("nmk,nk->nm", M1[:, :, :-1] - J, v)
    curvature = np.einsum("nm,nm->n", Jv, dJv) / (s * eps)
    curvature = np.where(np.isfinite(cost), curvature, 0.0)  # singular probe: no information
    return checks.root_distance(s, curvature, delta, opts.root_sd)


class Reasons(Mapping):
    """``{sample: reason}`` of the samples that are not ok, each reason formatted on access
    (no per-sample Python work for samples nobody asks about)."""

    def __init__(
        self,
        ok: NDArray[np.bool_],
        code: NDArray[np.intp],
        far: NDArray[np.bool_],
        oob: NDArray[np.bool_],
        singular: NDArray[np.bool_],
        rejected: Any,
        ill: Any,
        distance: NDArray[np.float64],
        cond: NDArray[np.float64],
        chi2: NDArray[np.float64],
        dof: int,
        worst: Any,
        z: NDArray[np.float64],
        channels: Any,
        opts: SolverOptions,
        notes: Any,
        std: NDArray[np.float64],
        names: Sequence[str],
        limits: Any,
    ) -> None:
        self._failed = np.flatnonzero(~ok).tolist()
        self._set = set(self._failed)
        self._a = (code, far, oob, singular, rejected, ill, distance, cond, chi2, dof, worst, z,
                   channels, opts, notes, std, names, limits)  # fmt: skip
        self._cache: dict = {}

    def __len__(self) -> int:
        return len(self._failed)

    def __iter__(self) -> Any:
        return iter(self._failed)

    def __contains__(self, i: Any) -> bool:
        return i in self._set

    def __getitem__(self, i: int) -> str:
        if i not in self._set:
            raise KeyError(i)
        if i not in self._cache:
            self._cache[i] = self._format(i)
        return self._cache[i]

    def __repr__(self) -> str:
        return f"Reasons({len(self)} samples not ok)"

    def _format(self, i: int) -> str:
        (code, far, oob, singular, rejected, ill, distance, cond, chi2, dof, worst, z, channels,
         opts, notes, std, names, limits) = self._a  # fmt: skip
        parts = []
        if code[i]:
            msg = notes["messages"].get(i)
            parts.append(msg or _STATUS[int(code[i])].format(max_iterations=opts.max_iterations))
        if far[i]:
            parts.append("solution far from the guess (> max_offset): possibly another branch")
        if oob[i]:
            parts.append("solution outside the bounds: another branch?")
        if singular[i]:
            parts.append(f"near-singular system (condition number {cond[i]:.3g})")
        if rejected[i]:
            culprit = notes["culprits"].get(i)
            parts.append(
                f"inconsistent measurements: chi2 {chi2[i]:.3g} for {dof} dof; "
                f"{channels[worst[i]]} residual {z[i, worst[i]]:+.1f} sd: faulty sensor or "
                "wrong noise model?"
                + (f"; without {culprit} the data are consistent" if culprit else "")
            )
        if ill[i]:
            j = int(np.argmax(std[i] > limits))
            sd = std[i, j]
            value = f"{sd:.3g} m" if names[j] in ("x", "y", "z") else f"{np.degrees(sd):.3g} deg"
            parts.append(f"ill-determined {names[j]}: sd {value} (another solution may lie close)")
        elif math.isfinite(distance[i]):
            parts.append(f"another solution predicted {distance[i]:.3g} sd away along the "
                         "weakest direction: not locally unique")  # fmt: skip
        elif i in notes["unconfirmed"]:
            parts.append(notes["unconfirmed"][i])
        return "; ".join(parts)
