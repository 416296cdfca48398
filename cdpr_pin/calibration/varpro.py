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
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.model import Problem
from cdpr_pin.calibration.schur import Linearization, linearize, polish_poses, solve_poses

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

DECREMENT_TOL = 1e-6
STEP_TOL = 1e-2
MAX_DAMPING = 1e10
#: a stall at the largest damping is convergence when the Newton step left is this small
#: in the metric of S (0.1: below 0.32 naive sd, far inside the reported uncertainty);
#: static holds of IRMA4U stall there (the pose solves cannot settle smaller steps)
STATIONARY_DECREMENT = 0.1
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
    g = np.array(g0, dtype=float)
    ps = solve_poses(problem, g, poses0, iterations=inner_iterations)
    poses, costs = ps.poses, ps.costs
    if polish:
        poses, costs, _ = polish_poses(problem, g, poses, costs)
    lin = linearize(problem, poses, g)
    history = [lin.cost]
    mu, step_ok, it = 1e-4, False, 0
    message, converged, failure = "iteration limit reached", False, None
    polished = not polish
    for it in range(1, max_iterations + 1):
        if deadline is not None and time.monotonic() > deadline:
            message = failure = "time budget exceeded"
            break
        if not np.isfinite(lin.cost):
            message = failure = "the cost is not finite (singular poses or invalid data)"
            break
        S, b = lin.S, lin.grad
        decrement = float(b @ _solve_sym(S, b, 0.0))
        if decrement < decrement_tol and (step_ok or decrement < 1e-3 * decrement_tol):
            if not polished:  # one last neighbour restart: continue if it found better poses
                polished = True
                poses, _, moved = polish_poses(problem, g, poses, sweeps=2)
                if moved:
                    lin = linearize(problem, poses, g)
                    history.append(lin.cost)
                    step_ok = False
                    continue
            message, converged = "Newton decrement below tolerance", True
            break
        dg = -_solve_sym(S, b, mu)
        g_t = g + dg
        reason = plausible(g_t) if plausible is not None else None
        if reason is not None and mu > 1e4:
            message = failure = reason
            break
        if reason is None:
            tol = float(np.clip(1e-3 * decrement / max(problem.n_samples, 1), 1e-10, 1e-4))
            ps = solve_poses(problem, g_t, poses + lin.pose_step(dg),
                             iterations=min(TRIAL_INNER, inner_iterations), tol=tol)  # fmt: skip
            cost_t = float(np.sum(ps.costs)) + _prior_cost(problem, g_t)
        else:
            cost_t = np.inf
        if np.isfinite(cost_t) and cost_t <= lin.cost:
            sd = global_sd(S)
            step_ok = bool(np.all(np.abs(dg) <= step_tol * sd + 1e-15))
            g, poses = g_t, ps.poses
            lin = linearize(problem, poses, g)
            history.append(lin.cost)
            mu = max(mu / 3.0, 1e-9)
            if callback is not None:
                callback(it, lin.cost)
        else:
            mu *= 5.0
            step_ok = False
            if mu > MAX_DAMPING:
                converged = decrement < max(1e3 * decrement_tol, STATIONARY_DECREMENT)
                message = "no decrease of the cost at the largest damping" + (
                    " (stationary)" if converged else ""
                )
                break
    return SolveOutcome(g, poses, lin, converged, it, message, tuple(history), failure)


def _prior_cost(problem: Problem, g: np.ndarray) -> float:
    res = problem.layout.prior_rows(g)[0]
    return 0.5 * float(res @ res)
