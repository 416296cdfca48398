"""Free and controlled pose coordinates (thesis Sec. 2.4).

With ``n < 6`` cables only ``n`` pose coordinates ``zeta_c`` are controlled; the
``n_free = 6 - n`` others ``zeta_f`` follow from equilibrium. ``zeta_P = P zeta =
[zeta_c; zeta_f]`` (Eq. 2.83), ``J_P = J_l P^T = [J_c J_f]`` (Eq. 2.92) and the free
motions span the nullspace ``[-J_c^-1 J_f; I]`` (Eq. 2.95).

With ``n >= 6`` cables (fully constrained, or redundant for n > 6) all six coordinates are
controlled and none is free: ``J_c = J_l`` (n, 6), ``J_f`` and the nullspace are empty.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from cdpr_pin.exceptions import RobotDescriptionError, SingularPoseError

POSITION_NAMES = ("x", "y", "z")
ANGLE_NAMES = {
    "rpy": ("roll", "pitch", "yaw"),
    "tilt_torsion": ("tilt_azimuth", "tilt", "torsion"),
    "tait_bryan": ("e1", "e2", "e3"),
    "euler_zyz": ("e1", "e2", "e3"),
}
# Default controlled sets (sorted indices into zeta) by number of cables.
DEFAULT_ORDER = (2, 0, 1, 5, 3, 4)  # z, x, y, yaw, then the two tilt angles
SINGULAR_COND = 1e10
#: Indices into an RPY pose of x, y, z, yaw: the unknowns when roll and pitch are measured.
CONTROLLED_RPY = (0, 1, 2, 5)
#: Indices into an RPY pose of roll and pitch.
TILT_RPY = (3, 4)


def condition_number(J: ArrayLike) -> np.ndarray:
    """2-norm condition numbers of matrices J (..., m, k) from their singular values; inf
    where J is not finite or numerically rank deficient (smallest singular value below
    ``max(m, k) eps`` times the largest, the rank tolerance of :func:`numpy.linalg.matrix_rank`:
    beyond it the ratio is rounding noise)."""
    J = np.asarray(J, dtype=float)
    out = np.full(J.shape[:-2], np.inf)
    finite = np.isfinite(J).all(axis=(-2, -1))
    if np.any(finite):
        s = np.linalg.svd(J[finite], compute_uv=False)
        tol = max(J.shape[-2:]) * np.finfo(float).eps * s[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            out[finite] = np.where(s[..., -1] > tol, s[..., 0] / s[..., -1], np.inf)
    return out


def coordinate_names(orientation: str) -> tuple[str, ...]:
    """Names of the six pose coordinates for a parametrization."""
    return POSITION_NAMES + ANGLE_NAMES.get(orientation, ("e1", "e2", "e3"))


def n_controlled(n_cables: int) -> int:
    """Number of controlled coordinates: ``min(n, 6)``."""
    return min(int(n_cables), 6)


def free_coordinates(controlled: Sequence[int]) -> tuple[int, ...]:
    """Indices of the free coordinates (those not in ``controlled``), ascending."""
    return tuple(i for i in range(6) if i not in controlled)


def resolve_controlled(
    controlled: Sequence[int | str] | None, n_cables: int, orientation: str
) -> tuple[int, ...]:
    """Indices of the controlled coordinates from names/indices (default by cable count).

    ``min(n, 6)`` distinct coordinates: with n >= 6 cables all six (the default).
    """
    if isinstance(n_cables, bool) or not isinstance(n_cables, (int, np.integer)) or n_cables < 1:
        raise RobotDescriptionError(f"a cable robot needs at least 1 cable, not {n_cables!r}")
    count = n_controlled(n_cables)
    if controlled is None:
        return tuple(sorted(DEFAULT_ORDER[:count]))
    names = coordinate_names(orientation)
    generic = ("x", "y", "z", "e1", "e2", "e3")
    indices = []
    for c in controlled:
        if isinstance(c, (int, np.integer)) and 0 <= c < 6:
            indices.append(int(c))
        elif c in names or c in generic:
            indices.append(names.index(c) if c in names else generic.index(c))
        else:
            raise RobotDescriptionError(f"controlled: unknown coordinate {c!r}; use {names}")
    if len(set(indices)) != len(indices) or len(indices) != count:
        what = "one per cable" if n_cables < 6 else f"all six with {n_cables} cables"
        raise RobotDescriptionError(
            f"controlled: need {count} distinct coordinates ({what}), got {controlled}"
        )
    return tuple(sorted(indices))


def permutation_matrix(controlled: tuple[int, ...]) -> np.ndarray:
    """P (6, 6) with ``P zeta = [zeta_c; zeta_f]`` (Eq. 2.83)."""
    order = list(controlled) + [i for i in range(6) if i not in controlled]
    return np.eye(6)[order]


@dataclass(frozen=True)
class FreeControlledSplit:
    """Sec. 2.4 at one pose. ``nullspace`` is J_l^perp^T (6, n_free): ``zeta_dot =
    nullspace @ zeta_f_dot`` keeps the lengths constant (Eqs. 2.95, 2.98);
    ``free_twist_basis = D @ nullspace`` is Xi_l^perp^T (Eq. 2.99)."""

    P: np.ndarray
    J_c: np.ndarray  # (n, n) ((n, 6) with n >= 6 cables)
    J_f: np.ndarray  # (n, n_free)
    nullspace: np.ndarray  # (6, n_free)
    free_twist_basis: np.ndarray  # (6, n_free)
    condition: float  # condition number of J_c (2-norm, from the singular values)


def split(J_lengths: np.ndarray, D: np.ndarray, controlled: tuple[int, ...]) -> FreeControlledSplit:
    """Controlled/free partition of the proper length Jacobian ``J_l`` (n, 6).

    Raises :class:`SingularPoseError` when J_c is (numerically) rank deficient.
    """
    P = permutation_matrix(controlled)
    m = len(controlled)
    J_P = J_lengths @ P.T
    J_c, J_f = J_P[:, :m], J_P[:, m:]
    cond = float(condition_number(J_c))
    if not np.isfinite(cond) or cond > SINGULAR_COND:
        raise SingularPoseError(f"J_c is singular (condition number {cond:.3g}) at this pose")
    if m == 6:  # n >= 6 cables: no free coordinates
        empty = np.zeros((6, 0))
        return FreeControlledSplit(P, J_c, J_f, empty, empty.copy(), cond)
    null_P = np.vstack([-np.linalg.solve(J_c, J_f), np.eye(6 - m)])
    nullspace = P.T @ null_P
    return FreeControlledSplit(P, J_c, J_f, nullspace, D @ nullspace, cond)
