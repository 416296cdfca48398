"""Inverse geometrico-static problem: controlled coordinates -> free ones and tensions.

Given ``zeta_c`` (n,) (Sec. 2.4, Eq. 2.83) the unknowns are ``zeta_f`` (6 - n) and the
tensions ``tau`` (n); the six equations are ``W(zeta, tau) = 0`` (see
:mod:`cdpr_pin.statics.wrench`). Newton's Jacobian is analytic,
``[dW/dzeta_f, -Xi_l^T]`` (6, 6). The batch form solves many points at once (the static
workspace uses it); :func:`inverse_geometrico_static` is the one-point front end.

Default guess: free coordinates 0 and the least-squares tensions at that pose. For
parametrizations singular at zero tilt (tilt-and-torsion, Euler ZYZ) give a guess.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.statics import equilibrium, newton, wrench
from cdpr_pin.statics.equilibrium import Equilibrium
from cdpr_pin.statics.tensions import pose_equilibrium

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.statics.newton import NewtonResult


def validate_controlled(robot: Robot, controlled: ArrayLike) -> np.ndarray:
    """Controlled coordinates as an (N, n) finite array [m, rad]."""
    arr = np.asarray(controlled, dtype=float)
    if arr.ndim == 1:
        arr = arr[None]
    names = [robot.coordinate_names[i] for i in robot.controlled]
    if arr.ndim != 2 or arr.shape[1] != robot.n_cables:
        raise ConfigurationError(f"controlled: expected {names} per point, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        bad = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
        raise ConfigurationError(f"controlled coordinates contain NaN or inf (point {bad})")
    return arr


def assemble_poses(
    robot: Robot, controlled: NDArray[np.float64], free: NDArray[np.float64]
) -> np.ndarray:
    """Poses (N, 6) from controlled (N, n) and free (N, n_free) coordinates."""
    zeta = np.empty((len(controlled), 6))
    zeta[:, list(robot.controlled)] = controlled
    zeta[:, list(robot.free)] = free
    return zeta


def equations(
    robot: Robot,
    zeta: NDArray[np.float64],
    tau: NDArray[np.float64],
    external: NDArray[np.float64] | None,
    jacobian: bool,
) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.float64]]:
    """W (N, 6) and, if asked, its Jacobian (N, 6, 6) w.r.t. ``[zeta_f, tau]``."""
    if not jacobian:
        return wrench.residual_at(robot, zeta, tau, external)
    terms = wrench.pose_terms(robot, zeta)
    F = wrench.residual(terms, tau, external)
    dW = wrench.residual_jacobian(robot, terms, tau)
    J = np.concatenate([dW[:, :, list(robot.free)], -np.swapaxes(terms.xi, -1, -2)], axis=2)
    return F, J


def default_guess(
    robot: Robot, controlled: NDArray[np.float64], external: NDArray[np.float64] | None = None
) -> np.ndarray:
    """Unknowns (N, n_free + n): free coordinates 0, least-squares tensions."""
    free = np.zeros((len(controlled), robot.n_free))
    terms = wrench.pose_terms(robot, assemble_poses(robot, controlled, free))
    tau, _ = wrench.least_squares_tensions(terms, external)
    return np.concatenate([free, tau], axis=1)


def solve_batch(
    robot: Robot,
    controlled: ArrayLike,
    guess: NDArray[np.float64] | None = None,
    external_wrench: NDArray[np.float64] | None = None,
    tol: float | None = None,
    max_iter: int = 50,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NewtonResult]:
    """Solve N inverse problems at once.

    Parameters
    ----------
    controlled : (N, n) controlled coordinates [m, rad].
    guess : (N, n_free + n) unknowns ``[zeta_f, tau]`` or None (default guess).

    Returns
    -------
    zeta (N, 6), tensions (N, n), :class:`~cdpr_pin.statics.newton.NewtonResult`.
    """
    robot.require_under_actuated("the inverse geometrico-static problem")
    controlled = validate_controlled(robot, controlled)
    ext = wrench.external_wrench_array(external_wrench, len(controlled))
    ext = None if external_wrench is None else ext  # type: ignore[assignment]
    x0 = default_guess(robot, controlled, ext) if guess is None else np.asarray(guess, float)
    if x0.shape != (len(controlled), 6) or not np.isfinite(x0).all():
        raise ConfigurationError(f"guess: expected finite (N, 6) [zeta_f, tau], got {x0.shape}")
    tol = equilibrium.default_tolerance(robot) if tol is None else float(tol)
    nf = robot.n_free

    def fun(rows: Any, x: Any, jacobian: bool) -> Any:
        zeta = assemble_poses(robot, controlled[rows], x[:, :nf])
        return equations(robot, zeta, x[:, nf:], None if ext is None else ext[rows], jacobian)

    result = newton.damped_newton(fun, x0, tol, max_iter)
    zeta = assemble_poses(robot, controlled, result.x[:, :nf])
    return zeta, result.x[:, nf:], result


def _guess_vector(
    robot: Robot, controlled: Any, guess: Any, external: NDArray[np.float64] | None
) -> Any:
    """One point's unknowns from a guess: Equilibrium, pose (6,) or free coordinates."""
    if guess is None:
        return None
    if isinstance(guess, Equilibrium):
        return np.concatenate([guess.zeta[list(robot.free)], guess.tensions])[None]
    g = np.asarray(guess, dtype=float).ravel()
    if g.shape == (6,):
        free = g[list(robot.free)]
    elif g.shape == (robot.n_free,):
        free = g
    else:
        raise ConfigurationError(
            f"guess: give an Equilibrium, a pose (6,) or free coordinates ({robot.n_free},)"
        )
    if not np.isfinite(free).all():
        raise ConfigurationError("guess contains NaN or inf")
    terms = wrench.pose_terms(robot, assemble_poses(robot, controlled, free[None]))
    tau, _ = wrench.least_squares_tensions(terms, external)
    return np.concatenate([free[None], tau], axis=1)


def inverse_geometrico_static(
    robot: Robot,
    controlled: ArrayLike,
    guess: ArrayLike | None = None,
    external_wrench: NDArray[np.float64] | None = None,
    tension_limits: Sequence[float] | None = None,
    *,
    raise_on_failure: bool = False,
    tol: float | None = None,
    max_iter: int = 50,
) -> Equilibrium:
    """Equilibrium pose and tensions for given controlled coordinates.

    Parameters
    ----------
    controlled : (n,) values of ``robot.controlled`` (default x, y, z, yaw) [m, rad].
    guess : None, an :class:`Equilibrium`, a pose (6,) or free coordinates (n_free,).
    external_wrench : (6,) ``[f; m_P]`` [N, N m], world axes, constant, about P.
    tension_limits : (tau_min, tau_max) [N]; see :func:`resolve_tension_limits`.
    raise_on_failure : raise :class:`ConvergenceError` (not converged) or
        :class:`SlackCableError` (a tension below tau_min) instead of flagging.
    tol : Newton tolerance on the residual norm [N, N m] (default ``1e-10 m abs(g)``).

    Returns
    -------
    :class:`Equilibrium` (``.converged`` False with a message when Newton fails).

    With n >= 6 cables ``controlled`` is the whole pose (6,): the tensions are the
    minimum-norm distribution within the limits
    (:func:`~cdpr_pin.statics.tensions.pose_equilibrium`); ``guess``, ``tol`` and
    ``max_iter`` are not used.
    """
    if robot.n_cables >= 6:
        zeta = _whole_pose(robot, controlled)
        return pose_equilibrium(
            robot, zeta, external_wrench, tension_limits, raise_on_failure=raise_on_failure
        )
    robot.require_under_actuated("the inverse geometrico-static problem")
    controlled = validate_controlled(robot, controlled)
    if len(controlled) != 1:
        raise ConfigurationError("inverse_geometrico_static solves one point; see static_workspace")
    limits = equilibrium.resolve_tension_limits(robot, tension_limits)
    ext = None if external_wrench is None else wrench.external_wrench_array(external_wrench, 1)
    x0 = _guess_vector(robot, controlled, guess, ext)
    zeta, tau, result = solve_batch(robot, controlled, x0, external_wrench, tol, max_iter)
    eq = equilibrium.build(robot, zeta, tau, result, limits, ext)[0]
    return equilibrium.enforce(eq, raise_on_failure)


def _whole_pose(robot: Robot, controlled: Any) -> np.ndarray:
    """The pose (6,) a robot with n >= 6 cables controls, validated."""
    try:
        zeta = np.asarray(controlled, dtype=float)
    except (TypeError, ValueError):
        zeta = None
    if zeta is None or zeta.shape != (6,) or not np.isfinite(zeta).all():
        shown = np.shape(controlled) if zeta is None else zeta.tolist()
        raise ConfigurationError(
            f"controlled: a robot with {robot.n_cables} cables controls the whole pose, "
            f"6 finite numbers [m, rad]; got {shown}"
        )
    return zeta
