"""Direct kinematics (DK) of an under-actuated CDPR with redundant measurements (thesis Ch. 4).

For given cable lengths the pose of an n < 6 cable robot is undetermined; extra sensors close
the problem (Ch. 4 intro, Secs. 4.2-4.3). Measurements (see :mod:`cdpr_pin.dk_problem`): cable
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
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg.lapack import dgesdd as _gesdd
from scipy.linalg.lapack import dgesv as _gesv

from .dk_problem import DKProblem, LeanKinematics, rpy_matrix, rpy_rotation_angle
from .exceptions import ConfigurationError, ConvergenceError, SingularPoseError
from .orientation import get as get_orientation
from .robot import as_pose

__all__ = [
    "DKResult",
    "DKSolver",
    "direct_kinematics",
    "guess_to_rpy",
    "rpy_to_robot",
    "solve_problem",
]

RPY_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class SolverOptions:
    """Iteration limits and safeguards shared by the single, log and batch solvers."""

    max_iterations: int = 30
    step_tol: float = 1e-10  # [m or rad] on the undamped Gauss-Newton step
    time_budget: float | None = None  # [s] per solve
    max_step: tuple[float, float] = (0.1, 0.25)  # per-iteration trust region [m, rad]
    max_offset: tuple[float, float] | None = (0.5, math.pi / 2)  # from the guess [m, rad]
    near_singular: float = 1e4  # condition number of the weighted Jacobian
    square_residual_tol: float = 1e-6  # square systems: max |weighted residual| of a solution


_DEFAULTS = SolverOptions()
_SQRT3 = math.sqrt(3.0)


@dataclass(slots=True)
class DKResult:
    """Outcome of one direct-kinematics solve (a plain record; slots, not frozen, for speed).

    ``zeta`` is in the robot's parametrization, ``zeta_rpy`` in RPY (the solver's unknowns).
    ``sensors`` are the sensors used; ``residual`` (m,) is ``h(zeta) - y`` stacked over the
    residual blocks [m, rad] (``residuals``: per block; fixed roll/pitch has no block),
    ``weighted_residual`` the same divided by the standard deviations ``std``;
    ``cost = 1/2 ||weighted_residual||^2``. ``condition`` and ``singular_values`` are those of
    ``jacobian``, the weighted Jacobian of the unknowns ``unknowns`` at the solution.
    """

    zeta: np.ndarray
    zeta_rpy: np.ndarray
    converged: bool
    iterations: int
    residual: np.ndarray
    weighted_residual: np.ndarray
    cost: float
    condition: float
    singular_values: np.ndarray
    singular: bool
    status: str
    sensors: tuple[str, ...]
    unknowns: tuple[str, ...]
    residuals: dict = field(repr=False)
    std: dict = field(repr=False)
    jacobian: np.ndarray = field(repr=False)
    offset_from_guess: tuple[float, float] = (0.0, 0.0)  # position [m], rotation [rad]

    @property
    def ok(self) -> bool:
        """Converged near the guess and not near-singular."""
        return self.converged and not self.singular

    @property
    def estimate_std(self) -> np.ndarray:
        """First-order standard deviations of the unknowns [m, rad] given the sensors' ``std``:
        ``sqrt(diag((J_w^T J_w)^-1))``; inf when the system is singular."""
        if not self.condition < 1e12:
            return np.full(len(self.unknowns), np.inf)
        return np.sqrt(np.diag(np.linalg.inv(self.jacobian.T @ self.jacobian)))

    @property
    def residual_norm(self) -> float:
        """2-norm of the weighted residual (dimensionless, in standard deviations)."""
        return float(np.sqrt(2.0 * self.cost))


def _clip(dx: list, max_step) -> list:
    """Scale the step into the trust region ``|dp| <= max_step[0], |d angles| <= max_step[1]``
    (position = first 3 unknowns, angles = the others); ``dx`` itself when inside."""
    dp, da = math.hypot(*dx[:3]), math.hypot(*dx[3:])
    scale = min(1.0, max_step[0] / dp if dp > 0 else 1.0, max_step[1] / da if da > 0 else 1.0)
    return [v * scale for v in dx] if scale < 1.0 else dx


def _linear_solve(A, b):
    """Solution of A x = b (LAPACK gesv, no numpy wrapper overhead) as a list, None if
    singular."""
    x, info = _gesv(A, b)[2:]
    x = x.tolist()
    if info != 0 or not math.isfinite(sum(x)):
        return None
    return x


def _quadratic_stop(step: float, prev_step: float, tol: float) -> bool:
    """Newton converges quadratically, ``e_{k+1} ~ C e_k^2``: with ``C`` estimated from the last
    two full steps, stop when the error left after this step, ``C step^2``, is below ``tol``
    (only in the asymptotic regime: small, fast-shrinking steps)."""
    if step > 1e-4 or step > 0.1 * prev_step:
        return False
    return step * step * (step / (prev_step * prev_step)) <= tol


def _evaluate(problem, x: list, square: bool):
    """``(A, M, cost, G)`` at the unknowns x: ``A = [J | r]`` (:meth:`DKProblem.stacked`), the
    weighted ``M = [J_w | r_w]``, the cost and (Gauss-Newton, not ``square``) ``G = M^T M``,
    which holds ``J_w^T J_w``, ``J_w^T r_w`` and ``r_w^T r_w``; None at a singular pose."""
    try:
        A = problem.stacked(x)
    except SingularPoseError:
        return None
    M = A * problem._inv_std_col
    if square:
        rw = M[:, -1]
        return A, M, 0.5 * float(rw.dot(rw)), None
    G = M.T @ M
    return A, M, 0.5 * float(G[-1, -1]), G


def _damped_step(J, rw, lam):
    """Levenberg-Marquardt step ``(A + lam diag(A)) dx = -g``, ``A = J^T J``, ``g = J^T r``;
    the step as a list, None if not solvable."""
    A, g = J.T @ J, J.T @ rw
    diag = np.diag(A) + 1e-12 * max(float(np.max(np.diag(A))), 1e-300)
    return _linear_solve(A + lam * np.diag(diag), -g)


def _newton_step(M, G):
    """Newton step ``J_w dx = -r_w`` of ``M = [J_w | r_w]`` (square) or Gauss-Newton step
    ``J_w^T J_w dx = -J_w^T r_w`` from ``G = M^T M``; a list or None."""
    if G is None:
        return _linear_solve(M[:, :-1], -M[:, -1])
    return _linear_solve(G[:-1, :-1], -G[:-1, -1])


def _iterate(problem: DKProblem, x0: np.ndarray, opts: SolverOptions):
    """Gauss-Newton / Levenberg-Marquardt loop: (x, r, rw, J, iterations, converged, status).

    The unknowns and steps are Python lists (4 or 6 floats); numpy only for [J | r] and the
    linear solves.
    """
    budget, tol, max_step = opts.time_budget, opts.step_tol, opts.max_step
    min_step = min(max_step)
    start = time.perf_counter() if budget is not None else 0.0
    x, lam = x0.tolist(), 0.0
    square = problem.n_measurements == len(x)
    first = _evaluate(problem, x, square)
    if first is None:
        raise SingularPoseError(f"the guess is a singular pose of the cable geometry: {x0}")
    A, M, cost, G = first
    status = f"no convergence in {opts.max_iterations} iterations"
    prev_step = math.inf  # size of the last full (undamped, unclipped) Newton step
    it = 0
    for it in range(1, opts.max_iterations + 1):
        dx = _newton_step(M, G)
        step = max(map(abs, dx)) if dx is not None else math.inf
        zero_residual = square or cost <= 1e-12  # Newton / GN converge quadratically
        if step <= tol or (zero_residual and _quadratic_stop(step, prev_step, tol)):
            rw = M @ np.array([*dx, 1.0])  # r_w + J_w dx
            x = np.array([a + b for a, b in zip(x, dx)])
            return x, rw / problem.inv_std, rw, M[:, :-1].copy(), it, True, "converged"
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
        if trial is not None and trial[2] <= cost * (1.0 + 1e-12) + 1e-300:
            full = lam == 0.0 and clipped is dx
            x, (A, M, cost, G) = trial_x, trial
            prev_step = step if full else math.inf
            lam = 0.0 if lam < 1e-7 else lam / 10.0
        else:
            lam = lam * 10.0 if lam > 0.0 else 1e-6
            if lam > 1e16:
                status = "damping exhausted: no descent direction (singular or flat problem)"
                break
    return np.array(x), A[:, -1].copy(), M[:, -1].copy(), M[:, :-1].copy(), it, False, status


def solve_problem(problem: DKProblem, x0, opts: SolverOptions = _DEFAULTS) -> dict:
    """Run the solver on a :class:`DKProblem` from unknowns ``x0``; a dict of raw results."""
    x, r, rw, J, it, converged, status = _iterate(problem, np.asarray(x0, dtype=float), opts)
    sv = _gesdd(J, compute_uv=0)[1]
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    if (
        converged
        and J.shape[0] == J.shape[1]
        and max(map(abs, rw.tolist())) > opts.square_residual_tol
    ):
        converged = False
        status = "stopped at a local minimum of the cost, not a solution (residual not zero)"
    singular = not cond <= opts.near_singular
    if singular:
        status += f"; near-singular system (condition number {cond:.3g})"
    return dict(
        x=x,
        r=r,
        rw=rw,
        J=J,
        iterations=it,
        converged=converged,
        status=status,
        sv=sv,
        condition=cond,
        singular=singular,
    )


def guess_to_rpy(robot, guess) -> np.ndarray:
    """A pose of the robot's parametrization as an RPY pose (6,)."""
    guess = as_pose(guess, "guess")
    if robot.orientation.name == "rpy":
        return guess.copy()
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


def _offset(guess: list, zeta: list) -> tuple[float, float]:
    """Position [m] and rotation [rad] distances of two RPY poses (lists)."""
    return math.dist(zeta[:3], guess[:3]), rpy_rotation_angle(guess[3:], zeta[3:])


def build_result(robot, problem, raw: dict, guess, guess_rpy, opts) -> DKResult:
    """Assemble a :class:`DKResult` from :func:`solve_problem` output (checks ``max_offset``)."""
    zeta_rpy = problem.pose(raw["x"])
    zeta = zeta_rpy.tolist()
    offset = _offset(guess_rpy.tolist(), zeta)
    converged, status = raw["converged"], raw["status"]
    if converged and opts.max_offset is not None:
        if offset[0] > opts.max_offset[0] or offset[1] > opts.max_offset[1]:
            converged = False
            status = (
                f"solution far from the guess ({offset[0]:.3g} m, {math.degrees(offset[1]):.3g}"
                " deg > max_offset): possibly another solution branch; give a better guess"
            )
    rw = raw["rw"]
    return DKResult(
        zeta=_to_robot(robot, zeta, np.asarray(guess, dtype=float).tolist()),
        zeta_rpy=zeta_rpy,
        converged=converged,
        iterations=raw["iterations"],
        residual=raw["r"],
        weighted_residual=rw,
        cost=0.5 * float(rw.dot(rw)),
        condition=raw["condition"],
        singular_values=raw["sv"],
        singular=raw["singular"],
        status=status,
        sensors=problem.sensors,
        unknowns=_names(problem.unknowns),
        residuals=problem.split(raw["r"]),
        std=dict(problem.std),
        jacobian=raw["J"],
        offset_from_guess=offset,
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
        guess_rpy = guess_to_rpy(self.robot, guess)
        raw = solve_problem(problem, problem.unknowns_of(guess_rpy), self.opts)
        result = build_result(self.robot, problem, raw, guess, guess_rpy, self.opts)
        if self.raise_on_failure:
            raise_if_failed(result)
        return result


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
    robot : :class:`~cdpr_pin.robot.Robot`.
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
    kinematics : a reusable :class:`LeanKinematics` of ``robot`` (saves ~10 us per call).
    **options : fields of :class:`SolverOptions` (max_iterations, step_tol, time_budget,
        max_step, max_offset, near_singular).

    Returns
    -------
    DKResult
    """
    opts = SolverOptions(**options) if options else _DEFAULTS
    problem = _problem(robot, lengths, swivel, roll_pitch, weights, roll_pitch_mode, kinematics)
    guess_rpy = guess_to_rpy(robot, guess)
    raw = solve_problem(problem, problem.unknowns_of(guess_rpy), opts)
    result = build_result(robot, problem, raw, np.asarray(guess, dtype=float), guess_rpy, opts)
    if raise_on_failure:
        raise_if_failed(result)
    return result
