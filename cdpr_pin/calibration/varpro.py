"""Variable-projection Levenberg-Marquardt on the globals (poses profiled out).

Each outer iteration takes a Levenberg-Marquardt step on g from the reduced system of
:func:`~cdpr_pin.calibration.schur.linearize` (``(S + mu diag S) dg = -b``), predicts the
poses linearly (``dzeta_k = -(x_k + X_k dg)``), re-solves every pose for the new globals
(:func:`~cdpr_pin.calibration.schur.solve_poses`) and accepts the step if the *profiled*
cost ``min_Z cost(Z, g)`` decreased. This is what makes far starts work: the poses always
sit at their optimum for the current globals.

Convergence (scale-free and reachable on real data): the Newton decrement ``b^T S^-1 b``
(the expected further decrease of chi-square) is below ``decrement_tol`` (1e-6) and the last
accepted step is below ``step_tol`` (1 %) of the standard deviation of every global.

Fast failure: the solve stops with a reason when the time budget is spent, when the
globals leave their plausible range (``plausible(g)`` returns a reason: e.g. a length below
0 or beyond the robot's size), or when no step decreases the cost at the largest damping.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.model import Problem
from cdpr_pin.calibration.schur import Linearization, PoseSolve, linearize, polish_poses
from cdpr_pin.calibration.stacked import PoseBatch

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

DECREMENT_TOL = 1e-6
STEP_TOL = 1e-2
MAX_DAMPING = 1e10
#: a stall at the largest damping is convergence when the Newton step left is this small
#: in the metric of S (0.1: below 0.32 naive sd, far inside the reported uncertainty);
#: static holds of IRMA4U stall there (the pose solves cannot settle smaller steps)
STATIONARY_DECREMENT = 0.1
#: message of a start stopped by ``drop_ratio`` (:func:`solve_many`)
DROPPED = "dropped: a converged start has a clearly lower cost"
TRIAL_INNER = 8  # pose iterations of a trial step (a step they cannot settle is rejected)


@dataclass(frozen=True, eq=False)
class SolveOutcome:
    """Result of :func:`solve`: globals, poses, the final linearization and the stop reason."""

    g: np.ndarray
    poses: np.ndarray
    lin: Linearization
    converged: bool
    iterations: int
    message: str
    costs: tuple[float, ...]  # accepted cost of every iteration
    failure: str | None = None  # reason of a fast failure (budget, implausible globals)


def _solve_sym(S: np.ndarray, b: np.ndarray, damping: float) -> np.ndarray:
    d = np.diag(S).copy()
    d = np.where(d > 0, d, 1.0)
    M = S + damping * np.diag(d) + 1e-14 * np.diag(d)
    try:
        return np.linalg.solve(M, b)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(M, b, rcond=None)[0]


def global_sd(S: np.ndarray) -> np.ndarray:
    """sqrt(diag(S^-1)) (pseudo-inverse where singular)."""
    try:
        return np.sqrt(np.abs(np.diag(np.linalg.inv(S))))
    except np.linalg.LinAlgError:
        return np.sqrt(np.abs(np.diag(np.linalg.pinv(S))))


def solve(problem: Problem, g0: np.ndarray, poses0: ArrayLike, max_iterations: int = 100,
          decrement_tol: float = DECREMENT_TOL, step_tol: float = STEP_TOL,
          inner_iterations: int = 30, deadline: float | None = None,
          plausible: Callable[[np.ndarray], str | None] | None = None,
          callback: Callable[[int, float], object] | None = None,
          polish: bool = True) -> SolveOutcome:  # fmt: skip
    """Minimize the profiled cost over the globals from (g0, poses0) (module docstring).

    deadline : ``time.monotonic()`` value at which the solve stops (time budget).
    plausible : ``plausible(g) -> str | None``, a reason when g is implausible.
    callback : ``callback(iteration, cost)`` after every accepted step.
    """
    return solve_many(problem, [g0], [poses0], max_iterations, decrement_tol, step_tol,
                      inner_iterations, deadline, plausible, callback, polish)[0]  # fmt: skip


@dataclass(eq=False)
class _Start:
    """Mutable state of one start of :func:`solve_many` (the locals of one solve)."""

    problem: Problem
    g: np.ndarray
    poses: np.ndarray
    lin: Linearization
    history: list
    polished: bool
    mu: float = 1e-4
    step_ok: bool = False
    it: int = 0
    message: str = "iteration limit reached"
    converged: bool = False
    failure: str | None = None
    stopped: bool = False
    trial: tuple | None = None  # (dg, g_t, decrement) of the pending step
    decrement: float | None = None  # Newton decrement at the current globals

    def stop(self, message: str, failure: str | None = None, converged: bool = False) -> None:
        self.message, self.failure, self.converged, self.stopped = (message, failure, converged,
                                                                    True)  # fmt: skip

    def outcome(self) -> SolveOutcome:
        return SolveOutcome(self.g, self.poses, self.lin, self.converged, self.it, self.message,
                            tuple(self.history), self.failure)  # fmt: skip


def solve_many(problem: Problem | Sequence[Problem], g0s: Sequence[np.ndarray],
               poses0s: Sequence[ArrayLike],
               max_iterations: int = 100, decrement_tol: float = DECREMENT_TOL,
               step_tol: float = STEP_TOL, inner_iterations: int = 30,
               deadline: float | None = None,
               plausible: Callable[[np.ndarray], str | None] | None = None,
               callback: Callable[[int, float], object] | None = None,
               polish: bool = True,
               drop_ratio: float | None = None) -> list[SolveOutcome]:  # fmt: skip
    """:func:`solve` from several starts in lockstep: every start takes the same steps as
    alone, their pose solves batched (:class:`~cdpr_pin.calibration.stacked.PoseBatch`).
    ``problem``: one for all starts, or one per start (the same data and globals, e.g. with
    different noise models).

    drop_ratio : early exit of a multi-start: a running start stops (message
        :data:`DROPPED`) once a converged start of the same problem has a cost below
        ``1 / drop_ratio`` times what the running one could still reach by its local
        quadratic model (its cost minus its Newton decrement, twice the predicted decrease).
    """
    problems = [problem] * len(g0s) if isinstance(problem, Problem) else list(problem)
    batch = PoseBatch(problems)
    gs = [np.array(g, dtype=float) for g in g0s]
    first = batch.solve([(k, g, np.asarray(p, dtype=float), 1e-9)
                         for k, (g, p) in enumerate(zip(gs, poses0s))],
                        iterations=inner_iterations)  # fmt: skip
    starts = []
    for pr, g, ps in zip(problems, gs, first):
        poses, costs = ps.poses, ps.costs
        if polish:
            poses, costs, _ = polish_poses(pr, g, poses, costs)
        lin = linearize(pr, poses, g)
        starts.append(_Start(pr, g, poses, lin, [lin.cost], polished=not polish))
    inner = min(TRIAL_INNER, inner_iterations)
    for it in range(1, max_iterations + 1):
        live = [s for s in starts if not s.stopped]
        if not live:
            break
        requests = []
        for k, s in enumerate(starts):
            if s.stopped:
                continue
            s.it = it
            req = _propose(s, decrement_tol, deadline, plausible)
            if req is not None:
                requests.append((k, *req))
        solved = batch.solve(requests, iterations=inner) if requests else []
        done = {k: ps for (k, *_), ps in zip(requests, solved)}
        for k, s in enumerate(starts):
            if s.trial is not None:
                _settle(s, done.get(k), step_tol, decrement_tol, callback)
        if drop_ratio is not None:
            _drop(starts, drop_ratio)
    return [s.outcome() for s in starts]


def _drop(starts: Sequence[_Start], ratio: float) -> None:
    """Stop the starts that cannot catch up with a converged one (``drop_ratio``)."""
    for s in starts:
        if s.stopped or s.decrement is None:
            continue
        best = min((o.lin.cost for o in starts if o.converged and o.problem is s.problem),
                   default=np.inf)  # fmt: skip
        if ratio * best < s.lin.cost - s.decrement:
            s.stop(DROPPED)


def _propose(s: _Start, decrement_tol: float, deadline: float | None,
             plausible: Callable[[np.ndarray], str | None] | None,
             ) -> tuple[np.ndarray, np.ndarray, float] | None:  # fmt: skip
    """One iteration of start ``s`` up to its trial pose solve: (g_t, start poses, tol) of
    that solve, or None (stopped, polished, or implausible trial: ``s.trial`` says which)."""
    s.trial, problem = None, s.problem
    if deadline is not None and time.monotonic() > deadline:
        s.stop("time budget exceeded", "time budget exceeded")
        return None
    lin = s.lin
    if not np.isfinite(lin.cost):
        why = "the cost is not finite (singular poses or invalid data)"
        s.stop(why, why)
        return None
    S, b = lin.S, lin.grad
    decrement = s.decrement = float(b @ _solve_sym(S, b, 0.0))
    if decrement < decrement_tol and (s.step_ok or decrement < 1e-3 * decrement_tol):
        if not s.polished:  # one last neighbour restart: continue if it found better poses
            s.polished = True
            s.poses, _, moved = polish_poses(problem, s.g, s.poses, sweeps=2)
            if moved:
                s.lin = linearize(problem, s.poses, s.g, reuse=s.lin)
                s.history.append(s.lin.cost)
                s.step_ok = False
                return None
        s.stop("Newton decrement below tolerance", converged=True)
        return None
    dg = -_solve_sym(S, b, s.mu)
    g_t = s.g + dg
    reason = plausible(g_t) if plausible is not None else None
    if reason is not None and s.mu > 1e4:
        s.stop(reason, reason)
        return None
    s.trial = (dg, g_t, decrement)
    if reason is not None:
        return None
    tol = float(np.clip(1e-3 * decrement / max(problem.n_samples, 1), 1e-10, 1e-4))
    return g_t, s.poses + lin.pose_step(dg), tol


def _settle(s: _Start, ps: PoseSolve | None, step_tol: float, decrement_tol: float,
            callback: Callable[[int, float], object] | None) -> None:  # fmt: skip
    """Accept or reject the pending step of ``s`` from its pose solve ``ps`` (None: the
    trial globals were implausible)."""
    if s.trial is None:
        return
    dg, g_t, decrement = s.trial
    s.trial, problem = None, s.problem
    cost_t = np.inf if ps is None else float(np.sum(ps.costs)) + _prior_cost(problem, g_t)
    if ps is not None and np.isfinite(cost_t) and cost_t <= s.lin.cost:
        sd = global_sd(s.lin.S)
        s.step_ok = bool(np.all(np.abs(dg) <= step_tol * sd + 1e-15))
        s.g, s.poses = g_t, ps.poses
        s.lin = linearize(problem, s.poses, s.g, reuse=s.lin, known=ps)  # the old one's arrays
        s.history.append(s.lin.cost)
        s.mu = max(s.mu / 3.0, 1e-9)
        if callback is not None:
            callback(s.it, s.lin.cost)
        return
    s.mu *= 5.0
    s.step_ok = False
    if s.mu > MAX_DAMPING:
        converged = decrement < max(1e3 * decrement_tol, STATIONARY_DECREMENT)
        s.stop("no decrease of the cost at the largest damping"
               + (" (stationary)" if converged else ""), converged=converged)  # fmt: skip


def _prior_cost(problem: Problem, g: np.ndarray) -> float:
    res = problem.layout.prior_rows(g)[0]
    return 0.5 * float(res @ res)
