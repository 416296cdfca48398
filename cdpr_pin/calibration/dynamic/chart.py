"""Minimal coordinates of a swing's initial state on the locked-cable manifold.

With n cables locked at lengths L the configurations form the (6 - n)-dimensional manifold
``l(q) = L`` and the velocities its tangent space ``J(q) v_b = 0``: a swing's free initial
state has ``2 (6 - n)`` coordinates ``(u, u_dot)``. The chart is built at a reference state
``q_ref`` (any pose near the manifold, e.g. a kinematic estimate):

* tangent basis ``B`` (6, 6 - n): null space of ``J(q_ref)``, orthonormal in the metric W
  (the nominal mass matrix); normal directions ``N = W^-1 J(q_ref)^T`` (6, n);
* pose ``q(u) = q_ref (+) (B u + N w)``, ``w`` (n,) solved by Newton so that ``l(q) = L``;
  the retraction ``(+)`` is ``p = p_ref + R_ref dp``, ``R = R_ref R(quat([dtheta / 2, 1]))``
  (to first order the exponential map);
* velocity ``v_b = P(q) B u_dot`` with the W-orthogonal projection
  ``P = 1 - W^-1 J^T (J W^-1 J^T)^-1 J`` onto the tangent space at q.

The map ``(u, u_dot, L) -> (q, v_b)`` is smooth and complex-step safe; ``B`` and ``N`` depend
on the reference only. After an accepted solver step the chart is re-centred at the new
state (:func:`recentre`), so it never folds (unlike a chart on fixed pose coordinates, e.g.
(roll, pitch), on ill-conditioned robots).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from cdpr_pin.calibration.dynamic.dynamics import quaternion_product
from cdpr_pin.exceptions import ConvergenceError
from cdpr_pin.simulation.dynamics import LockedCableDynamics, quaternion_matrix

MAX_STEP = 0.05  # [m, rad] largest Newton step on w (far starts do not overshoot)


@dataclass(frozen=True)
class Chart:
    """Reference states ``x_ref`` (K, 13), bases ``B`` (K, 6, f) and ``N`` (K, 6, n), metric
    ``W`` (6, 6) and its inverse."""

    x_ref: np.ndarray
    B: np.ndarray
    N: np.ndarray
    W: np.ndarray
    W_inv: np.ndarray

    def velocity_coordinates(self, v_b: np.ndarray) -> np.ndarray:
        """``u_dot = B^T W v_b`` (K, f) of body twists (K, 6) at the reference poses."""
        return np.einsum("kif,ij,kj->kf", self.B, self.W, v_b)


def make_chart(cables: LockedCableDynamics, x_ref: np.ndarray, W: np.ndarray) -> Chart:
    """Chart at reference states ``x_ref`` (K, 13) (only their poses are used)."""
    x_ref = np.array(x_ref, dtype=float)
    W = np.asarray(W, dtype=float)
    W_inv = np.linalg.inv(W)
    J = cables.cables_batch(x_ref[:, :7]).J  # (K, n, 6)
    L_chol = np.linalg.cholesky(W)  # W = L L^T: null space of J in the W metric
    B = []
    for Jk in J:
        Z = scipy.linalg.null_space(Jk @ np.linalg.inv(L_chol.T))  # orthonormal
        B.append(np.linalg.solve(L_chol.T, Z))  # B^T W B = 1
    N = W_inv @ np.swapaxes(J, -1, -2)
    return Chart(x_ref, np.array(B), N, W, W_inv)


def retract(x_ref: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Poses ``q_ref (+) delta`` (..., 7) for body perturbations ``delta`` (..., 6)."""
    R_ref = quaternion_matrix(x_ref[..., :7])
    p = x_ref[..., :3] + (R_ref @ delta[..., :3, None])[..., 0]
    half = np.concatenate([0.5 * delta[..., 3:], np.ones_like(delta[..., :1])], axis=-1)
    quat = quaternion_product(x_ref[..., 3:7], half)
    quat = quat / np.sqrt((quat * quat).sum(axis=-1, keepdims=True))
    return np.concatenate([p, quat], axis=-1)


def initial_states(
    cables: LockedCableDynamics,
    chart: Chart,
    rows: np.ndarray,
    u: np.ndarray,
    u_dot: np.ndarray,
    L: np.ndarray,
    w0: np.ndarray | None = None,
    tol: float = 1e-13,
    max_iter: int = 60,
) -> tuple[np.ndarray, np.ndarray]:
    """States (B, 13) on the manifolds ``l = L`` (B, n) of chart rows ``rows`` (B,).

    ``u``, ``u_dot`` (B, f) chart coordinates (any dtype: tangents pass). Returns the states
    and the solved ``w`` (real part: a warm start for the next call).

    Raises
    ------
    ConvergenceError
        The Newton iteration on ``w`` does not reach ``tol`` [m] (the reference pose is too
        far from the manifold ``l = L``).
    """
    x_ref, B, N = chart.x_ref[rows], chart.B[rows], chart.N[rows]
    base = (B @ u[..., None])[..., 0]
    dtype = np.result_type(u, L, float)
    w = np.zeros((len(rows), N.shape[-1]), dtype=dtype) if w0 is None else w0 + 0 * L
    settled = 0
    for _ in range(max_iter):
        cs = cables.cables_batch(retract(x_ref, base + (N @ w[..., None])[..., 0]))
        res = cs.lengths - L
        step = np.linalg.solve(cs.J @ N, res[..., None])[..., 0]
        size = np.sqrt((np.real(step) ** 2).sum(axis=-1))[..., None]  # real part only
        w = w - step * np.minimum(1.0, MAX_STEP / np.maximum(size, 1e-300))  # trust region
        if np.max(np.abs(np.real(res))) < tol:
            settled += 1
            if settled >= 2:  # one more step converges the tangents as well
                break
    else:
        worst = float(np.abs(np.real(res)).max())
        raise ConvergenceError(
            f"initial state not on the locked-cable manifold (|l - L| = {worst:.3g} m after "
            f"{max_iter} Newton steps): the reference pose is too far from l = L",
            {"residual": worst},
        )
    q = retract(x_ref, base + (N @ w[..., None])[..., 0])
    J = cables.cables_batch(q).J
    v = (B @ u_dot[..., None])[..., 0]
    WiJt = chart.W_inv @ np.swapaxes(J, -1, -2)
    v = v - (WiJt @ np.linalg.solve(J @ WiJt, J @ v[..., None]))[..., 0]
    return np.concatenate([q, v], axis=-1), np.real(w)


def recentre(
    cables: LockedCableDynamics, chart: Chart, x_new: np.ndarray
) -> tuple[Chart, np.ndarray]:
    """The chart re-centred at states ``x_new`` (K, 13) on their manifolds, and the velocity
    coordinates ``u_dot`` (K, f) of their velocities in it (``u = 0`` there)."""
    x_new = np.real(x_new)
    new = make_chart(cables, x_new, chart.W)
    return new, new.velocity_coordinates(x_new[:, 7:])
