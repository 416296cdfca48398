"""Free and controlled pose coordinates (thesis Sec. 2.4).

With ``n`` cables only ``n`` pose coordinates ``zeta_c`` are controlled; the
``n_free = 6 - n`` others ``zeta_f`` follow from equilibrium. ``zeta_P = P zeta =
[zeta_c; zeta_f]`` (Eq. 2.83), ``J_P = J_l P^T = [J_c J_f]`` (Eq. 2.92) and the free
motions span the nullspace ``[-J_c^-1 J_f; I]`` (Eq. 2.95).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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


def coordinate_names(orientation: str) -> tuple[str, ...]:
    """Names of the six pose coordinates for a parametrization."""
    return POSITION_NAMES + ANGLE_NAMES.get(orientation, ("e1", "e2", "e3"))


def resolve_controlled(controlled, n_cables: int, orientation: str) -> tuple[int, ...]:
    """Indices of the controlled coordinates from names/indices (default by cable count)."""
    if not 1 <= n_cables <= 5:
        raise RobotDescriptionError(f"an under-actuated robot has 1 to 5 cables, not {n_cables}")
    if controlled is None:
        return tuple(sorted(DEFAULT_ORDER[:n_cables]))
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
    if len(set(indices)) != len(indices) or len(indices) != n_cables:
        raise RobotDescriptionError(
            f"controlled: need {n_cables} distinct coordinates (one per cable), got {controlled}"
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
    J_c: np.ndarray  # (n, n)
    J_f: np.ndarray  # (n, n_free)
    nullspace: np.ndarray  # (6, n_free)
    free_twist_basis: np.ndarray  # (6, n_free)
    condition: float  # condition number of J_c


def split(J_lengths: np.ndarray, D: np.ndarray, controlled: tuple[int, ...]) -> FreeControlledSplit:
    """Controlled/free partition of the proper length Jacobian ``J_l`` (n, 6)."""
    P = permutation_matrix(controlled)
    n = len(controlled)
    J_P = J_lengths @ P.T
    J_c, J_f = J_P[:, :n], J_P[:, n:]
    cond = float(np.linalg.cond(J_c))
    if not np.isfinite(cond) or cond > SINGULAR_COND:
        raise SingularPoseError(f"J_c is singular (condition number {cond:.3g}) at this pose")
    null_P = np.vstack([-np.linalg.solve(J_c, J_f), np.eye(6 - n)])
    nullspace = P.T @ null_P
    return FreeControlledSplit(P, J_c, J_f, nullspace, D @ nullspace, cond)
