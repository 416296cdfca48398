"""Direct kinematics (DK) of a cable robot from redundant measurements (thesis Ch. 4): the one
solver loop, used for single poses, series and logs (:mod:`cdpr_pin.dk.series`); the batch
(:mod:`cdpr_pin.dk.batch`) runs the same steps vectorized over samples.

For given cable lengths the pose of an n < 6 cable robot is undetermined; extra sensors close
the problem (Ch. 4 intro, Secs. 4.2-4.3): lengths (Eq. 2.23), absolute swivel angles
(Eq. 2.10), roll/pitch (inclinometers) or a full attitude (IMU), in any combination giving at
least as many equations as unknowns (n >= 6 cables: lengths alone). Weighted least squares
``min 1/2 sum_k ((h_k(zeta) - y_k) / sd_k)^2`` (:mod:`cdpr_pin.dk.problem`).

Steps (:func:`iterate`):

1. Gauss-Newton step ``dx`` (Newton for square systems) from the weighted ``[J_w | r_w]``.
2. Converged when the step is small *relative to the noise*: ``||J_w dx|| <= tolerance``
   (1e-4 sd; ``||J_w dx||`` is the step's size in standard deviations of the estimate). Where
   the residual is below that too (square systems, noise-free data: Newton converges
   quadratically) the error left after the step must also be below ``step_tol`` (1e-12 m or
   rad; :func:`converged_step`). The step is applied; the reported residual is
   ``r_w + J_w dx``.
3. Otherwise the step (Levenberg-Marquardt ``(A + lam diag A) dx = -g`` once a step failed)
   is clipped to the trust region (``max_step``: 0.1 m, 0.25 rad) and into ``bounds``, and
   accepted if the cost does not increase. When damping is exhausted the solve stops; it
   still counts as converged if the undamped step was below 1e-2 sd (the noise floor of
   real data).
4. Stops with a reason: ``max_iterations``, ``time_budget`` [s], iterates more than 3
   ``max_offset`` from the guess (diverging), a bound cutting the step three times in a row
   (the solution lies beyond it).

Then (:func:`finish`) the solution must lie within ``max_offset`` of the guess (0.5 m, 90 deg)
and inside ``bounds``, and the checks of :mod:`cdpr_pin.dk.checks` run: near-singular,
consistency (chi-square), ambiguity (another root close by). ``ok`` = converged and all pass.

Thesis notes (tested; docs/direct_kinematics.md): Eq. (2.1) prints ``Rx(psi)``; RPY is
``Rz(psi) Ry(theta) Rx(phi)`` and the inclinometer angles are its phi, theta whatever the
robot's parametrization; Secs. 4.2-4.3 call both 4 x 4 problems well posed: swivel +
roll/pitch is singular when all swivel axes are parallel, and both can have several exact
solutions a few degrees of yaw apart (flagged as ambiguous).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg.lapack import dgesv as _gesv

from cdpr_pin.dk import checks
from cdpr_pin.dk.problem import RPY_NAMES, SENSORS, DKProblem, from_rpy, kernel, to_rpy
from cdpr_pin.dk.result import DKResult, raise_if_failed
from cdpr_pin.exceptions import ConfigurationError, SingularPoseError
from cdpr_pin.kinematics.fast import LeanKinematics
from cdpr_pin.kinematics.spatial import rpy_rotation_angle
from cdpr_pin.model.robot import as_pose

__all__ = [
    "DKResult",
    "DKSolver",
    "SolverOptions",
    "converged_step",
    "direct_kinematics",
    "finish",
    "guess_to_rpy",
    "iterate",
    "rpy_to_robot",
    "solve_problem",
]


@dataclass(frozen=True)
class SolverOptions:
    """Iteration limits, tolerances and check thresholds shared by single, series and batch.

    ``bounds``: ``{name: (low, high)}`` on RPY coordinates ("x", "y", "z", "roll", "pitch",
    "yaw") [m, rad], e.g. ``{"yaw": (ref - pi/2, ref + pi/2)}``; stored as index triples.
    """

    max_iterations: int = 30
    tolerance: float = 1e-4  # [sd] on the Gauss-Newton step, ||J_w dx||
    step_tol: float = 1e-12  # [m or rad] zero-residual problems: error left after the step
    time_budget: float | None = None  # [s] per solve
    max_step: tuple[float, float] = (0.1, 0.25)  # per-iteration trust region [m, rad]
    max_offset: tuple[float, float] | None = (0.5, math.pi / 2)  # from the guess [m, rad]
    near_singular: float = 1e4  # condition number of the weighted Jacobian
    bounds: tuple = ()
    consistency_alpha: float = 1e-6  # chi-square test level
    channel_sd: float = 5.0  # [sd] standardized residual of one channel
    max_angle_sd: float = math.radians(10.0)  # [rad] ambiguity: sd of an angle
    max_position_sd: float = 0.1  # [m] ambiguity: sd of a position coordinate
    root_sd: float = 3.0  # [sd] ambiguity: another root this close
    probe: bool = True  # run the root probe of the ambiguity check
    _bounds: tuple = field(default=(), repr=False, compare=False)

    def __post_init__(self):
        if not isinstance(self.max_iterations, (int, np.integer)) or self.max_iterations < 1:
            raise ConfigurationError(f"max_iterations must be an integer >= 1, got "
                                     f"{self.max_iterations!r}")  # fmt: skip
        for name in ("tolerance", "near_singular", "consistency_alpha", "channel_sd", "root_sd"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigurationError(f"{name} must be a finite number > 0, got {value!r}")
        if self.time_budget is not None and not self.time_budget > 0:
            raise ConfigurationError(f"time_budget must be > 0 [s], got {self.time_budget!r}")
        for name in ("max_step", "max_offset"):
            value = getattr(self, name)
            if value is None and name == "max_offset":
                continue
            if len(tuple(value)) != 2 or not all(float(v) > 0 for v in value):
                raise ConfigurationError(f"{name} must be (position [m], angle [rad]) > 0")
            object.__setattr__(self, name, tuple(float(v) for v in value))
        object.__setattr__(self, "_bounds", _bound_triples(self.bounds))

    def bound_triples(self, unknowns) -> list:
        """``[(position in x, low, high)]`` of the bounded coordinates among ``unknowns``."""
        return [(unknowns.index(i), lo, hi) for i, lo, hi in self._bounds if i in unknowns]


def _bound_triples(bounds) -> tuple:
    items = bounds.items() if isinstance(bounds, dict) else bounds
    out = []
    for name, (lo, hi) in items:
        if name not in RPY_NAMES:
            raise ConfigurationError(f"bounds: unknown coordinate {name!r}; use {RPY_NAMES}")
        if not float(lo) < float(hi):
            raise ConfigurationError(f"bounds[{name!r}]: need low < high, got ({lo}, {hi})")
        out.append((RPY_NAMES.index(name), float(lo), float(hi)))
    return tuple(out)


_DEFAULTS = SolverOptions()
_SQRT3 = math.sqrt(3.0)


def _clip(dx: list, max_step) -> list:
    """Scale the step into the trust region ``|dp| <= max_step[0], |d angles| <= max_step[1]``
    (position = first 3 unknowns, angles = the others); ``dx`` itself when inside."""
    dp, da = math.hypot(*dx[:3]), math.hypot(*dx[3:])
    scale = min(1.0, max_step[0] / dp if dp > 0 else 1.0, max_step[1] / da if da > 0 else 1.0)
    return [v * scale for v in dx] if scale < 1.0 else dx


def _solve(A, b, negate: bool = False):
    """Solution of A x = b (LAPACK gesv) as a list (of -x with ``negate``), None if singular."""
    x, info = _gesv(A, b)[2:]
    x = x.tolist()
    if info != 0 or not math.isfinite(sum(x)):
        return None
    return [-v for v in x] if negate else x


def _evaluate(problem, x: list, square: bool):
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


def _gauss_newton(M, G):
    """Undamped step and its squared size in sd, ``||J_w dx||^2``; (None, inf) if singular."""
    if G is None:  # square: J_w dx = -r_w, so ||J_w dx|| = ||r_w||
        dx = _solve(M[:, :-1], M[:, -1], True)
        rw = M[:, -1]
        return dx, float(rw.dot(rw))
    dx = _solve(G[:-1, :-1], G[:-1, -1], True)
    if dx is None:
        return None, math.inf
    return dx, -sum(a * b for a, b in zip(dx, G[:-1, -1].tolist()))


def _damped(M, G, lam):
    """Levenberg-Marquardt step ``(A + lam diag(A)) dx = -g``; a list, None if not solvable."""
    J, rw = M[:, :-1], M[:, -1]
    A, g = (J.T @ J, J.T @ rw) if G is None else (G[:-1, :-1], G[:-1, -1])
    diag = np.diag(A) + 1e-12 * max(float(np.max(np.diag(A))), 1e-300)
    return _solve(A + lam * np.diag(diag), -g)


def _into_bounds(x: list, dx: list, bounds: list) -> list:
    """The step shortened per coordinate so that ``x + dx`` stays inside ``bounds``."""
    out = dx
    for i, lo, hi in bounds:
        if not lo <= x[i] + dx[i] <= hi:
            out = list(out) if out is dx else out
            out[i] = min(max(x[i] + dx[i], lo), hi) - x[i]
    return out


def converged_step(dec2, cost, step, prev_step, opts: SolverOptions) -> bool:
    """The stopping rule (step 2 of the module doc) on the Gauss-Newton step of size ``step``
    (max |dx|) and ``dec2 = ||J_w dx||^2``: the step is below ``tolerance`` sd, and, if the
    residual itself is below that (a zero-residual problem: square systems, noise-free data,
    where Newton converges quadratically), the error left after it is below ``step_tol``:
    ``step <= step_tol`` or ``C step^2 <= step_tol`` with ``C = step / prev_step^2`` from the
    last full step (``step <= 1e-4``, ``step <= prev_step / 10``)."""
    tol2 = opts.tolerance * opts.tolerance
    if not dec2 <= tol2:
        return False
    if 2.0 * cost > tol2 or step <= opts.step_tol:
        return True  # noise-limited: further steps change the estimate by < tolerance sd
    if step > 1e-4 or step > 0.1 * prev_step:
        return False
    return step * step * (step / (prev_step * prev_step)) <= opts.step_tol


def iterate(problem: DKProblem, x0: list, opts: SolverOptions, bounds=None) -> tuple:
    """The Gauss-Newton / Levenberg-Marquardt loop (module doc, steps 1-4).

    Returns ``(x, M, G, dx, iterations, converged, status)``: the unknowns (list), the last
    ``[J_w | r_w]`` and ``G = M^T M`` (None for square systems), the applied final step (None
    if not converged). Raises SingularPoseError when ``x0`` is a singular pose.
    """
    budget, max_step = opts.time_budget, opts.max_step
    start = time.perf_counter() if budget is not None else 0.0
    bounds = opts.bound_triples(problem.unknowns) if bounds is None else bounds
    x, lam, it, status, prev, pressed = list(x0), 0.0, 0, None, math.inf, 0
    square = problem.n_measurements == len(x)
    first = _evaluate(problem, x, square)
    if first is None:
        raise SingularPoseError(f"the guess is a singular pose of the cable geometry: {x0}")
    M, cost, G = first
    min_step = min(max_step)
    diverged = 3.0 * opts.max_offset[0] if opts.max_offset is not None else math.inf
    for it in range(1, opts.max_iterations + 1):
        dx, dec2 = _gauss_newton(M, G)
        if dx is not None and converged_step(dec2, cost, max(map(abs, dx)), prev, opts):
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
            step = dx if max(map(abs, dx)) * _SQRT3 <= min_step else _clip(dx, max_step)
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
            prev = max(map(abs, dx)) if lam == 0.0 and step is dx else math.inf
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


def _offset_reason(g: list, zeta: list, max_offset) -> str | None:
    """Why the solution is too far from the guess, or None (the rotation angle is bounded by
    the sum of the RPY angle changes: computed only when that bound exceeds the limit)."""
    if max_offset is None:
        return None
    dp = math.dist(g[:3], zeta[:3])
    da = sum(abs(a - b) for a, b in zip(g[3:], zeta[3:]))
    if dp <= max_offset[0] and da <= max_offset[1]:
        return None
    da = rpy_rotation_angle(g[3:], zeta[3:])
    if dp <= max_offset[0] and da <= max_offset[1]:
        return None
    return (
        f"solution far from the guess ({dp:.3g} m, {math.degrees(da):.3g} deg > max_offset): "
        "possibly another solution branch; give a better guess"
    )


def _bounds_reason(zeta: list, opts: SolverOptions) -> str | None:
    for i, lo, hi in opts._bounds:
        if not lo - 1e-12 <= zeta[i] <= hi + 1e-12:
            return f"solution outside the bounds of {RPY_NAMES[i]} ({zeta[i]:.4g} not in " \
                   f"[{lo:.4g}, {hi:.4g}]): another branch?"  # fmt: skip
    return None


def _probe(problem, x: list, V, lam, J, opts) -> float:
    """:func:`checks.root_distance` of the solution ``x`` (two residual evaluations)."""
    s, v = math.sqrt(lam[0]), V[:, 0]
    names = [RPY_NAMES[i] for i in problem.unknowns]
    delta = float(checks.probe_step(v, names, opts.max_step))
    u = J.dot(v) / s
    f = []
    for sign in (1.0, -1.0):
        try:
            f.append(float(u.dot(problem.weighted_residual(np.add(x, sign * delta * v)))))
        except SingularPoseError:  # the probe left the regular workspace: no root there
            f.append(sign * s * delta)
    return float(checks.root_distance(s, delta, f[0], f[1], opts.root_sd))


def finish(robot, problem: DKProblem, out: tuple, g: list, guess, opts) -> DKResult:
    """:class:`DKResult` of :func:`iterate`'s output ``out`` from the RPY guess ``g`` (list;
    ``guess``: the robot-parametrization guess, for angle continuity): residuals, spectral
    diagnostics and the checks of :mod:`cdpr_pin.dk.checks`."""
    x, M, G, dx, it, converged, status = out
    J = M[:, :-1]
    rw = M[:, -1] if dx is None else M.dot([*dx, 1.0])  # r_w + J_w dx
    lam, V, std = checks.spectral(G[:-1, :-1] if G is not None else J.T @ J)
    sv = np.sqrt(lam[::-1])
    singular = not sv[0] <= opts.near_singular * sv[-1]
    zeta = problem.pose_list(x)
    reasons = [] if converged else [status]
    if converged:
        for reason in (_offset_reason(g, zeta, opts.max_offset), _bounds_reason(zeta, opts)):
            if reason:
                converged = False
                reasons.append(reason)
    if singular:
        reasons.append(f"near-singular system (condition number {_cond(sv):.3g})")
        std = np.full(len(x), math.inf)
    consistent, ambiguous, distance = True, False, math.inf
    dof = problem.n_measurements - len(x)
    if converged and not singular:
        chi2 = float(rw.dot(rw))
        if dof > 0 and (chi2 > dof or float(np.max(np.abs(rw))) > opts.channel_sd * 0.5):
            z = checks.standardized(J, rw, V, lam)
            reason = checks.consistency_reason(
                chi2, dof, z, problem.channels, opts.consistency_alpha, opts.channel_sd
            )
            if reason:
                consistent = False
                reasons.append(reason)
                std = std * math.sqrt(max(1.0, chi2 / dof))
        if opts.probe:
            distance = _probe(problem, x, V, lam, J, opts)
        names = [RPY_NAMES[i] for i in problem.unknowns]
        reason = checks.ambiguity_reason(std, names, distance, opts)
        if reason:
            ambiguous = True
            reasons.append(reason)
    ok = not reasons
    zeta_arr = np.array(zeta)
    return DKResult(
        zeta=zeta_arr if robot.orientation.name == "rpy" else from_rpy(robot, zeta_arr, guess),
        zeta_rpy=zeta_arr,
        ok=ok,
        status="converged" if ok else "; ".join(reasons),
        converged=converged,
        iterations=it,
        sensors=problem.sensors,
        unknowns=tuple(RPY_NAMES[i] for i in problem.unknowns),
        channels=problem.channels,
        weighted_residual=rw,
        sensor_std=1.0 / problem.inv_std,
        jacobian=J,
        singular_values=sv,
        std=std,
        guess_rpy=np.array(g),
        singular=singular,
        ambiguous=ambiguous,
        consistent=consistent,
        root_distance=distance,
    )


def _cond(sv) -> float:
    return float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf


def _rpy_guess(robot, guess) -> tuple[np.ndarray, list]:
    """Validated guess (6,) and its RPY pose as a list."""
    guess = np.asarray(guess, dtype=float)
    g = guess.tolist() if guess.shape == (6,) else [math.nan]
    if not math.isfinite(sum(g)):  # cheap check first; as_pose raises the usual errors
        as_pose(guess, "guess")
        raise ConfigurationError(f"guess: expected shape (6,), got {guess.shape}")
    if robot.orientation.name != "rpy":
        g = to_rpy(robot, guess).tolist()
    return guess, g


def solve_problem(robot, problem: DKProblem, guess, opts=_DEFAULTS, bounds=None) -> DKResult:
    """Solve ``problem`` from ``guess`` (robot parametrization, (6,)): :func:`iterate` then
    :func:`finish`. ``bounds`` overrides ``opts.bounds`` (index triples of the unknowns)."""
    guess, g = _rpy_guess(robot, guess)
    out = iterate(problem, [g[i] for i in problem.unknowns], opts, bounds)
    return finish(robot, problem, out, g, guess, opts)


def guess_to_rpy(robot, guess) -> np.ndarray:
    """A pose of the robot's parametrization as an RPY pose (6,)."""
    return np.array(to_rpy(robot, as_pose(guess, "guess")), dtype=float)


def rpy_to_robot(robot, zeta_rpy, reference) -> np.ndarray:
    """An RPY pose in the robot's parametrization, angles nearest to ``reference`` (6,)."""
    return from_rpy(robot, zeta_rpy, reference)


class DKSolver:
    """A prepared solver for one robot, sensor set and weights (explicit prepared state: the
    kernel and the problem template are built once), for control loops and series.

    ``DKSolver(robot, sensors=("lengths", "roll_pitch")).solve(guess, lengths=...,
    roll_pitch=...)`` gives the same result as :func:`direct_kinematics`.
    """

    def __init__(
        self,
        robot,
        sensors=("lengths", "roll_pitch"),
        weights=None,
        roll_pitch_mode: str = "fixed",
        raise_on_failure: bool = False,
        kinematics: LeanKinematics | None = None,
        **options,
    ):
        unknown = sorted(set(sensors) - set(SENSORS))
        if unknown:
            raise ConfigurationError(f"sensors: unknown {unknown}; use {SENSORS}")
        n = robot.n_cables
        dummy = {"lengths": np.ones(n), "swivel": np.ones(n), "roll_pitch": np.zeros(2)}
        dummy["attitude"] = np.zeros(3)
        given = {k: v for k, v in dummy.items() if k in sensors}
        self.robot, self.opts = robot, SolverOptions(**options)
        self.raise_on_failure = raise_on_failure
        kin = kinematics if kinematics is not None else kernel(robot)
        self.template = DKProblem(
            robot, **given, weights=weights, roll_pitch_mode=roll_pitch_mode, kinematics=kin
        )
        self.sensors = self.template.sensors

    def problem(self, lengths=None, swivel=None, roll_pitch=None, attitude=None) -> DKProblem:
        """The template with these measurement values."""
        return self.template.with_measurements(lengths, swivel, roll_pitch, attitude)

    def solve(
        self, guess, lengths=None, swivel=None, roll_pitch=None, attitude=None, bounds=None
    ) -> DKResult:
        """Pose nearest to ``guess`` (6,) from this solver's sensors (see direct_kinematics);
        ``bounds`` ({name: (low, high)}) replaces the options' bounds for this solve."""
        problem = self.template.with_measurements(lengths, swivel, roll_pitch, attitude)
        opts = self.opts
        if bounds is not None:
            opts = _with_bounds(opts, bounds)
        result = solve_problem(self.robot, problem, guess, opts)
        if self.raise_on_failure:
            raise_if_failed(result)
        return result


def _with_bounds(opts: SolverOptions, bounds) -> SolverOptions:
    new = object.__new__(SolverOptions)  # dataclasses.replace without re-validation
    new.__dict__.update(opts.__dict__)
    object.__setattr__(new, "bounds", bounds)
    object.__setattr__(new, "_bounds", _bound_triples(bounds))
    return new


def direct_kinematics(
    robot,
    guess,
    lengths=None,
    swivel=None,
    roll_pitch=None,
    weights=None,
    *,
    attitude=None,
    roll_pitch_mode: str = "fixed",
    raise_on_failure: bool = False,
    kinematics: LeanKinematics | None = None,
    **options,
) -> DKResult:
    """Pose from cable lengths, swivel angles, roll-pitch and/or attitude, nearest to ``guess``.

    Parameters
    ----------
    robot : :class:`~cdpr_pin.model.robot.Robot` (any number of cables).
    guess : (6,) pose in the robot's parametrization [m, rad] (e.g. the previous sample).
    lengths : (n,) cable lengths [m] (Eq. 2.23); swivel : (n,) absolute swivel angles [rad]
        (Eq. 2.10); roll_pitch : (2,) RPY roll, pitch [rad]; attitude : (3,) RPY roll, pitch,
        yaw [rad] (IMU).
    weights : dict of sensor standard deviations by sensor name [m or rad] (scalar or one per
        measurement; default :data:`cdpr_pin.dk.problem.DEFAULT_STD`).
    roll_pitch_mode : "fixed" imposes the measured angles (the thesis's Eqs. 4.33, 4.48) or
        "weighted" treats them as soft measurements (6 unknowns).
    raise_on_failure : raise :class:`~cdpr_pin.dk.result.DKError` (a ConvergenceError with the
        result as ``diagnostics``) instead of returning a result with ``ok=False``.
    kinematics : a reusable kernel of ``robot`` (default: ``robot.fast_kinematics`` if the
        robot has one, else built for this call; a :class:`DKSolver` keeps one).
    **options : fields of :class:`SolverOptions`.
    """
    opts = SolverOptions(**options) if options else _DEFAULTS
    problem = DKProblem(
        robot, lengths, swivel, roll_pitch, weights, roll_pitch_mode, kinematics, attitude
    )
    result = solve_problem(robot, problem, guess, opts)
    if raise_on_failure:
        raise_if_failed(result)
    return result
