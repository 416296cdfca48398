"""Static workspace: the controlled coordinates where the platform can hang in equilibrium.

A grid point (controlled coordinates) is feasible when the inverse geometrico-static
problem converges, the equilibrium is stable and every tension is in ``[tau_min, tau_max]``.
All points are solved at once by the batched Newton of :mod:`cdpr_pin.statics.inverse`;
points that fail from the default guess are retried from the solution of their nearest
converged neighbour (continuation on the grid).

Default box of the thesis robot (not stated in the thesis): pulleys at z = 0 spanning
x = +-1.5 m, y = +-1 m; box x in [-1, 1], y in [-0.6, 0.6], z in [-1.5, -0.5] m, yaw 0, i.e.
2/3 of the pulley half-span in x, 0.6 of it in y, and 1/3 to 1 pulley half-span (x) below
the pulley plane. Above z = -0.5 m the cables become nearly horizontal and the tensions grow
quickly; below z = -1.5 m the platform is far below the frame for a robot of this size.
:func:`default_box` applies the same proportions to any robot's pulley layout; a controlled
yaw is 0 unless the box centre is infeasible at yaw 0 (then :func:`natural_yaw`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import ConfigurationError, SingularPoseError
from cdpr_pin.statics import equilibrium, inverse

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.reporting import ProgressCallback
    from cdpr_pin.statics.newton import NewtonResult


@dataclass(frozen=True)
class Workspace:
    """Static-workspace map over M grid points (arrays lead with M)."""

    controlled: np.ndarray  # (M, n) [m, rad]
    zeta: np.ndarray  # (M, 6) equilibrium poses
    tensions: np.ndarray  # (M, n) [N]
    converged: np.ndarray  # (M,) bool
    stable: np.ndarray  # (M,) bool
    feasible: np.ndarray  # (M,) bool
    residual: np.ndarray  # (M,) [N, N m]
    iterations: np.ndarray  # (M,)
    stiffness_eigenvalues: np.ndarray  # (M, n_free)
    tension_limits: tuple

    def __len__(self) -> int:
        return len(self.controlled)

    @property
    def ok(self) -> np.ndarray:
        """(M,) bool: feasible points (converged, stable, tensions in limits)."""
        return self.feasible

    def feasible_points(self) -> np.ndarray:
        """Equilibrium poses (K, 6) of the feasible points."""
        return self.zeta[self.feasible]

    def subset(self, mask: ArrayLike) -> Workspace:
        """The workspace restricted to the points selected by ``mask`` (bool or indices)."""
        fields = ("controlled", "zeta", "tensions", "converged", "stable", "feasible",
                  "residual", "iterations", "stiffness_eigenvalues")  # fmt: skip
        return Workspace(
            **{f: getattr(self, f)[mask] for f in fields}, tension_limits=self.tension_limits
        )


def default_box(robot: Robot) -> np.ndarray:
    """Box (n, 2) [low, high] of the controlled coordinates [m, rad] (see module doc)."""
    robot.require_under_actuated("the static workspace box")
    p_WD = robot.pulleys.p_WD
    centre = 0.5 * (p_WD.max(axis=0) + p_WD.min(axis=0))
    half = 0.5 * (p_WD.max(axis=0) - p_WD.min(axis=0))
    top = p_WD[:, 2].min()
    full = np.array(
        [
            [centre[0] - 2 / 3 * half[0], centre[0] + 2 / 3 * half[0]],
            [centre[1] - 0.6 * half[1], centre[1] + 0.6 * half[1]],
            [top - half[0], top - half[0] / 3],
            [0.0, 0.0],
            [0.0, 0.0],
            [0.0, 0.0],
        ]
    )
    box = full[list(robot.controlled)]
    if 5 in robot.controlled:
        k = robot.controlled.index(5)
        box[k] = natural_yaw(robot, box.mean(axis=1), k)
    return box


def natural_yaw(
    robot: Robot, controlled: ArrayLike, index: int, span: float = 0.5, count: int = 201
) -> float:
    """Yaw [rad] for the box: 0 if the equilibrium at ``controlled`` with yaw 0 is feasible,
    else the yaw in [-span, span] that maximizes the smallest tension (stable points only).

    Robots whose cables hardly resist yaw (anchor layout similar to the pulley layout, e.g.
    the embedded "offset" robot) need their cables pushing at yaw 0.
    """
    yaws = np.concatenate([[0.0], np.linspace(-span, span, count)])
    points = np.tile(controlled, (len(yaws), 1))
    points[:, index] = yaws
    zeta, tau, result = inverse.solve_batch(robot, points, max_iter=20)
    limits = equilibrium.resolve_tension_limits(robot)
    c = equilibrium.classify(robot, zeta, tau, limits)
    ok = result.converged & c.stable
    if ok[0] and not c.slack[0] and not c.over_limit[0]:
        return 0.0
    score = np.where(ok, tau.min(axis=1), -np.inf)
    best = int(np.argmax(score))
    return float(yaws[best]) if score[best] > 0 else 0.0


def default_shape(robot: Robot, box: NDArray[np.float64]) -> tuple[int, ...]:
    """10,000 points for the thesis robot: (25, 20, 20, 1); 11 per open interval otherwise."""
    if robot.controlled == (0, 1, 2, 5):
        return tuple(1 if lo == hi else s for (lo, hi), s in zip(box, (25, 20, 20, 11)))
    return tuple(1 if lo == hi else 11 for lo, hi in box)


def workspace_grid(
    robot: Robot, box: ArrayLike | None = None, shape: Sequence[int] | None = None
) -> np.ndarray:
    """Regular grid (M, n) of controlled coordinates in ``box`` (n, 2), 'ij' order."""
    box = default_box(robot) if box is None else np.asarray(box, dtype=float)
    if box.shape != (robot.n_cables, 2) or not np.isfinite(box).all():
        raise ConfigurationError(f"box: expected finite ({robot.n_cables}, 2), got {box.shape}")
    if (box[:, 1] < box[:, 0]).any():
        raise ConfigurationError(f"box: low > high in {box.tolist()}")
    shape = default_shape(robot, box) if shape is None else tuple(int(s) for s in shape)
    if len(shape) != robot.n_cables or min(shape) < 1:
        raise ConfigurationError(f"shape: expected {robot.n_cables} positive counts, got {shape}")
    axes = [np.linspace(lo, hi, s) if s > 1 else np.array([0.5 * (lo + hi)])
            for (lo, hi), s in zip(box, shape)]  # fmt: skip
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, robot.n_cables)


def _grid_steps(grid: NDArray[np.float64]) -> np.ndarray:
    """Per-axis grid spacing (1 where an axis has a single value)."""
    steps = np.ones(grid.shape[1])
    for k in range(grid.shape[1]):
        values = np.unique(grid[:, k])
        if len(values) > 1:
            steps[k] = np.min(np.diff(values))
    return steps


def _solve_chunked(
    robot: Robot,
    grid: NDArray[np.float64],
    guess: Any,
    kw: dict[str, Any],
    max_iter: int,
    chunk: int,
    progress: ProgressCallback | None = None,
) -> tuple[Any, ...]:
    """:func:`inverse.solve_batch` of the points ``grid`` (K, n) chunk by chunk (bounded
    memory): zeta (K, 6), tensions (K, n), status, iterations, residual (K,)."""
    K = len(grid)
    zeta, tau = np.empty((K, 6)), np.empty((K, robot.n_cables))
    status, iters, res = np.empty(K, int), np.zeros(K, int), np.empty(K)
    for start in range(0, K, chunk):
        sl = slice(start, min(start + chunk, K))
        g = None if guess is None else guess[sl]
        zeta[sl], tau[sl], r = inverse.solve_batch(robot, grid[sl], g, max_iter=max_iter, **kw)
        status[sl], iters[sl], res[sl] = r.status, r.iterations, r.residual
        if progress is not None:
            progress(sl.stop, K, "static workspace")
    return zeta, tau, inverse.newton.NewtonResult(None, res, status, iters)  # type: ignore[arg-type]


def _classify_chunked(
    robot: Robot,
    zeta: NDArray[np.float64],
    tau: NDArray[np.float64],
    limits: Any,
    external: Any,
    chunk: int,
) -> equilibrium.Classification:
    """:func:`equilibrium.classify` chunk by chunk (its pose terms are ~4 KB per point)."""
    parts = []
    for start in range(0, len(zeta), chunk):
        sl = slice(start, start + chunk)
        ext = None if external is None else np.broadcast_to(external, (len(zeta[sl]), 6))
        parts.append(equilibrium.classify(robot, zeta[sl], tau[sl], limits, ext))
    fields = [f for f in equilibrium.Classification.__dataclass_fields__]
    return equilibrium.Classification(
        *(np.concatenate([getattr(p, f) for p in parts]) for f in fields)
    )


def _retry_from_neighbours(
    robot: Robot,
    grid: NDArray[np.float64],
    zeta: NDArray[np.float64],
    tau: NDArray[np.float64],
    result: NewtonResult,
    kw: dict[str, Any],
    max_iter: int,
    chunk: int,
) -> int:
    """One continuation wave: re-solve the failed points that lie within 1.5 grid steps of
    a converged point, from that point's solution. Returns the number newly converged."""
    from scipy.spatial import cKDTree

    ok = result.converged
    if ok.all() or not ok.any():
        return 0
    steps = _grid_steps(grid)
    failed = np.flatnonzero(~ok)
    dist, nearest = cKDTree(grid[ok] / steps).query(grid[failed] / steps)
    near = dist <= 1.5
    failed, nearest = failed[near], nearest[near]  # type: ignore[index]
    if failed.size == 0:
        return 0
    src = np.flatnonzero(ok)[nearest]
    guess = np.concatenate([zeta[src][:, list(robot.free)], tau[src]], axis=1)
    z2, t2, r2 = _solve_chunked(robot, grid[failed], guess, kw, max_iter, chunk)
    better = r2.converged
    idx = failed[better]
    zeta[idx], tau[idx] = z2[better], t2[better]
    result.status[idx] = r2.status[better]
    result.iterations[idx] += r2.iterations[better]
    result.residual[idx] = r2.residual[better]
    return int(better.sum())


def static_workspace(
    robot: Robot,
    grid: ArrayLike,
    tension_limits: Sequence[float] | None = None,
    progress: ProgressCallback | None = None,
    chunk: int = 5000,
    retries: int = 10,
    external_wrench: ArrayLike | None = None,
    max_iter: int = 30,
) -> Workspace:
    """Solve the inverse geometrico-static problem on every grid point (M, n).

    Parameters
    ----------
    grid : (M, n) controlled coordinates [m, rad] (see :func:`workspace_grid`).
    tension_limits : (tau_min, tau_max) [N]; default see
        :func:`~cdpr_pin.statics.resolve_tension_limits`.
    progress : callable ``progress(done, total, label)`` (e.g.
        :func:`cdpr_pin.app.commands.progress`), called after each chunk.
    chunk : points per batched Newton solve and classification (bounds memory: the
        intermediates take ~4 KB per point of a chunk; the result ~150 B per point).
    retries : continuation waves: points that did not converge are re-solved from the
        solution of a converged grid neighbour (within 1.5 grid steps), wave after wave.
    max_iter : Newton iterations per point and solve.
    """
    robot.require_under_actuated("the static workspace")
    grid = inverse.validate_controlled(robot, grid)
    limits = equilibrium.resolve_tension_limits(robot, tension_limits)
    kw = {"external_wrench": external_wrench}
    zeta, tau, result = _solve_chunked(robot, grid, None, kw, max_iter, chunk, progress)
    for _ in range(retries):
        if _retry_from_neighbours(robot, grid, zeta, tau, result, kw, max_iter, chunk) == 0:
            break
    c = _classify_chunked(robot, zeta, tau, limits, external_wrench, chunk)
    iters = result.iterations
    converged = result.converged
    feasible = converged & c.stable & ~c.slack & ~c.over_limit
    return Workspace(grid, zeta, tau, converged, c.stable & converged, feasible, c.residual,
                     iters, c.eigenvalues, limits)  # fmt: skip


def random_equilibria(
    robot: Robot,
    count: int,
    rng: np.random.Generator,
    yaw_spread: float = 0.3,
    inner: float = 0.6,
    max_tries: int | None = None,
) -> NDArray[np.float64]:
    """``count`` equilibrium poses (count, 6) with all tensions > 0, at random controlled
    coordinates in the central ``inner`` fraction of :func:`default_box` (yaw within
    ``+-yaw_spread`` [rad] of the box's yaw). Raises ConfigurationError after ``max_tries``
    (default ``20 count``) draws."""
    box = default_box(robot)
    margin = 0.5 * (1.0 - inner) * (box[:, 1] - box[:, 0])
    low, high = box[:, 0] + margin, box[:, 1] - margin
    yaw = robot.controlled.index(5) if 5 in robot.controlled else None
    poses = []
    for _ in range(max_tries or 20 * count):
        controlled = rng.uniform(low, high)
        if yaw is not None:
            controlled[yaw] = box[yaw].mean() + rng.uniform(-yaw_spread, yaw_spread)
        try:
            sol = inverse.inverse_geometrico_static(robot, controlled)
        except SingularPoseError:
            continue
        if sol.converged and np.all(sol.tensions > 0):
            poses.append(sol.zeta)
            if len(poses) == count:
                return np.array(poses)
    raise ConfigurationError(f"only {len(poses)} of {count} equilibria found in the box")
