"""The direct-kinematics solver loop (:func:`iterate`): Gauss-Newton / Levenberg-Marquardt with
a trust region, bounds and a stopping rule relative to the noise (steps of
:mod:`cdpr_pin.dk.solver`). The unknowns and steps are Python lists (k = 3, 4 or 6 floats);
numpy only for ``[J_w | r_w]`` and the LAPACK solves."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.lapack import dgesv as _gesv

from cdpr_pin.dk.options import SolverOptions
from cdpr_pin.dk.problem import RPY_NAMES, DKProblem
from cdpr_pin.exceptions import SingularPoseError

__all__ = ["converged_step", "gauss_newton", "iterate", "linear_solve"]

_SQRT3 = math.sqrt(3.0)


def _clip(dx: list, max_step: Any) -> list:
    """Scale the step into the trust region ``|dp| <= max_step[0], |d angles| <= max_step[1]``
    (position = first 3 unknowns, angles = the others); ``dx`` itself when inside."""
    dp, da = math.hypot(*dx[:3]), math.hypot(*dx[3:])
    scale = min(1.0, max_step[0] / dp if dp > 0 else 1.0, max_step[1] / da if da > 0 else 1.0)
    return [v * scale for v in dx] if scale < 1.0 else dx


def linear_solve(A: Any, b: Any, negate: bool = False) -> list[float] | None:
    """Solution of A x = b (LAPACK gesv) as a list (of -x with ``negate``), None if singular."""
    x, info = _gesv(A, b)[2:]
    x = x.tolist()
    if info != 0 or not math.isfinite(sum(x)):
        return None
    return [-v for v in x] if negate else x


def _evaluate(problem: DKProblem, x: list, square: bool) -> tuple[Any, ...] | None:
    """``(M, cost, G)``: weighted ``M = [J_w | r_w]``, the cost and (not ``square``)
    ``G = M^T M`` (holding ``J^T J``, ``J^T r``, ``r^T r``); None at a singular pose."""
    try:
        M = problem.weighted_stacked(x)
    except SingularPoseError:
        return None
    if square:
        rw = M[:, -1]
        return M, 0.5 * float(rw.dot(rw)), None
    G = M.T.dot(M)
    return M, 0.5 * G.item(-1), G


def gauss_newton(
    M: NDArray[np.float64], G: NDArray[np.float64] | None, cost: float | None = None
) -> tuple[list[float] | None, float]:
    """Undamped step and its squared size in sd, ``||J_w dx||^2``; (None, inf) if singular.
    ``cost``: ``1/2 ||r_w||^2`` if known (square systems: ``||J_w dx||^2 = 2 cost``)."""
    if G is None:  # square: J_w dx = -r_w, so ||J_w dx|| = ||r_w||
        rw = M[:, -1]
        dx = linear_solve(M[:, :-1], rw, True)
        return dx, (2.0 * cost if cost is not None else float(rw.dot(rw)))
    g = G[:-1, -1]
    x, info = _gesv(G[:-1, :-1], g)[2:]  # A x = g, dx = -x: ||J_w dx||^2 = -dx . g = x . g
    dec2 = float(x.dot(g))
    if info != 0 or not math.isfinite(dec2):  # a non-finite x gives a non-finite x . g
        return None, math.inf
    return [-v for v in x.tolist()], dec2


def _damped(M: NDArray[np.float64], G: Any, lam: Any) -> Any:
    """Levenberg-Marquardt step ``(A + lam diag(A)) dx = -g``; a list, None if not solvable."""
    J, rw = M[:, :-1], M[:, -1]
    A, g = (J.T @ J, J.T @ rw) if G is None else (G[:-1, :-1], G[:-1, -1])
    diag = np.diag(A) + 1e-12 * max(float(np.max(np.diag(A))), 1e-300)
    return linear_solve(A + lam * np.diag(diag), -g)


def _into_bounds(x: list, dx: list, bounds: list) -> list:
    """The step shortened per coordinate so that ``x + dx`` stays inside ``bounds``."""
    out = dx
    for i, lo, hi in bounds:
        if not lo <= x[i] + dx[i] <= hi:
            out = list(out) if out is dx else out
            out[i] = min(max(x[i] + dx[i], lo), hi) - x[i]
    return out


def converged_step(
    dec2: float,
    cost: float,
    step: float,
    prev_step: float,
    opts: SolverOptions,
    square: bool = False,
) -> bool:
    """The stopping rule (step 2 of the module doc) on the Gauss-Newton step of size ``step``
    (``max |dx|``) and ``dec2 = ||J_w dx||^2``.

    * The step is below ``tolerance`` sd: converged if the residual is above that too
      (noise-limited: further steps change the estimate by < tolerance sd) or the step is
      below ``step_tol``; otherwise (a zero-residual problem: square systems, noise-free data,
      where Newton converges quadratically) if the error left after it is below ``step_tol``:
      ``C step^2 <= step_tol`` with ``C = step / prev_step^2`` from the last full step
      (quadratic regime: ``step <= 1e-4``, ``step <= prev_step / 10``).
    * A larger step of a ``square`` system (``J_w dx = -r_w``: the reported residual
      ``r_w + J_w dx`` vanishes whatever the step) converges only in that quadratic regime
      with ``C step^2 <= step_tol`` and the error left after it also below ``tolerance`` sd
      under a merely linear rate ``q = step / prev_step``: ``(q / (1 - q))^2 dec2 <=
      tolerance^2`` (the step that finishes a quadratically converging Newton solve is not
      followed by one more evaluation). Over-determined systems take that evaluation: their
      reported residual is linearized and must be as exact as the pose.
    """
    tol2 = opts.tolerance * opts.tolerance
    if dec2 <= tol2 and (2.0 * cost > tol2 or step <= opts.step_tol):
        return True
    if step > 1e-4 or step > 0.1 * prev_step:
        return False
    if step * step * (step / (prev_step * prev_step)) > opts.step_tol:
        return False
    if dec2 <= tol2:
        return True
    if not square:
        return False
    q = step / prev_step
    return (q / (1.0 - q)) ** 2 * dec2 <= tol2


def iterate(
    problem: DKProblem,
    x0: list,
    opts: SolverOptions,
    bounds: list[Any] | None = None,
) -> tuple:
    """The Gauss-Newton / Levenberg-Marquardt loop (module doc, steps 1-4).

    Returns ``(x, M, G, dx, iterations, converged, status)``: the unknowns (list), the last
    ``[J_w | r_w]`` and ``G = M^T M`` (None for square systems), the applied final step (None
    if not converged). Raises SingularPoseError when ``x0`` is a singular pose.
    """
    budget, max_step = opts.time_budget, opts.max_step
    start = time.perf_counter() if budget is not None else 0.0
    if bounds is None:
        bounds = opts.bound_triples(problem.unknowns) if opts.bound_index else []
    x, lam, it, status, prev, pressed = list(x0), 0.0, 0, None, math.inf, 0
    square = problem.n_measurements == len(x)
    first = _evaluate(problem, x, square)
    if first is None:
        raise SingularPoseError(f"the guess is a singular pose of the cable geometry: {x0}")
    M, cost, G = first
    min_step = min(max_step)
    diverged = 3.0 * opts.max_offset[0] if opts.max_offset is not None else math.inf
    for it in range(1, opts.max_iterations + 1):
        dx, dec2 = gauss_newton(M, G, cost)
        size = max(map(abs, dx)) if dx is not None else math.inf  # max |dx_i|
        if dx is not None and converged_step(dec2, cost, size, prev, opts, square):
            return [a + b for a, b in zip(x, dx)], M, G, dx, it, True, "converged"
        if budget is not None and time.perf_counter() - start > budget:
            status = f"time budget of {budget:g} s exceeded"
            break
        if lam > 0.0 or dx is None:
            lam = max(lam, 1e-9)
            step = _damped(M, G, lam)
            if step is None:
                status = "linear system not solvable (singular Jacobian)"
                break
            step = _clip(step, max_step)
        else:  # inside the trust region for sure when sqrt(3) max|dx_i| <= min(max_step)
            step = dx if size * _SQRT3 <= min_step else _clip(dx, max_step)
        if bounds:
            inside = _into_bounds(x, step, bounds)
            pressed = pressed + 1 if inside is not step else 0
            if pressed > 2 or max(map(abs, inside)) == 0.0:  # the solution lies beyond
                names = [problem.unknowns[i] for i, _, _ in bounds]
                status = f"stopped at a bound ({', '.join(RPY_NAMES[n] for n in names)})"
                break
            step = inside
        trial_x = [a + b for a, b in zip(x, step)]
        trial = _evaluate(problem, trial_x, square)
        if trial is not None and trial[1] <= cost * (1.0 + 1e-12) + 1e-300:
            prev = size if lam == 0.0 and step is dx else math.inf
            x, (M, cost, G) = trial_x, trial
            lam = 0.0 if lam < 1e-7 else lam / 10.0
            if math.dist(x[:3], x0[:3]) > diverged:
                status = f"diverging: iterate {math.dist(x[:3], x0[:3]):.3g} m from the guess"
                break
        else:
            lam = lam * 10.0 if lam > 0.0 else 1e-6
            if lam > 1e16:
                if dx is not None and dec2 <= 1e-4:  # at the noise floor: a solution
                    return [a + b for a, b in zip(x, dx)], M, G, dx, it, True, "converged"
                status = "damping exhausted: no descent direction (singular or flat problem)"
                break
    return x, M, G, None, it, False, status or f"no convergence in {opts.max_iterations} iterations"
