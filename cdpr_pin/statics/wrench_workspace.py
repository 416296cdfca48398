"""Wrench-feasible workspace of robots with n >= 6 cables, vectorized over poses.

A pose zeta is wrench-feasible for a set W of external wrenches when for every ``v`` in W
there are tensions ``tau_min <= tau <= tau_max`` with ``A(zeta) tau = w_g(zeta) + v``
(notation of :mod:`cdpr_pin.statics.tensions`; ``w_g`` the weight wrench about P, ``v``
``[f; m_P]`` in world axes). W is the convex hull of given vertices (e.g. a box of forces
and moments, :func:`box_wrenches`), so by convexity its vertices suffice.

Test without one linear program per pose and vertex (:func:`wrench_feasible`): the wrenches
the cables can apply, ``Z = {A tau : lo <= tau <= hi}``, form a zonotope (the Minkowski sum of
the segments ``[lo_j a_j, hi_j a_j]``), whose facets are orthogonal to 5 linearly independent
columns of A. With ``c_S`` the unit normal of a 5-subset S of the columns (generalized cross
product, ``c_k = (-1)^k det(A_S without row k)``) and the support function
``h_Z(c) = sum_j max(lo_j c.a_j, hi_j c.a_j)``,

    w_g + W inside Z   <=>   for every S:   max_v c_S.(w_g + v) <= h_Z(c_S)
                                            and min_v c_S.(w_g + v) >= -h_Z(-c_S)

(the hyperplane-shifting method: Bouchard, Gosselin & Moore, ASME J. Mechanisms Robotics 2,
2010; Gouttefarde & Krut, Advances in Robot Kinematics 2010). Moments are divided by a
reference length ``length_scale`` [m] so that forces and moments mix; the ``margin`` is then
the smallest distance [N] from a wrench of ``w_g + W`` to a facet of Z (> 0 inside). A pose
where rank(A) < 6 is not wrench-feasible (the platform is not fully constrained there).
:func:`wrench_feasible_bruteforce` is the reference: one HiGHS feasibility LP per pose and
vertex.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations, product
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linprog

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.statics import equilibrium
from cdpr_pin.statics.tensions import applied_wrench, structure_matrix

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.reporting import ProgressCallback


__all__ = [
    "WrenchWorkspace",
    "box_wrenches",
    "default_pose_box",
    "pose_grid",
    "wrench_feasible",
    "wrench_feasible_bruteforce",
    "wrench_feasible_workspace",
]

#: Poses per vectorized chunk (bounds the (chunk, C(n, 5), 6, 5, 5) minors).
CHUNK = 1000
#: Grid counts per open interval of the default box (a fixed coordinate gets 1).
DEFAULT_COUNT = 9
_SIGNS = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
_MINOR_ROWS = np.array([[r for r in range(6) if r != k] for k in range(6)])  # (6, 5)


@dataclass(frozen=True)
class WrenchWorkspace:
    """Wrench feasibility of N poses: ``feasible`` (N,), ``margin`` (N,) [N] (-inf where
    rank(A) < 6 or the geometry is singular), ``rank`` (N,) of A."""

    zeta: np.ndarray  # (N, 6) [m, rad]
    feasible: np.ndarray
    margin: np.ndarray
    rank: np.ndarray
    wrenches: np.ndarray  # (M, 6) vertices of W [N, N m]
    tension_limits: tuple[float, float]
    length_scale: float  # [m]

    def __len__(self) -> int:
        return len(self.zeta)

    def feasible_points(self) -> np.ndarray:
        return self.zeta[self.feasible]


def box_wrenches(
    force: Sequence[float] = (0.0, 0.0, 0.0), moment: Sequence[float] = (0.0, 0.0, 0.0)
) -> np.ndarray:
    """Vertices (M, 6) of the box ``|f_k| <= force[k]`` [N], ``|m_k| <= moment[k]`` [N m]
    (zero half-widths collapse: ``box_wrenches()`` is the zero wrench alone)."""
    half = np.concatenate([np.ravel(force), np.ravel(moment)]).astype(float)
    if half.shape != (6,):
        raise ConfigurationError(f"box_wrenches: need 3 forces and 3 moments, got {half}")
    if not np.all(np.isfinite(half)) or np.any(half < 0.0):
        raise ConfigurationError(f"box_wrenches: half-widths must be finite and >= 0, got {half}")
    return np.array(list(product(*[(-h, h) if h > 0 else (0.0,) for h in half])), dtype=float)


def pose_grid(box: ArrayLike, shape: Sequence[int]) -> np.ndarray:
    """Regular grid (M, 6) of poses in ``box`` (6, 2) [m, rad], ``shape`` (6,) counts, 'ij'."""
    box = np.asarray(box, dtype=float)
    shape = tuple(int(s) for s in shape)
    if box.shape != (6, 2) or not np.isfinite(box).all() or np.any(box[:, 1] < box[:, 0]):
        raise ConfigurationError(f"box: expected finite (6, 2) [low, high], got {box.tolist()}")
    if len(shape) != 6 or min(shape) < 1:
        raise ConfigurationError(f"shape: expected 6 positive counts, got {shape}")
    axes = [
        np.linspace(lo, hi, s) if s > 1 else np.array([0.5 * (lo + hi)])
        for (lo, hi), s in zip(box, shape)
    ]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 6)


def default_pose_box(robot: Robot) -> np.ndarray:
    """Box (6, 2) around the home pose: +-45 % of the pulleys' half-span in x and y (and in z
    when the pulleys span a height, else +-30 % of the larger horizontal half-span); the
    orientation fixed at home."""
    span = 0.5 * np.ptp(robot.pulleys.p_WD, axis=0)
    half = 0.45 * span
    if span[2] < 0.2 * span[:2].max():
        half[2] = 0.3 * span[:2].max()
    home = robot.home_pose
    return np.column_stack([home - np.r_[half, 0, 0, 0], home + np.r_[half, 0, 0, 0]])


def _limits(robot: Robot, tension_limits: Sequence[float] | None, n: int) -> tuple[Any, ...]:
    lo, hi = equilibrium.resolve_tension_limits(robot, tension_limits)
    return np.full(n, lo), np.full(n, hi), (lo, hi)


def _wrench_vertices(wrenches: Any) -> np.ndarray:
    V = np.zeros((1, 6)) if wrenches is None else np.asarray(wrenches, dtype=float)
    if V.ndim != 2 or V.shape[1] != 6 or not np.all(np.isfinite(V)):
        raise ConfigurationError(f"wrenches: expected finite (M, 6) vertices, got {V.shape}")
    return V


def facet_normals(A: NDArray[np.float64]) -> np.ndarray:
    """Unit normals (N, K, 6) of the K = C(n, 5) column subsets of A (N, 6, n); zero rows
    where the five columns are linearly dependent."""
    subsets = np.array(list(combinations(range(A.shape[2]), 5)))
    M = np.moveaxis(A[:, :, subsets], 2, 1)  # (N, K, 6, 5)
    c = np.linalg.det(M[:, :, _MINOR_ROWS, :]) * _SIGNS  # (N, K, 6)
    norms = np.linalg.norm(c, axis=-1)
    columns = np.linalg.norm(M, axis=-2).prod(axis=-1)  # Hadamard bound of the minors
    valid = norms > 1e-9 * np.maximum(columns, 1e-300)
    return np.where(valid[..., None], c / np.where(valid, norms, 1.0)[..., None], 0.0)


def _feasible_chunk(
    A: NDArray[np.float64], w_g: Any, V: NDArray[np.float64], lo: Any, hi: Any, tol: float
) -> tuple[Any, ...]:
    """(feasible, margin, rank) of a chunk: A (N, 6, n) scaled, w_g (N, 6), V (M, 6) scaled."""
    finite = np.isfinite(A).all(axis=(1, 2)) & np.isfinite(w_g).all(axis=1)
    A = np.where(finite[:, None, None], A, 0.0)
    rank = np.linalg.matrix_rank(A)
    c = facet_normals(A)
    proj = np.einsum("NKi,Nij->NKj", c, A)  # c . a_j (N, K, n); 0 on the facet's columns
    proj = np.where(np.abs(proj) <= 1e-12 * np.linalg.norm(A, axis=1)[:, None, :], 0.0, proj)
    with np.errstate(invalid="ignore"):  # inf * 0 where c . a_j = 0 and tau_max = inf
        upper = np.where(proj > 0, proj * hi, proj * lo)
        lower = np.where(proj > 0, proj * lo, proj * hi)
    h_plus = np.where(proj == 0, 0.0, upper).sum(-1)  # h_Z(c)
    h_minus = np.where(proj == 0, 0.0, lower).sum(-1)  # -h_Z(-c)
    cw = np.einsum("NKi,NMi->NKM", c, w_g[:, None, :] + V[None])
    slack = np.minimum(h_plus - cw.max(-1), cw.min(-1) - h_minus)  # (N, K)
    slack = np.where(np.linalg.norm(c, axis=-1) > 0, slack, np.inf)
    margin = np.where(finite & (rank == 6), slack.min(-1), -np.inf)
    return margin >= -tol, margin, np.where(finite, rank, 0)


def wrench_feasible(
    robot: Robot,
    zetas: ArrayLike,
    wrenches: ArrayLike | None = None,
    tension_limits: Sequence[float] | None = None,
    *,
    include_weight: bool = True,
    length_scale: float = 1.0,
    progress: ProgressCallback | None = None,
) -> WrenchWorkspace:
    """Wrench feasibility and margin of poses (N, 6) for the wrench set with vertices
    ``wrenches`` (M, 6) [N, N m] (world axes, about P; default the zero wrench).

    Parameters
    ----------
    robot : a robot with n >= 6 cables.
    zetas : (N, 6) pose rows [m, rad] in the robot's parametrization (:func:`pose_grid`).
    wrenches : (M, 6) vertices of W (:func:`box_wrenches`), or None.
    tension_limits : (tau_min, tau_max) [N]; default the robot's (or (1 N, inf)).
    include_weight : add the platform's weight wrench to every vertex.
    length_scale : [m] moments are divided by it in the margin (and the test's scaling).
    progress : callable(done, total) called after each chunk of :data:`CHUNK` poses.
    """
    if robot.n_cables < 6:
        raise ConfigurationError(
            f"{robot.n_cables} < 6 cables cannot resist arbitrary wrenches; the feasible poses "
            "of an under-actuated robot are its static workspace (cdpr_pin.statics)"
        )
    if not np.isfinite(length_scale) or length_scale <= 0:
        raise ConfigurationError(f"length_scale must be > 0 [m], got {length_scale}")
    zetas = np.asarray(zetas, dtype=float).reshape(-1, 6)
    lo, hi, limits = _limits(robot, tension_limits, robot.n_cables)
    V = _wrench_vertices(wrenches)
    S = np.array([1.0, 1.0, 1.0, 1.0 / length_scale, 1.0 / length_scale, 1.0 / length_scale])
    out = [np.empty(len(zetas), bool), np.empty(len(zetas)), np.empty(len(zetas), int)]
    for start in range(0, len(zetas), CHUNK):
        z = zetas[start : start + CHUNK]
        A = structure_matrix(robot, z) * S[None, :, None]
        w_g = applied_wrench(robot, z) if include_weight else np.zeros((len(z), 6))
        tol = 1e-9 * max(1.0, float(np.abs(w_g).max()), float(np.abs(V).max()), limits[0])
        for arr, part in zip(out, _feasible_chunk(A, w_g * S, V * S, lo, hi, tol)):
            arr[start : start + CHUNK] = part
        if progress is not None:
            progress(min(start + CHUNK, len(zetas)), len(zetas))
    return WrenchWorkspace(zetas, *out, V, limits, float(length_scale))  # type: ignore[arg-type, call-arg]


def wrench_feasible_workspace(
    robot: Robot,
    box: ArrayLike | None = None,
    shape: Sequence[int] | None = None,
    wrenches: ArrayLike | None = None,
    tension_limits: Sequence[float] | None = None,
    **options: Any,
) -> WrenchWorkspace:
    """:func:`wrench_feasible` over the grid :func:`pose_grid` of ``box`` (6, 2) [m, rad]
    (default :func:`default_pose_box`) with ``shape`` (6,) counts (default
    :data:`DEFAULT_COUNT` per open interval); ``options`` as :func:`wrench_feasible`."""
    box = default_pose_box(robot) if box is None else np.asarray(box, dtype=float)
    if shape is None and np.shape(box) == (6, 2):
        shape = tuple(1 if lo == hi else DEFAULT_COUNT for lo, hi in box)
    grid = pose_grid(box, shape)  # type: ignore[arg-type]
    return wrench_feasible(robot, grid, wrenches, tension_limits, **options)


def wrench_feasible_bruteforce(
    robot: Robot,
    zetas: ArrayLike,
    wrenches: ArrayLike | None = None,
    tension_limits: Sequence[float] | None = None,
    *,
    include_weight: bool = True,
) -> np.ndarray:
    """Reference for tests: rank(A) = 6 and one HiGHS LP ``find lo <= tau <= hi with
    A tau = w_g + v`` per pose and vertex v; feasible (N,) when all vertices are."""
    zetas = np.asarray(zetas, dtype=float).reshape(-1, 6)
    n = robot.n_cables
    lo, hi, _ = _limits(robot, tension_limits, n)
    V = _wrench_vertices(wrenches)
    A = structure_matrix(robot, zetas)
    w_g = applied_wrench(robot, zetas) if include_weight else np.zeros((len(zetas), 6))
    bounds = list(zip(lo, [None if not np.isfinite(h) else h for h in hi]))
    out = np.zeros(len(zetas), bool)
    for k in range(len(zetas)):
        if not np.isfinite(A[k]).all() or np.linalg.matrix_rank(A[k]) < 6:
            continue
        out[k] = all(
            linprog(np.zeros(n), A_eq=A[k], b_eq=w_g[k] + v, bounds=bounds).status == 0 for v in V
        )
    return out
