"""Direct geometrico-static problem: cable lengths -> equilibrium pose and tensions.

Unknowns ``[zeta (6), tau (n)]``; equations: the six equilibrium equations ``W = 0`` and
the n length constraints ``l_i(zeta) = L_i`` (Eq. 2.23), the latter scaled by ``m |g|``
per metre so that one tolerance [N] applies. Analytic Jacobian
``[[dW/dzeta, -Xi_l^T], [m|g| J_l, 0]]`` (J_l of Eq. 2.53).

Default guess: the free coordinates of the home pose, the controlled ones from the length
constraints alone (Newton on ``l(zeta_c, zeta_f) = L``), least-squares tensions. When Newton
from it fails or ends on an unstable or pushing-cable solution (lengths far from the home
ones, strongly tilted equilibria: the free coordinates of the home pose are then a poor
guess), Newton is restarted from several free coordinates at once (:data:`START_TILTS`
combinations, the controlled ones fitted to the lengths) and the stable, all-pulling
solution nearest the home pose is kept.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.kinematics.spatial import as_pose, wrap_angle
from cdpr_pin.model.length_fit import fit_controlled
from cdpr_pin.statics import equilibrium, newton, wrench
from cdpr_pin.statics.equilibrium import Equilibrium

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


START_TILTS = (-0.4, 0.0, 0.4)  # [rad or m] free coordinates of the fallback's start poses


def _length_scale(robot: Robot) -> float:
    return max(1.0, robot.platform.mass * float(np.linalg.norm(robot.platform.gravity)))


def validate_lengths(robot: Robot, lengths: ArrayLike) -> np.ndarray:
    """Cable lengths (n,) [m]: numbers, finite, positive; else :class:`ConfigurationError`."""
    try:
        arr = np.asarray(lengths, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"lengths: expected {robot.n_cables} numbers [m], got {lengths!r}"
        ) from None
    if arr.shape != (robot.n_cables,):
        raise ConfigurationError(f"lengths: expected {robot.n_cables} values, got {arr.shape}")
    if not np.isfinite(arr).all() or (arr <= 0).any():
        raise ConfigurationError(f"lengths must be finite and positive [m], got {arr}")
    return arr


def geometric_guess(robot: Robot, lengths: ArrayLike, zeta0: ArrayLike) -> np.ndarray:
    """Pose with the free coordinates of ``zeta0`` and controlled ones fitting the lengths
    (:func:`~cdpr_pin.model.length_fit.fit_controlled`; its last iterate if not converged)."""
    fit = fit_controlled(robot, zeta0, lengths, tol=1e-12, max_iter=50)
    return fit.zeta[0] if np.isfinite(fit.residual[0]) else np.array(zeta0, dtype=float)


def equations(
    robot: Robot,
    x: NDArray[np.float64],
    lengths: NDArray[np.float64],
    external: NDArray[np.float64] | None = None,
    jacobian: bool = True,
    scale: float | None = None,
) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Residuals (N, 6 + n) ``[W; s (l - L)]`` and their Jacobian w.r.t. ``x = [zeta, tau]``.

    ``s`` = ``scale`` [N/m] (default ``m |g|`` per metre).
    """
    s = _length_scale(robot) if scale is None else scale
    terms = wrench.pose_terms(robot, x[:, :6])
    tau = x[:, 6:]
    F = np.concatenate([wrench.residual(terms, tau, external), s * (terms.lengths - lengths)], 1)
    if not jacobian:
        return F
    n = len(lengths)
    J = np.zeros((len(x), 6 + n, 6 + n))
    J[:, :6, :6] = wrench.residual_jacobian(robot, terms, tau)
    J[:, :6, 6:] = -np.swapaxes(terms.xi, -1, -2)
    J[:, 6:, :6] = s * terms.J_lengths
    return F, J


def direct_geometrico_static(
    robot: Robot,
    lengths: ArrayLike,
    guess: NDArray[np.float64] | None = None,
    external_wrench: NDArray[np.float64] | None = None,
    tension_limits: Sequence[float] | None = None,
    *,
    raise_on_failure: bool = False,
    tol: float | None = None,
    max_iter: int = 80,
) -> Equilibrium:
    """Equilibrium pose and tensions of the platform hanging on cables of given lengths.

    Parameters
    ----------
    lengths : (n,) cable lengths [m] (Eq. 2.23, wrapped arc included).
    guess : None, a pose (6,) or an :class:`Equilibrium`.
    external_wrench, tension_limits, raise_on_failure, tol : as in
        :func:`~cdpr_pin.statics.inverse_geometrico_static`.

    Returns
    -------
    :class:`Equilibrium` with ``length_residual`` = ``max abs(l(zeta) - L)`` [m].
    """
    robot.require_under_actuated("the direct geometrico-static problem")
    L = validate_lengths(robot, lengths)
    limits = equilibrium.resolve_tension_limits(robot, tension_limits)
    ext = None if external_wrench is None else wrench.external_wrench_array(external_wrench, 1)
    if isinstance(guess, Equilibrium):
        x0 = np.concatenate([guess.zeta, guess.tensions])[None]
    else:
        zeta0 = robot.home_pose if guess is None else as_pose(guess, "guess")
        zeta0 = geometric_guess(robot, L, np.array(zeta0, dtype=float))
        tau0, _ = wrench.least_squares_tensions(wrench.pose_terms(robot, zeta0), ext)
        x0 = np.concatenate([zeta0[None], tau0], axis=1)
    k = _length_scale(robot)

    def fun(rows: Any, x: Any, jacobian: bool) -> Any:
        return equations(robot, x, L, ext, jacobian, k)

    tol = equilibrium.default_tolerance(robot) if tol is None else float(tol)
    result = newton.damped_newton(fun, x0, tol, max_iter)
    if guess is None and not _physical(robot, result, limits, ext):
        result = _multistart(robot, L, ext, k, tol, max_iter) or result
    zeta, tau = result.x[:, :6], result.x[:, 6:]
    length_res = np.abs(wrench.pose_terms(robot, zeta).lengths - L).max(axis=1)
    eq = equilibrium.build(robot, zeta, tau, result, limits, ext, length_residual=length_res)[0]
    return equilibrium.enforce(eq, raise_on_failure)


def _physical(robot: Robot, result: Any, limits: Any, ext: NDArray[np.float64] | None) -> bool:
    """Converged to a stable equilibrium with every cable pulling."""
    if not result.converged[0]:
        return False
    x = result.x
    c = equilibrium.classify(robot, x[:, :6], x[:, 6:], limits, ext)
    return bool(c.stable[0] and np.all(x[0, 6:] > 0.0))


def _multistart(
    robot: Robot,
    L: NDArray[np.float64],
    ext: NDArray[np.float64] | None,
    scale: Any,
    tol: float,
    max_iter: int,
) -> Any:
    """The direct Newton from :data:`START_TILTS`-combinations of the free coordinates (one
    batch), controlled coordinates fitted to the lengths: the result of the stable,
    all-pulling solution nearest the home pose, or None."""
    free = list(robot.free)
    starts = np.array(list(itertools.product(START_TILTS, repeat=len(free))))
    zeta0 = np.tile(np.asarray(robot.home_pose, dtype=float), (len(starts), 1))
    zeta0[:, free] = starts
    fit = fit_controlled(robot, zeta0, L, tol=1e-12, max_iter=50, max_step=0.2)
    keep = np.isfinite(fit.residual) & np.isfinite(fit.zeta).all(axis=1)
    if not keep.any():
        return None
    zeta0 = fit.zeta[keep]
    ext0 = None if ext is None else np.repeat(ext, len(zeta0), axis=0)
    tau0, _ = wrench.least_squares_tensions(wrench.pose_terms(robot, zeta0), ext0)

    def fun(rows: Any, x: Any, jacobian: bool) -> Any:
        return equations(robot, x, L, None if ext0 is None else ext0[rows], jacobian, scale)

    result = newton.damped_newton(fun, np.concatenate([zeta0, tau0], axis=1), tol, max_iter)
    x = result.x
    c = equilibrium.classify(robot, x[:, :6], x[:, 6:], (0.0, np.inf), ext0)
    good = result.converged & c.stable & np.all(x[:, 6:] > 0.0, axis=1)
    if not good.any():
        return None
    x[:, 3:6] = wrap_angle(x[:, 3:6])  # the fitted angles may have turned several times
    k = np.flatnonzero(good)[np.argmin(np.linalg.norm(x[good, :6] - robot.home_pose, axis=1))]
    return newton.NewtonResult(x[k : k + 1], result.residual[k : k + 1],
                               result.status[k : k + 1], result.iterations[k : k + 1])  # fmt: skip
