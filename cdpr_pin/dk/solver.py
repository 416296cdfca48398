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
   rad); in that quadratic regime a larger step converges too when the error it leaves is
   below both ``step_tol`` and ``tolerance`` sd (:func:`converged_step`). The step is
   applied; the reported residual is ``r_w + J_w dx``.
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
import os
import weakref
from collections.abc import Mapping, Sequence
from importlib.util import find_spec
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from cdpr_pin.dk.assess import finish
from cdpr_pin.dk.iteration import converged_step, iterate
from cdpr_pin.dk.options import DEFAULTS, SolverOptions, with_bounds
from cdpr_pin.dk.problem import SENSORS, DKProblem, kernel
from cdpr_pin.dk.result import DKResult, raise_if_failed
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.kinematics.fast import FastKinematics
from cdpr_pin.kinematics.orientation import convert_pose
from cdpr_pin.model.robot import as_pose

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot

#: Whether lengths/swivel + imposed roll/pitch solves without bounds or time budget run the
#: compiled loop of :mod:`cdpr_pin.dk.compiled` (numba installed and the environment variable
#: ``CDPR_PIN_NUMBA`` not ``0``); the pure-Python loop otherwise (same results).
COMPILED = find_spec("numba") is not None and os.environ.get("CDPR_PIN_NUMBA", "1") != "0"

__all__ = [
    "COMPILED",
    "DKResult",
    "DKSolver",
    "SolverOptions",
    "converged_step",
    "direct_kinematics",
    "finish",
    "iterate",
    "rpy_guess",
    "solve_loop",
    "solve_problem",
]


def rpy_guess(robot: Robot, guess: ArrayLike) -> tuple[np.ndarray, list]:
    """Validated guess (6,) and its RPY pose as a list."""
    guess = np.asarray(guess, dtype=float)
    g = guess.tolist() if guess.shape == (6,) else [math.nan]
    if not math.isfinite(sum(g)):  # cheap check first; as_pose raises the usual errors
        as_pose(guess, "guess")
        raise ConfigurationError(f"guess: expected shape (6,), got {guess.shape}")
    if robot.orientation.name != "rpy":
        g = convert_pose(guess, robot.orientation, "rpy").tolist()
    return guess, g


_COMPILED_MODULE: ModuleType | None = None


def _import_compiled() -> ModuleType:
    """:mod:`cdpr_pin.dk.compiled`, imported on first use (it imports numba, ~0.5 s)."""
    global _COMPILED_MODULE
    from cdpr_pin.dk import compiled

    _COMPILED_MODULE = compiled
    return compiled


def solve_problem(
    robot: Robot,
    problem: DKProblem,
    guess: ArrayLike,
    opts: SolverOptions = DEFAULTS,
    bounds: list[Any] | None = None,
) -> DKResult:
    """Solve ``problem`` from ``guess`` (robot parametrization, (6,)): :func:`solve_loop` then
    :func:`finish`. ``bounds`` overrides ``opts.bounds`` (index triples of the unknowns)."""
    guess, g = rpy_guess(robot, guess)
    out, pre = solve_loop(problem, [g[i] for i in problem.unknowns], opts, bounds)
    return finish(robot, problem, out, g, guess, opts, pre)


def solve_loop(
    problem: DKProblem, x0: list, opts: SolverOptions, bounds: list | None = None
) -> tuple:
    """``(out, pre)``: the output of :func:`iterate` from the unknowns ``x0`` (list), by the
    compiled loop of :mod:`cdpr_pin.dk.compiled` where it applies (:data:`COMPILED`; then
    ``pre`` holds the numbers of the checks for :func:`finish`), else by :func:`iterate`
    (``pre`` None)."""
    if COMPILED and problem.fixed == "roll_pitch":
        compiled = _COMPILED_MODULE or _import_compiled()
        if compiled.applicable(problem, opts):
            return compiled.solve(problem, x0, opts, bounds)
    return iterate(problem, x0, opts, bounds), None


class DKSolver:
    """A prepared solver for one robot, sensor set and weights (explicit prepared state: the
    kernel and the problem template are built once), for control loops and series.

    ``DKSolver(robot, sensors=("lengths", "roll_pitch")).solve(guess, lengths=...,
    roll_pitch=...)`` gives the same result as :func:`direct_kinematics`.
    """

    def __init__(
        self,
        robot: Robot,
        sensors: Sequence[str] = ("lengths", "roll_pitch"),
        weights: Mapping[str, Any] | None = None,
        roll_pitch_mode: str = "fixed",
        raise_on_failure: bool = False,
        kinematics: FastKinematics | None = None,
        **options: Any,
    ) -> None:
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
        if COMPILED and self.template.fixed == "roll_pitch":
            _ = self.template.tilt_array  # prepared once, shared by the per-sample problems

    def problem(
        self,
        lengths: ArrayLike | None = None,
        swivel: ArrayLike | None = None,
        roll_pitch: ArrayLike | None = None,
        attitude: ArrayLike | None = None,
    ) -> DKProblem:
        """The template with these measurement values."""
        return self.template.with_measurements(lengths, swivel, roll_pitch, attitude)

    def solve(
        self,
        guess: ArrayLike,
        lengths: ArrayLike | None = None,
        swivel: ArrayLike | None = None,
        roll_pitch: ArrayLike | None = None,
        attitude: ArrayLike | None = None,
        bounds: Mapping[str, tuple[float, float]] | None = None,
    ) -> DKResult:
        """Pose nearest to ``guess`` (6,) from this solver's sensors (see direct_kinematics);
        ``bounds`` ({name: (low, high)}) replaces the options' bounds for this solve."""
        problem = self.template.with_measurements(lengths, swivel, roll_pitch, attitude)
        opts = self.opts
        if bounds is not None:
            opts = with_bounds(opts, bounds)
        result = solve_problem(self.robot, problem, guess, opts)
        if self.raise_on_failure:
            raise_if_failed(result)
        return result


#: the one-shot DK's problem templates, per kernel (weakly: they go with the robot's kernel)
#: then per sensor set and mode; owned by this module, never written onto the kernel
_TEMPLATES: weakref.WeakKeyDictionary[FastKinematics, dict[tuple, DKProblem]] = (
    weakref.WeakKeyDictionary()
)


def _one_shot_problem(
    robot: Robot,
    lengths: ArrayLike | None,
    swivel: ArrayLike | None,
    roll_pitch: ArrayLike | None,
    weights: Mapping[str, Any] | None,
    mode: str,
    kinematics: FastKinematics | None,
    attitude: ArrayLike | None,
) -> DKProblem:
    """``DKProblem(...)``; with default weights, these measurements in the problem template of
    the sensor set (built and validated once per kernel, sensor set and mode, as
    :class:`DKSolver` does; the kernel is the robot's read-only prepared state)."""
    kin = kinematics if kinematics is not None else kernel(robot)
    if weights is not None:
        return DKProblem(robot, lengths, swivel, roll_pitch, weights, mode, kin, attitude)
    given = (lengths is not None, swivel is not None, roll_pitch is not None)
    key = (*given, attitude is not None, mode)
    templates = _TEMPLATES.setdefault(kin, {})
    template = templates.get(key)
    if template is None or template.robot is not robot:
        template = DKProblem(robot, lengths, swivel, roll_pitch, None, mode, kin, attitude)
        templates[key] = template  # valid: DKProblem raised otherwise
    return template.with_measurements(lengths, swivel, roll_pitch, attitude)


def direct_kinematics(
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
    kinematics: FastKinematics | None = None,
    **options: Any,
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
    kinematics : the scalar kernel of ``robot`` (default its cached ``robot.fast_kinematics``).
    **options : fields of :class:`SolverOptions`.
    """
    opts = SolverOptions(**options) if options else DEFAULTS
    problem = _one_shot_problem(
        robot, lengths, swivel, roll_pitch, weights, roll_pitch_mode, kinematics, attitude
    )
    result = solve_problem(robot, problem, guess, opts)
    if raise_on_failure:
        raise_if_failed(result)
    return result
