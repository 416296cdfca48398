"""Fit the controlled coordinates to given cable lengths at given free coordinates.

The one routine behind the statics' geometric guess, the calibration's initial poses and the
simulation's start pose: damped Newton on ``l(zeta_c, zeta_f) = L`` with the controlled
columns ``J_c`` of the proper length Jacobian (Eq. 2.92), ``J_c d zeta_c = -(l - L)``,
the step halved until ``|l - L|`` decreases, every pose of a batch on its own. With n > 6
cables ``J_c`` (n, 6) is not square and the step is the least-squares (Gauss-Newton) one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import ConfigurationError, ConvergenceError, SingularPoseError
from cdpr_pin.kinematics import NUMBA
from cdpr_pin.kinematics.spatial import as_pose
from cdpr_pin.model.coordinates import condition_number

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


#: ``status`` strings of :class:`LengthFit`.
CONVERGED = "converged"
MAX_ITER = "not converged: iteration limit reached"
STALLED = "not converged: no step length decreases |l - L| (fold or no solution nearby)"
NON_FINITE = "not converged: singular cable geometry (lengths not finite)"
#: batches evaluated by the compiled rows (:func:`cdpr_pin.kinematics.compiled.batch_rows`)
#: when numba is installed, else by ``Robot.kinematics_batch`` (a switch for the tests)
COMPILED = NUMBA


@dataclass(frozen=True)
class LengthFit:
    """Result of :func:`fit_controlled` for N poses (arrays lead with N).

    ``zeta`` (N, 6) is the last iterate (the start pose where the lengths were not finite);
    ``residual`` (N,) the largest ``|l - L|`` [m]; ``condition`` (N,) the condition number of
    J_c there; ``status`` (N,) one of the module's status strings.
    """

    zeta: np.ndarray
    residual: np.ndarray
    iterations: np.ndarray
    condition: np.ndarray
    status: tuple[str, ...]

    @property
    def converged(self) -> np.ndarray:
        return np.array([s == CONVERGED for s in self.status], dtype=bool)

    @property
    def ok(self) -> bool:
        """All poses converged."""
        return bool(self.converged.all())


def _evaluate(robot: Robot, zeta: NDArray[np.float64], cols: Any) -> tuple[Any, ...]:
    """Lengths (N, n) and J_c (N, n, m) at poses (N, 6); the scalar kernel for one pose."""
    if len(zeta) == 1:
        try:
            ik, jac = robot.kinematics(zeta[0])
        except SingularPoseError:  # NaN, as the batch path
            n = robot.n_cables
            return np.full((1, n), np.nan), np.full((1, n, len(cols)), np.nan)
        return ik.lengths[None], jac.lengths[None][:, :, cols]  # type: ignore[index]
    if COMPILED:
        from cdpr_pin.kinematics import compiled  # first use: imports numba

        lengths, _, _, _, J_l, _ = compiled.batch_rows(
            zeta, robot.orientation, robot.fast_kinematics.cables
        )
        return lengths, J_l[:, :, cols]
    ik, jac = robot.kinematics_batch(zeta, check=False, jacobians=("lengths",), angles=False)
    return ik.lengths, jac.lengths[:, :, cols]  # type: ignore[index]


def _steps(J_c: NDArray[np.float64], res: Any) -> np.ndarray:
    """Newton steps ``-J_c^+ res`` (N, m) (least squares for n > m); NaN where not solvable."""
    out = np.full(J_c.shape[::2], np.nan)
    finite = np.isfinite(J_c).all(axis=(1, 2)) & np.isfinite(res).all(axis=1)
    if not finite.any():
        return out
    A, b = J_c[finite], res[finite]
    if A.shape[1] != A.shape[2]:
        out[finite] = -np.einsum("Nij,Nj->Ni", np.linalg.pinv(A), b)
        return out
    try:
        out[finite] = -np.linalg.solve(A, b[..., None])[..., 0]
    except np.linalg.LinAlgError:  # some J_c singular: one by one
        for k, i in enumerate(np.flatnonzero(finite)):
            try:
                out[i] = -np.linalg.solve(A[k], b[k])
            except np.linalg.LinAlgError:
                pass
    return out


def fit_controlled(
    robot: Robot,
    zeta: ArrayLike,
    lengths: ArrayLike,
    *,
    tol: float = 1e-12,
    max_iter: int = 50,
    max_step: float | None = None,
    max_halvings: int = 30,
    raise_on_failure: bool = False,
) -> LengthFit:
    """Controlled coordinates of poses ``zeta`` (6,) or (N, 6) that give ``lengths`` (n,) or
    (N, n) [m], the free coordinates held (Eq. 2.92).

    Parameters
    ----------
    tol : convergence when ``max |l - L| <= tol`` [m].
    max_step : largest change of a controlled coordinate per iteration [m or rad] (each
        component of the step is clipped to it); None: no limit.
    max_halvings : step halvings tried before a pose is declared stalled.
    raise_on_failure : raise :class:`ConvergenceError` (diagnostics: the :class:`LengthFit`)
        instead of returning poses that did not converge.
    """
    zeta = np.array(as_pose(zeta, "zeta"), dtype=float).reshape(-1, 6)
    N, n = len(zeta), robot.n_cables
    L = np.broadcast_to(np.asarray(lengths, dtype=float), (N, n))
    if not np.isfinite(L).all():
        raise ConfigurationError(f"lengths: expected finite values for {n} cables")
    cols = list(robot.controlled)
    lengths_now, J_c = _evaluate(robot, zeta, cols)
    res = lengths_now - L
    status = np.full(N, MAX_ITER, dtype=object)
    iterations = np.zeros(N, dtype=int)
    for _ in range(max_iter):
        err = np.abs(res).max(axis=1)
        status[(status == MAX_ITER) & (err <= tol)] = CONVERGED
        status[(status == MAX_ITER) & ~np.isfinite(err)] = NON_FINITE
        active = np.flatnonzero(status == MAX_ITER)
        if active.size == 0:
            break
        step = _steps(J_c[active], res[active])
        if max_step is not None:
            step = np.clip(step, -max_step, max_step)
        iterations[active] += 1
        _line_search(robot, zeta, res, J_c, L, cols, active, step, max_halvings, status)
    err = np.abs(res).max(axis=1)
    status[(status == MAX_ITER) & (err <= tol)] = CONVERGED
    fit = LengthFit(zeta, np.where(np.isfinite(err), err, np.inf), iterations,
                    condition_number(J_c), tuple(status))  # fmt: skip
    if raise_on_failure and not fit.ok:
        worst = int(np.argmax(fit.residual))
        raise ConvergenceError(
            f"controlled coordinates do not reach the lengths at pose {worst}: "
            f"{fit.status[worst]} (|l - L| = {fit.residual[worst]:.3g} m, "
            f"cond(J_c) = {fit.condition[worst]:.3g})",
            fit,
        )
    return fit


def _line_search(
    robot: Robot,
    zeta: NDArray[np.float64],
    res: Any,
    J_c: NDArray[np.float64],
    L: NDArray[np.float64],
    cols: Any,
    active: Any,
    step: Any,
    max_halvings: int,
    status: Any,
) -> None:
    """Per active pose, the largest ``2^-h step`` that decreases ``|l - L|`` (in place)."""
    norm = np.linalg.norm(res[active], axis=1)
    pending = np.flatnonzero(np.isfinite(step).all(axis=1))
    status[active[~np.isfinite(step).all(axis=1)]] = STALLED
    scale = 1.0
    for _ in range(max_halvings):
        if pending.size == 0:
            return
        rows = active[pending]
        trial = zeta[rows].copy()
        trial[:, cols] += scale * step[pending]
        lengths_t, J_t = _evaluate(robot, trial, cols)
        res_t = lengths_t - L[rows]
        with np.errstate(invalid="ignore"):
            better = np.linalg.norm(res_t, axis=1) < norm[pending]
        idx = rows[better]
        zeta[idx], res[idx], J_c[idx] = trial[better], res_t[better], J_t[better]
        pending = pending[~better]
        scale *= 0.5
    status[active[pending]] = STALLED
