"""From the solver loop's output to a :class:`~cdpr_pin.dk.result.DKResult`: residuals,
spectral diagnostics and the checks (:mod:`cdpr_pin.dk.checks`), plus two re-solves that only
run when needed:

* **confirmation**: a solution more than one trust region (``max_step``) from its guess is
  re-solved from the guess with a 4x smaller trust region; if that reaches another solution
  (both are roots near the guess) or none, the solution is ambiguous (not ok).
* **fault isolation**: when the consistency check rejects the data, every channel is dropped
  in turn (its sd multiplied by 1e6) and the problem re-solved from the guess; the channel
  whose removal leaves consistent data is named in the status ("without l_3 consistent").
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from cdpr_pin.dk import checks
from cdpr_pin.dk.iteration import iterate
from cdpr_pin.dk.options import SolverOptions
from cdpr_pin.dk.problem import RPY_NAMES, SENSORS, DKProblem
from cdpr_pin.dk.result import DKResult
from cdpr_pin.exceptions import SingularPoseError
from cdpr_pin.kinematics.orientation import convert_pose
from cdpr_pin.kinematics.spatial import rpy_rotation_angle
from cdpr_pin.model.coordinates import condition_number

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


__all__ = [
    "bounds_reason",
    "confirm",
    "finish",
    "isolate_fault",
    "offset",
    "offset_reason",
    "weakest_sign",
]


def offset(g: list, zeta: list, limit: float) -> tuple[float, float]:
    """Position distance [m] and a rotation angle [rad] between guess and solution; the angle
    is the cheap upper bound ``sum |d angles|`` unless that exceeds ``limit`` (then exact)."""
    dp = math.dist(g[:3], zeta[:3])
    g3, g4, g5 = g[3:]
    z3, z4, z5 = zeta[3:]
    da = abs(g3 - z3) + abs(g4 - z4) + abs(g5 - z5)
    if da > limit:
        da = rpy_rotation_angle(g[3:], zeta[3:])
    return dp, da


def offset_reason(dp: float, da: float, max_offset: tuple[float, float] | None) -> str | None:
    """Why the solution is too far from the guess, or None."""
    if max_offset is None or (dp <= max_offset[0] and da <= max_offset[1]):
        return None
    return (
        f"solution far from the guess ({dp:.3g} m, {math.degrees(da):.3g} deg > max_offset): "
        "possibly another solution branch; give a better guess"
    )


def bounds_reason(zeta: list, opts: SolverOptions) -> str | None:
    for i, lo, hi in opts.bound_index:
        if not lo - 1e-12 <= zeta[i] <= hi + 1e-12:
            return f"solution outside the bounds of {RPY_NAMES[i]} ({zeta[i]:.4g} not in " \
                   f"[{lo:.4g}, {hi:.4g}]): another branch?"  # fmt: skip
    return None


def weakest_sign(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """The eigenvector ``v`` with its largest entry positive (the probe direction's sign, the
    same in the compiled solve)."""
    return -v if v[np.argmax(np.abs(v))] < 0.0 else v


def _probe(
    problem: DKProblem,
    x: list,
    M: NDArray[np.float64],
    V: NDArray[np.float64],
    lam: Any,
    opts: SolverOptions,
    dx: list,
) -> float:
    """:func:`checks.root_distance` of the solution ``x`` (one extra evaluation at ``x + eps
    v``; ``M`` is at ``x - dx``), skipped when the curvature bound of
    :meth:`DKProblem.curvature_bound` over that segment proves no root is predicted."""
    s, v = math.sqrt(lam[0]), V[:, 0].tolist()
    if problem.fixed == "roll_pitch":  # unknowns x, y, z, yaw
        dp, da = math.hypot(v[0], v[1], v[2]), abs(v[3])
        sp, sa = math.hypot(dx[0], dx[1], dx[2]), abs(dx[3])
    else:
        pos, ang = problem.position_index, problem.angle_index
        dp, da = math.hypot(*[v[i] for i in pos]), math.hypot(*[v[i] for i in ang])
        sp, sa = math.hypot(*[dx[i] for i in pos]), math.hypot(*[dx[i] for i in ang])
    delta = min(opts.max_step[0] / dp if dp > 0 else math.inf,
                opts.max_step[1] / da if da > 0 else math.inf)  # fmt: skip
    eps = 0.1 * delta
    limit = min(2.0 * s / delta, 2.0 * s * s / opts.root_sd)  # |curvature| of a near root
    # the probe's secant runs from x - dx (M) to x + eps v: within eps |v| + |dx| of x
    if problem.curvature_bound(x, (dp, da), (eps * dp + sp, eps * da + sa)) < 0.999 * limit * eps:
        return math.inf  # |curvature| below the limit for sure: no root predicted
    hi, lo = max(v), min(v)
    if -lo > hi or (-lo == hi and v.index(lo) < v.index(hi)):  # weakest_sign on the list
        v = [-a for a in v]
    x_eps = [a + eps * b for a, b in zip(x, v)]
    try:
        M1 = problem.weighted_stacked(x_eps)
    except SingularPoseError:  # the probe left the regular workspace: no information
        return math.inf
    v.append(0.0)  # [v, 0]: M [v, 0] = J v
    Jv = M.dot(v)
    curvature = float(Jv.dot(M1.dot(v) - Jv)) / (s * eps)
    return checks.root_distance(s, curvature, delta, opts.root_sd)


def _consistency_reason(
    problem: DKProblem,
    J: NDArray[np.float64],
    rw: NDArray[np.float64],
    V: Any,
    lam: Any,
    pre: Any,
    chi2: float,
    opts: SolverOptions,
) -> str | None:
    """:func:`checks.consistency_reason` with the standardized residuals (of the compiled solve
    ``pre``, else from the eigen-decomposition ``(lam, V)``)."""
    if pre is not None:
        z, worst = pre.z, pre.worst
    elif lam[0] > 0.0:
        z, worst = checks.standardized_one(J, rw, V, lam)
    else:
        z, worst = checks.standardized(J, rw, V, lam), None
    dof = problem.n_measurements - len(problem.unknowns)
    return checks.consistency_reason(
        chi2, dof, z, problem.channels, opts.consistency_alpha, opts.channel_sd, worst
    )


def finish(
    robot: Robot,
    problem: DKProblem,
    out: tuple,
    g: list,
    guess: NDArray[np.float64],
    opts: SolverOptions,
    pre: Any = None,
) -> DKResult:
    """:class:`DKResult` of :func:`iterate`'s output ``out`` from the RPY guess ``g`` (list;
    ``guess``: the robot-parametrization guess, for angle continuity): residuals, spectral
    diagnostics and the checks of :mod:`cdpr_pin.dk.checks`. ``pre``: those numbers from the
    compiled solve (:class:`cdpr_pin.dk.compiled.Precomputed`), else computed here."""
    x, M, G, dx, it, converged, status = out
    J = M[:, :-1]
    if pre is None:
        rw = M[:, -1] if dx is None else M.dot([*dx, 1.0])  # r_w + J_w dx
        lam, V, std = checks.spectral_one((G if G is not None else M.T.dot(M))[:-1, :-1])
        sv, lam_list = np.sqrt(lam[::-1]), lam.tolist()
    else:
        rw, lam_list, V, std, sv = pre.rw, pre.lam, None, pre.std, pre.sv
        lam = None
    singular = not math.sqrt(lam_list[-1]) <= opts.near_singular * math.sqrt(lam_list[0])
    zeta = problem.pose_list(x)
    reasons = [] if converged else [status]
    limit = min(opts.max_step[1], opts.max_offset[1] if opts.max_offset else math.inf)
    dp, da = offset(g, zeta, limit)
    if converged:
        too_far = offset_reason(dp, da, opts.max_offset)
        for reason in (too_far, bounds_reason(zeta, opts)):
            if reason:
                converged = False
                reasons.append(reason)
    if singular:
        reasons.append(f"near-singular system (condition number {condition_number(J):.3g})")
        std = np.full(len(x), math.inf)
    consistent, ambiguous, distance = True, False, math.inf
    dof = problem.n_measurements - len(x)
    if converged and not singular:
        if dof > 0:
            chi2 = float(rw.dot(rw)) if pre is None else pre.chi2
            reason = None
            if not checks.consistent_by_norm(chi2, dof, opts.consistency_alpha, opts.channel_sd):
                reason = _consistency_reason(problem, J, rw, V, lam, pre, chi2, opts)
            if reason:
                consistent = False
                culprit = isolate_fault(problem, g, opts)
                if culprit:
                    reason += f"; without {culprit} the data are consistent"
                reasons.append(reason)
                std = std * math.sqrt(max(1.0, chi2 / dof))
        if opts.probe and pre is None:
            assert V is not None  # computed above when there is no compiled solve
            distance = _probe(problem, x, M, V, lam, opts, dx)
        elif opts.probe and not math.isnan(pre.curvature):  # nan: the probe point is singular
            distance = checks.root_distance(pre.s_min, pre.curvature, pre.delta, opts.root_sd)
        reason = checks.ambiguity_reason(std, problem.unknown_names, distance, opts)
        if reason is None and (dp > opts.max_step[0] or da > opts.max_step[1]):
            reason = confirm(problem, x, g, opts)
        if reason:
            ambiguous = True
            reasons.append(reason)
    ok = not reasons
    zeta_arr = np.array(zeta)
    return DKResult.build(
        zeta=zeta_arr
        if robot.orientation.name == "rpy"
        else convert_pose(zeta_arr, "rpy", robot.orientation, guess),
        zeta_rpy=zeta_arr,
        ok=ok,
        status="converged" if ok else "; ".join(reasons),
        converged=converged,
        iterations=it,
        sensors=problem.sensors,
        unknowns=problem.unknown_names,
        channels=problem.channels,
        weighted_residual=rw,
        sensor_std=problem.sensor_std,
        jacobian=J,
        singular_values=sv,
        std=std,
        guess_rpy=np.array(g),
        singular=singular,
        ambiguous=ambiguous,
        consistent=consistent,
        root_distance=distance,
    )


def confirm(problem: DKProblem, x: list, g: list, opts: SolverOptions) -> str | None:
    """Re-solve from the guess with a 4x smaller trust region (module doc); the reason when it
    reaches another solution."""
    small = object.__new__(SolverOptions)
    small.__dict__.update(opts.__dict__)
    object.__setattr__(small, "max_step", (opts.max_step[0] / 4, opts.max_step[1] / 4))
    object.__setattr__(small, "max_iterations", 4 * opts.max_iterations)
    try:
        other = iterate(problem, [g[i] for i in problem.unknowns], small)
    except SingularPoseError:
        other = (None, None, None, None, 0, False, "singular")
    if not other[5]:
        return (
            "a solution beyond the trust region from the guess that a cautious re-solve (trust "
            "region / 4) does not reach: not confirmed, possibly another branch"
        )
    dp = math.dist(other[0][:3], x[:3])
    da = max(abs(a - b) for a, b in zip(other[0][3:], x[3:])) if len(x) > 3 else 0.0
    if dp <= 1e-6 and da <= 1e-6:
        return None
    return (
        f"another solution {dp:.3g} m, {math.degrees(da):.3g} deg away is nearer the guess "
        "(found with a smaller trust region): not locally unique"
    )


def isolate_fault(problem: DKProblem, g: list, opts: SolverOptions) -> str | None:
    """The channel whose removal makes the data consistent (module doc), or None."""
    dof = problem.n_measurements - len(problem.unknowns) - 1
    if dof < 1:
        return None
    best, best_chi2 = None, math.inf
    sd = {b.name: b.std for b in problem.blocks}
    values = {k: getattr(problem, k) for k in SENSORS if getattr(problem, k) is not None}
    for b in problem.blocks:
        for j in range(b.rows.stop - b.rows.start):
            weights = dict(sd)
            weights[b.name] = sd[b.name].copy()
            weights[b.name][j] *= 1e6
            sub = DKProblem(
                problem.robot, **values, weights=weights, roll_pitch_mode=problem.mode,
                kinematics=problem.kinematics,
            )  # fmt: skip
            try:
                out = iterate(sub, [g[i] for i in problem.unknowns], opts)
            except SingularPoseError:
                continue
            M, dx = out[1], out[3]
            if not out[5]:
                continue
            rw = M.dot([*dx, 1.0])
            chi2 = float(rw.dot(rw))
            if chi2 < best_chi2:
                best, best_chi2 = problem.channels[b.rows.start + j], chi2
    if best is not None and best_chi2 <= checks.chi2_threshold(dof, opts.consistency_alpha):
        return best
    return None
