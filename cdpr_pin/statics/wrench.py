"""Equilibrium wrench of the suspended platform and its pose derivatives (batched).

With straight, massless cables that can only pull, cable i acts on the platform with the
force ``-tau_i t_i`` at A_i (``t_i`` points from the exit point B_i to A_i, Eq. 2.6). The
wrench about P in world axes is, with the length Jacobian row ``xi_l = [t; a' x t]``
(Eq. 2.46) and the weight at the COG G (``p'_G = R p_PG``),

.. math:: W(\\zeta, \\tau) = -\\Xi_l^T \\tau + [m g;\\ p'_G \\times m g] + w_{ext} = 0 .

Its derivative with respect to a small displacement ``dx = [dp; dtheta]`` (rotation in world
axes, ``dx = D d zeta``, Eq. 2.27) uses ``dt = G da`` with
``G = n n^T / |rho| + sin(psi) w w^T / (u . varrho)`` (from Eqs. 2.34, 2.41) and
``da = dp + dtheta x a'``; since ``B^T n = [n, a' x n]``, ``B^T G B = |rho| xi_psi xi_psi^T +
sin(psi) (u . varrho) xi_sigma xi_sigma^T`` with the twist rows of Eqs. (2.41), (2.34):

.. math:: \\frac{\\partial W}{\\partial x} = -\\sum_i \\tau_i \\left(B_i^T G_i B_i +
   \\begin{bmatrix}0&0\\\\0&[t_i]_\\times[a'_i]_\\times\\end{bmatrix}\\right)
   + \\begin{bmatrix}0&0\\\\0&[m g]_\\times[p'_G]_\\times\\end{bmatrix},
   \\quad B_i = [I,\\ -[a'_i]_\\times].

The thesis has no statics equations of its own (it cites them); these follow from the
kinematics of Ch. 2 and are checked against finite differences in ``tests/test_statics*.py``.
The per-cable matrix ``d xi_l / dx`` has the quadratic form of ``xi'_l`` of Eq. (2.81) only
with that equation's erratum (lower block of ``A_t`` is ``[a']x [t]x``, not ``[a']x t``; see
docs/errata.md); a test checks the agreement.
Everything here uses the closed forms of :meth:`Robot.kinematics_batch` (no Pinocchio call),
with only the length Jacobians and no angles computed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.kinematics.closed_forms import twist_row
from cdpr_pin.kinematics.spatial import as_pose, cross

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


@dataclass(frozen=True)
class PoseTerms:
    """Kinematic quantities of N poses that statics needs (arrays lead with N)."""

    zeta: np.ndarray  # (N, 6)
    R: np.ndarray  # (N, 3, 3) R_WP
    lengths: np.ndarray  # (N, n) [m]
    J_lengths: np.ndarray  # (N, n, 6) proper length Jacobian (Eq. 2.53)
    xi: np.ndarray  # (N, n, 6) Xi_l rows w.r.t. the twist (Eq. 2.50)
    D: np.ndarray  # (N, 6, 6) (Eq. 2.27)
    a_rel: np.ndarray  # (N, n, 3) a'_i = a_i - p, world axes [m]
    t: np.ndarray  # (N, n, 3)
    bend_rows: np.ndarray  # (N, 2n, 6) xi_psi, xi_sigma rows (Eqs. 2.41, 2.34)
    bend_weights: np.ndarray  # (N, 2n) |rho|, sin(psi) (u . varrho)
    weight_wrench: np.ndarray  # (N, 6) [m g; p'_G x m g]


def pose_terms(robot: Robot, zetas: ArrayLike, check: bool = False) -> PoseTerms:
    """Batch kinematics for statics at poses (N, 6) (or (6,), treated as N = 1)."""
    zetas = as_pose(zetas, "zeta").reshape(-1, 6)
    variables = ("lengths", "tangency", "swivel")
    ik, jac = robot.kinematics_batch(zetas, check, jacobians=variables, angles=False)
    g = ik.geometry
    rows = np.concatenate([jac.xi_tangency, jac.xi_swivel], axis=1)
    weights = np.concatenate([g.rho_norm, g.sin_tangency * g.varrho_u], axis=1)
    a_rel = ik.p_WA - zetas[:, None, :3]
    R = ik.R_WP
    return PoseTerms(zetas, R, g.lengths, jac.lengths, jac.xi_lengths, jac.D, a_rel, g.t, rows,  # type: ignore[arg-type]
                     weights, weight_wrench(robot, R))  # type: ignore[arg-type]  # fmt: skip


def residual_at(
    robot: Robot, zetas: ArrayLike, tensions: ArrayLike, external: NDArray[np.float64] | None = None
) -> np.ndarray:
    """Equilibrium residual W (N, 6) at poses (N, 6) without Jacobians (cheaper)."""
    zetas = as_pose(zetas, "zeta").reshape(-1, 6)
    ik = robot.inverse_kinematics_batch(zetas, check=False, angles=False)
    xi = twist_row(ik.geometry.t, ik.p_WA - zetas[:, None, :3])
    W = weight_wrench(robot, ik.R_WP) - np.einsum("Nni,Nn->Ni", xi, tensions)  # type: ignore[arg-type]
    return W if external is None else W + external


def _skew_skew(a: Any, b: NDArray[np.float64]) -> Any:
    """[a]x [b]x = b a^T - (a . b) I (..., 3, 3)."""
    out = _outer(b, a)
    d = np.einsum("...i,...i->...", a, b)
    for k in range(3):
        out[..., k, k] -= d
    return out


def _outer(x: Any, y: Any) -> Any:
    return x[..., :, None] * y[..., None, :]


def weight_wrench(robot: Robot, R_WP: NDArray[np.float64]) -> np.ndarray:
    """Gravity wrench about P, world axes, (N, 6) [N, N m]: ``[m g; (R p_PG) x m g]``."""
    weight = robot.platform.mass * robot.platform.gravity
    p_G = np.asarray(R_WP) @ robot.platform.p_PG
    out = np.empty((*p_G.shape[:-1], 6))
    out[..., :3] = weight
    out[..., 3:] = cross(p_G, weight)
    return out


def external_wrench_array(external_wrench: NDArray[np.float64] | None, count: int) -> np.ndarray:
    """External wrench ``[f; m_P]`` (world axes, constant) broadcast to (count, 6)."""
    if external_wrench is None:
        return np.zeros((count, 6))
    w = as_pose(external_wrench, "external_wrench")
    return np.broadcast_to(w, (count, 6))


def residual(
    terms: PoseTerms, tensions: NDArray[np.float64], external: NDArray[np.float64] | None = None
) -> np.ndarray:
    """Equilibrium residual W (N, 6) [N, N m] for tensions (N, n) [N]."""
    W = terms.weight_wrench - np.einsum("Nni,Nn->Ni", terms.xi, tensions)
    return W if external is None else W + external


def wrench_derivative(robot: Robot, terms: PoseTerms, tensions: NDArray[np.float64]) -> np.ndarray:
    """dW/dx (N, 6, 6) w.r.t. ``dx = [dp; dtheta_world]`` at fixed tensions (module doc)."""
    tau2 = np.concatenate([tensions, tensions], axis=1)
    X = terms.bend_rows
    K = -(np.swapaxes(X, -1, -2) @ (X * (tau2 * terms.bend_weights)[..., None]))
    ta = terms.a_rel * tensions[..., None]  # sum_i tau_i [t_i]x [a'_i]x = sum a t^T - (a.t) I
    K[:, 3:, 3:] -= np.swapaxes(ta, -1, -2) @ terms.t
    trace = np.einsum("Nni,Nni->N", ta, terms.t)
    for k in range(3):
        K[:, 3 + k, 3 + k] += trace
    weight = robot.platform.mass * robot.platform.gravity
    p_G = terms.R @ robot.platform.p_PG
    K[:, 3:, 3:] += _skew_skew(np.broadcast_to(weight, p_G.shape), p_G)
    return K


def residual_jacobian(robot: Robot, terms: PoseTerms, tensions: NDArray[np.float64]) -> np.ndarray:
    """dW/dzeta (N, 6, 6) at fixed tensions; dW/dtau is ``-Xi_l^T``."""
    return wrench_derivative(robot, terms, tensions) @ terms.D


def lagrangian_hessian(
    robot: Robot,
    terms: PoseTerms,
    tensions: NDArray[np.float64],
    external: NDArray[np.float64] | None = None,
) -> np.ndarray:
    """Hessian (N, 6, 6) of ``U(zeta) + tau . l(zeta)`` in pose coordinates.

    ``U = -m g . p_G`` is the potential energy; its gradient is ``-D^T W`` so the Hessian is
    ``-D^T dW/dx D - [0; dH_k^T W_m]`` (column 3 + k), symmetric for a conservative load.
    """
    W = residual(terms, tensions, external)
    Hess = -np.swapaxes(terms.D, -1, -2) @ wrench_derivative(robot, terms, tensions) @ terms.D
    dH = robot.orientation.dH(terms.zeta[:, 3:])  # (N, k, 3, 3)
    Hess[:, 3:, 3:] -= np.einsum("Nkji,Nj->Nik", dH, W[:, 3:])
    return Hess


def least_squares_tensions(
    terms: PoseTerms, external: NDArray[np.float64] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Tensions (N, n) minimising |W| at fixed poses, and the remaining |W| (N,)."""
    target = terms.weight_wrench if external is None else terms.weight_wrench + external
    A = terms.xi  # (N, n, 6): W = target - A^T tau
    normal = A @ np.swapaxes(A, -1, -2)
    rhs = np.einsum("Nni,Ni->Nn", A, target)
    try:
        tau = np.linalg.solve(normal, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        tau = np.einsum("Nnm,Nm->Nn", np.linalg.pinv(normal), rhs)
    return tau, np.linalg.norm(residual(terms, tau, external), axis=-1)
