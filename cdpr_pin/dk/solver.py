"""Direct kinematics (DK) of an under-actuated CDPR with redundant measurements (thesis Ch. 4).

For given cable lengths the pose of an n < 6 cable robot is undetermined; extra sensors close
the problem (Ch. 4 intro, Secs. 4.2-4.3). Measurements (see :mod:`cdpr_pin.dk.problem`): cable
lengths (Eq. 2.23), absolute swivel angles (Eq. 2.10), roll and pitch in the RPY sense
(inclinometers). The cases of the thesis are the square systems "lengths + roll/pitch" and
"swivel + roll/pitch" of a 4-cable robot (Eqs. 4.33, 4.48 with zeta_f given); any combination
is solved as weighted least squares, ``min 1/2 sum_k ((h_k(zeta) - y_k) / sd_k)^2``.

Solver: Gauss-Newton (Newton for square systems) with the analytic Jacobians; when a step does
not reduce the cost, Levenberg-Marquardt damping ``(J^T J + lam diag(J^T J)) dx = -J^T r``
takes over until steps succeed again. Converged when the undamped Gauss-Newton step ``dx`` is
below ``step_tol`` (m or rad), or when the quadratic-convergence estimate ``C norm(dx)^2``
(``C`` from the last two full steps, ``norm(dx) <= 1e-4``; zero-residual problems only, where
the convergence is quadratic) is: that last step is applied and the reported residual is
``r + J dx`` (exact to ``O(norm(dx)^2)``). Warm-started at 100 Hz: 2-3 iterations.

Choosing the solution nearest to the guess: with a poor guess the equations may have another
solution (e.g. yaw + 180 deg for lengths + roll/pitch on compact robots). Every step is clipped
to a trust region (``max_step``: 0.1 m, 0.25 rad by default), so Newton cannot jump across
branches, and the final pose must lie within ``max_offset`` of the guess (0.5 m and 90 deg of
rotation by default); otherwise ``converged`` is False with a "far from the guess" status.
Warm-started from the previous sample the solver stays on its branch.

Near-singular systems: ``condition`` is the 2-norm condition number of the weighted Jacobian of
the unknowns (columns in m and rad); ``singular`` is set above ``near_singular`` (1e4) and
``ok`` is False. Example: swivel angles + roll/pitch cannot observe motion along a direction
parallel to all swivel axes (the "offset" robot's axes are all vertical: z is unobservable).

Thesis notes (tested; see docs/direct_kinematics.md): Eq. (2.1) prints ``Rx(psi)``; RPY is
``Rz(psi) Ry(theta) Rx(phi)`` and the inclinometer angles are its phi, theta whatever the
robot's parametrization (converted here); Eq. (4.2) holds for the proper Jacobian of that
parametrization, not for the tilt-and-torsion H of Eq. (2.26). Secs. 4.2-4.3 call both 4 x 4
problems well posed: swivel + roll/pitch is singular when all swivel axes are parallel, and
both can have several exact solutions a few degrees of yaw apart.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dgesv as _gesv

from cdpr_pin.dk.problem import DKProblem
from cdpr_pin.dk.result import DKResult
from cdpr_pin.exceptions import ConfigurationError, ConvergenceError, SingularPoseError
from cdpr_pin.kinematics.fast import LeanKinematics
from cdpr_pin.kinematics.orientation import get as get_orientation
from cdpr_pin.kinematics.spatial import rpy_matrix, rpy_rotation_angle
from cdpr_pin.model.robot import as_pose

__all__ = [
    "DKResult",
    "DKSolver",
    "direct_kinematics",
    "guess_to_rpy",
    "rpy_to_robot",
]

RPY_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class SolverOptions:
    """Iteration limits and safeguards shared by the single, log and batch solvers."""

    max_iterations: int = 30
    step_tol: float = 1e-12  # [m or rad] on the undamped Gauss-Newton step
    time_budget: float | None = None  # [s] per solve
    max_step: tuple[float, float] = (0.1, 0.25)  # per-iteration trust region [m, rad]
    max_offset: tuple[float, float] | None = (0.5, math.pi / 2)  # from the guess [m, rad]
    near_singular: float = 1e4  # condition number of the weighted Jacobian
    square_residual_tol: float = 1e-6  # square systems: max |weighted residual| of a solution


_DEFAULTS = SolverOptions()
_SQRT3 = math.sqrt(3.0)


def _clip(dx: list, max_step) -> list:
    """Scale the step into the trust region ``|dp| <= max_step[0], |d angles| <= max_step[1]``
    (position = first 3 unknowns, angles = the others); ``dx`` itself when inside."""
    dp, da = math.hypot(*dx[:3]), math.hypot(*dx[3:])
    scale = min(1.0, max_step[0] / dp if dp > 0 else 1.0, max_step[1] / da if da > 0 else 1.0)
    return [v * scale for v in dx] if scale < 1.0 else dx


def _linear_solve(A, b, negate: bool = False):
    """Solution of A x = b (LAPACK gesv, no numpy wrapper overhead) as a list (of -x with
    ``negate``), None if singular."""
    x, info = _gesv(A, b)[2:]
    x = x.tolist()
    if info != 0 or not math.isfinite(sum(x)):
        return None
    return [-v for v in x] if negate else x


def _quadratic_stop(step: float, prev_step: float, tol: float) -> bool:
    """Newton converges quadratically, ``e_{k+1} ~ C e_k^2``: with ``C`` estimated from the last
    two full steps, stop when the error left after this step, ``C step^2``, is below ``tol``
    (only in the asymptotic regime: small, fast-shrinking steps)."""
    if step > 1e-4 or step > 0.1 * prev_step:
        return False
    return step * step * (step / (prev_step * prev_step)) <= tol


def _evaluate(problem, x: list, square: bool):
    """``(M, cost, G)`` at the unknowns x: the weighted ``M = [J_w | r_w]``
    (:meth:`DKProblem.weighted_stacked`), the cost and (Gauss-Newton, not ``square``)
    ``G = M^T M``, which holds ``J_w^T J_w``, ``J_w^T r_w`` and ``r_w^T r_w``; None at a
    singular pose."""
    try:
        M = problem.weighted_stacked(x)
    except SingularPoseError:
        return None
    if square:
        rw = M[:, -1]
        return M, 0.5 * float(rw.dot(rw)), None
    G = M.T.dot(M)
    return M, 0.5 * G.item(-1), G


def _damped_step(J, rw, lam):
    """Levenberg-Marquardt step ``(A + lam diag(A)) dx = -g``, ``A = J^T J``, ``g = J^T r``;
    the step as a list, None if not solvable."""
    A, g = J.T @ J, J.T @ rw
    diag = np.diag(A) + 1e-12 * max(float(np.max(np.diag(A))), 1e-300)
    return _linear_solve(A + lam * np.diag(diag), -g)


def _iterate(problem: DKProblem, x0, opts: SolverOptions):
    """Gauss-Newton / Levenberg-Marquardt loop: ``(x, M, dx, iterations, converged, status)``
    (see :func:`_solve`).

    The unknowns and steps are Python lists (4 or 6 floats); numpy only for [J | r] and the
    linear solves.
    """
    budget, tol, max_step = opts.time_budget, opts.step_tol, opts.max_step
    min_step = min(max_step)
    start = time.perf_counter() if budget is not None else 0.0
    x, lam = (x0.tolist() if isinstance(x0, np.ndarray) else list(x0)), 0.0
    square = problem.n_measurements == len(x)
    first = _evaluate(problem, x, square)
    if first is None:
        raise SingularPoseError(f"the guess is a singular pose of the cable geometry: {x0}")
    M, cost, G = first
    status = None
    prev_step = math.inf  # size of the last full (undamped, unclipped) Newton step
    it = 0
    for it in range(1, opts.max_iterations + 1):
        if G is None:  # Newton step J_w dx = -r_w (square) or Gauss-Newton from G = M^T M
            dx = _linear_solve(M[:, :-1], M[:, -1], True)
        else:
            dx = _linear_solve(G[:-1, :-1], G[:-1, -1], True)
        step = max(map(abs, dx)) if dx is not None else math.inf
        zero_residual = square or cost <= 1e-12  # Newton / GN converge quadratically
        if step <= tol or (zero_residual and _quadratic_stop(step, prev_step, tol)):
            return [a + b for a, b in zip(x, dx)], M, dx, it, True, "converged"
        if budget is not None and time.perf_counter() - start > budget:
            status = f"time budget of {budget:g} s exceeded"
            break
        if lam > 0.0 or dx is None:  # Levenberg-Marquardt
            lam = max(lam, 1e-9)
            dx = _damped_step(M[:, :-1], M[:, -1], lam)
            if dx is None:
                status = "linear system not solvable (singular Jacobian)"
                break
            clipped = _clip(dx, max_step)
        else:  # inside the trust region for sure when sqrt(3) max|dx_i| <= min(max_step)
            clipped = dx if step * _SQRT3 <= min_step else _clip(dx, max_step)
        trial_x = [a + b for a, b in zip(x, clipped)]
        trial = _evaluate(problem, trial_x, square)
        if trial is not None and trial[1] <= cost * (1.0 + 1e-12) + 1e-300:
            full = lam == 0.0 and clipped is dx
            x, (M, cost, G) = trial_x, trial
            prev_step = step if full else math.inf
            lam = 0.0 if lam < 1e-7 else lam / 10.0
        else:
            lam = lam * 10.0 if lam > 0.0 else 1e-6
            if lam > 1e16:
                status = "damping exhausted: no descent direction (singular or flat problem)"
                break
    return x, M, None, it, False, status or f"no convergence in {opts.max_iterations} iterations"


def _solve(problem: DKProblem, x0, opts: SolverOptions) -> tuple:
    """:func:`_iterate` plus the square-system residual check: ``(x (list), M, dx,
    iterations, converged, status)``, ``M = [J_w | r_w]`` of the last evaluation and ``dx`` the
    applied final step (None if not converged); residuals and SVD left to :class:`DKResult`."""
    out = _iterate(problem, x0, opts)
    M, dx = out[1], out[2]
    if dx is not None and M.shape[0] + 1 == M.shape[1]:  # square: r_w + J_w dx must vanish
        if max(map(abs, M.dot([*dx, 1.0]).tolist())) > opts.square_residual_tol:
            status = "stopped at a local minimum of the cost, not a solution (residual not zero)"
            return (*out[:4], False, status)
    return out


def guess_to_rpy(robot, guess) -> np.ndarray:
    """A pose of the robot's parametrization as an RPY pose (6,)."""
    return _guess_rpy(robot, as_pose(guess, "guess")).copy()


def _guess_rpy(robot, guess: np.ndarray) -> np.ndarray:
    """:func:`guess_to_rpy` of a validated guess (the guess itself for an RPY robot)."""
    if robot.orientation.name == "rpy":
        return guess
    eps = get_orientation("rpy").from_matrix(robot.orientation.matrix(guess[3:]))
    return np.concatenate([guess[:3], eps])


def rpy_to_robot(robot, zeta_rpy, reference) -> np.ndarray:
    """An RPY pose in the robot's parametrization, angles shifted by 2 pi k nearest to
    ``reference`` (6,) (same rotation, continuous along a log)."""
    return _to_robot(robot, zeta_rpy.tolist(), np.asarray(reference, dtype=float).tolist())


def _to_robot(robot, zeta: list, ref: list) -> np.ndarray:
    if robot.orientation.name == "rpy":
        eps = zeta[3:]
    else:
        eps = robot.orientation.from_matrix(rpy_matrix(zeta[3:])).tolist()
    two_pi = 2.0 * math.pi
    eps = [e - two_pi * round((e - r) / two_pi) for e, r in zip(eps, ref[3:])]
    return np.array(zeta[:3] + eps)


@functools.lru_cache
def _names(unknowns: tuple) -> tuple[str, ...]:
    return tuple(RPY_NAMES[i] for i in unknowns)


def _solve_one(robot, problem: DKProblem, guess, opts: SolverOptions) -> DKResult:
    """Solve ``problem`` from ``guess`` (robot parametrization) into a :class:`DKResult`."""
    guess = np.asarray(guess, dtype=float)
    g = guess.tolist() if guess.shape == (6,) else [math.nan]
    if not math.isfinite(sum(g)):  # cheap check first; as_pose raises the usual errors
        as_pose(guess, "guess")
        raise ConfigurationError(f"guess: expected shape (6,), got {guess.shape}")
    if robot.orientation.name != "rpy":
        g = _guess_rpy(robot, guess).tolist()
    out = _solve(problem, [g[i] for i in problem.unknowns], opts)
    return _result(robot, problem, out, guess, g, opts)


def _result(robot, problem, out, guess, g: list, opts) -> DKResult:
    """:class:`DKResult` of :func:`_solve` output ``out`` (checks ``max_offset``); ``out[1]``
    is the solver's last ``M`` and ``out[2]`` its step ``dx`` (see :class:`DKResult`)."""
    x, M, dx, it, converged, status = out
    arrays = (M, dx, problem.inv_std)
    zeta = problem.pose_list(x)
    offset = (math.dist(zeta[:3], g[:3]), rpy_rotation_angle(g[3:], zeta[3:]))
    if converged and opts.max_offset is not None:
        if offset[0] > opts.max_offset[0] or offset[1] > opts.max_offset[1]:
            converged = False
            status = (
                f"solution far from the guess ({offset[0]:.3g} m, {math.degrees(offset[1]):.3g}"
                " deg > max_offset): possibly another solution branch; give a better guess"
            )
    if robot.orientation.name == "rpy":
        ref = g  # the RPY guess is the guess
        eps = zeta[3:]
    else:
        ref = guess.tolist()
        eps = robot.orientation.from_matrix(rpy_matrix(zeta[3:])).tolist()
    two_pi = 2.0 * math.pi
    eps = [e - two_pi * round((e - q) / two_pi) for e, q in zip(eps, ref[3:])]
    return DKResult(
        np.array(zeta[:3] + eps),
        np.array(zeta),
        converged,
        it,
        arrays,
        status,
        problem.sensors,
        _names(problem.unknowns),
        problem.blocks,
        dict(problem.std),
        offset,
        opts.near_singular,
    )


def raise_if_failed(result: DKResult) -> None:
    """SingularPoseError (near-singular) or ConvergenceError (not converged, diagnostics)."""
    if result.singular:
        raise SingularPoseError(f"direct kinematics: {result.status}")
    if not result.converged:
        raise ConvergenceError(f"direct kinematics: {result.status}", diagnostics=result)


class DKSolver:
    """A prepared solver for one robot, sensor set and weights, for control loops.

    ``DKSolver(robot, sensors=("lengths", "roll_pitch")).solve(guess, lengths=...,
    roll_pitch=...)`` gives the same result as :func:`direct_kinematics` without re-validating
    the weights and options at every sample.
    """

    def __init__(
        self,
        robot,
        sensors=("lengths", "roll_pitch"),
        weights=None,
        roll_pitch_mode: str = "fixed",
        raise_on_failure: bool = False,
        **options,
    ):
        n = robot.n_cables
        dummy = {"lengths": np.ones(n), "swivel": np.ones(n), "roll_pitch": np.zeros(2)}
        unknown = sorted(set(sensors) - set(dummy))
        if unknown:
            raise ConfigurationError(f"sensors: unknown {unknown}; use {tuple(dummy)}")
        given = {k: v for k, v in dummy.items() if k in sensors}
        self.robot, self.opts = robot, SolverOptions(**options)
        self.raise_on_failure = raise_on_failure
        self.template = DKProblem(robot, **given, weights=weights, roll_pitch_mode=roll_pitch_mode)

    def solve(self, guess, lengths=None, swivel=None, roll_pitch=None) -> DKResult:
        """Pose nearest to ``guess`` (6,) from this solver's sensors (see direct_kinematics)."""
        problem = self.template.with_measurements(lengths, swivel, roll_pitch)
        result = _solve_one(self.robot, problem, guess, self.opts)
        if self.raise_on_failure:
            raise_if_failed(result)
        return result


def _cached_kinematics(robot) -> LeanKinematics:
    """The :class:`LeanKinematics` of ``robot`` cached on it (rebuilt if its anchors or pulleys
    are replaced; geometry arrays changed in place are not detected)."""
    p_PA, pulleys = robot.p_PA, robot.pulleys
    cached = getattr(robot, "_dk_lean_kinematics", None)
    if cached is None or cached[0] is not p_PA or cached[1] is not pulleys:
        cached = (p_PA, pulleys, LeanKinematics(robot))
        try:
            robot._dk_lean_kinematics = cached
        except AttributeError:  # no instance attributes (slots, frozen): no cache
            pass
    return cached[2]


def _problem(robot, lengths, swivel, roll_pitch, weights, mode, kinematics) -> DKProblem:
    """``DKProblem(...)``; with default weights and a reusable ``kinematics``, the measurements
    of a template of the sensor set (built and validated once, kept by ``kinematics``)."""
    if weights is not None or kinematics is None or robot.n_cables != kinematics.n:
        return DKProblem(robot, lengths, swivel, roll_pitch, weights, mode, kinematics)
    key = (lengths is not None, swivel is not None, roll_pitch is not None, mode)
    template = kinematics.templates.get(key)
    if template is None:
        ones, zeros = np.ones(kinematics.n), np.zeros(2)
        dummy = [ones if key[0] else None, ones if key[1] else None, zeros if key[2] else None]
        try:
            template = DKProblem(robot, *dummy, None, mode, kinematics)
        except ConfigurationError:  # raised by the real values, in DKProblem's order
            return DKProblem(robot, lengths, swivel, roll_pitch, weights, mode, kinematics)
        kinematics.templates[key] = template
    return template.with_measurements(lengths, swivel, roll_pitch)


def direct_kinematics(
    robot,
    guess,
    lengths=None,
    swivel=None,
    roll_pitch=None,
    weights=None,
    *,
    roll_pitch_mode: str = "fixed",
    raise_on_failure: bool = False,
    kinematics: LeanKinematics | None = None,
    **options,
) -> DKResult:
    """Pose from cable lengths, swivel angles and/or roll-pitch, nearest to ``guess``.

    Parameters
    ----------
    robot : :class:`~cdpr_pin.model.robot.Robot`.
    guess : (6,) pose in the robot's parametrization [m, rad] (e.g. the previous sample).
    lengths : (n,) cable lengths [m] (Eq. 2.23); swivel : (n,) absolute swivel angles [rad]
        (Eq. 2.10, residuals wrapped to (-pi, pi]); roll_pitch : (2,) RPY roll, pitch [rad].
    weights : dict of sensor standard deviations, keys ``lengths`` [m], ``swivel`` [rad] and
        ``roll_pitch`` [rad] (scalar or per measurement; default ``dk_problem.DEFAULT_STD``);
        residuals are divided by them.
    roll_pitch_mode : "fixed" imposes the measured roll/pitch (unknowns x, y, z, yaw; the
        thesis's Eqs. 4.33, 4.48) or "weighted" treats them as soft measurements (6 unknowns).
    raise_on_failure : raise :class:`ConvergenceError` / :class:`SingularPoseError` instead of
        returning a result with ``converged``/``singular`` flags.
    kinematics : a reusable :class:`LeanKinematics` of ``robot``; by default one cached on the
        robot (private attribute, built on first use; the robot's geometry is taken as
        immutable after construction: an in-place change of its arrays is not seen).
    **options : fields of :class:`SolverOptions` (max_iterations, step_tol, time_budget,
        max_step, max_offset, near_singular).

    Returns
    -------
    DKResult
    """
    opts = SolverOptions(**options) if options else _DEFAULTS
    if kinematics is None:
        kinematics = _cached_kinematics(robot)
    problem = _problem(robot, lengths, swivel, roll_pitch, weights, roll_pitch_mode, kinematics)
    result = _solve_one(robot, problem, guess, opts)
    if raise_on_failure:
        raise_if_failed(result)
    return result
