"""Weighted residuals of the self-calibration problem and their sparse analytic Jacobian.

Blocks (each divided by the standard deviation of its error, so that the cost is the
negative log-likelihood under Gaussian errors of the same variance):

* swivel, per sample: ``sigma(zeta_k) - sigma^0 - dsigma^k`` (Eq. 3.3) or
  ``sigma(zeta_k) - sigma^k`` (Eq. 3.14);
* lengths, per sample: ``l(zeta_k) - l^0 - dl_s(k)`` (Eq. 3.2 with the segment change);
* inclinometers (improved formulation): ``[roll, pitch](zeta_k) - measured``;
* velocity equations, per stencil: ``G_k = J_l(zeta_k) Z_k C / h`` (Eqs. 3.8, 3.15, 3.33);
* length-change prior (improved): ``delta_s - dl_s`` for segments s >= 1.

Jacobians come from :meth:`Robot.kinematics_batch` (Eqs. 2.51-2.53). The G_k rows also need
``d(J_l v)/d zeta = (Hess l) v``: the Hessian of each length w.r.t. zeta is assembled from the
twist second-order form ``xi'_l`` (Eq. 2.81, corrected as in docs/errata.md) and the
derivative of H (Eq. 2.55):
``l_ddot = zeta_dot^T (D^T xi'_l D + [0, 0; 0, M]) zeta_dot + J_l zeta_ddot``
with ``M_kj = xi_l,omega . dH/deps_k[:, j]`` (symmetrized).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from cdpr_pin.calibration.problem import Data, Formulation, Layout, unpack
from cdpr_pin.kinematics.closed_forms import xi_prime

if TYPE_CHECKING:
    from cdpr_pin.model.robot import InverseKinematics, Jacobians, Robot


def length_hessians(
    robot: Robot, poses: np.ndarray, ik: InverseKinematics, jac: Jacobians
) -> np.ndarray:
    """Hessians of the cable lengths w.r.t. zeta, (N, n, 6, 6), symmetric."""
    a_rel = ik.p_WA - poses[:, None, :3]
    _, _, xl_p = xi_prime(ik.geometry, a_rel, robot.pulleys.radius)
    D = jac.D[:, None]
    hess = np.swapaxes(D, -1, -2) @ xl_p @ D
    dH = robot.orientation.dH(poses[:, 3:])  # (N, 3, 3, 3), dH[:, k] = dH/d eps_k
    M = np.einsum("Nir,Nkrj->Nikj", jac.xi_lengths[..., 3:], dH)
    hess[..., 3:, 3:] += M
    return 0.5 * (hess + np.swapaxes(hess, -1, -2))


class Residuals:
    """Residual vector r(X) and sparse Jacobian dr/dX for one log and formulation."""

    def __init__(self, robot: Robot, data: Data, layout: Layout, formulation: Formulation) -> None:
        self.robot, self.data, self.layout, self.formulation = robot, data, layout, formulation
        noise = formulation.noise
        self.length_sd = formulation.length_sd or noise.length_model_sd
        c = data.coefficients
        self.velocity_sd = formulation.velocity_sd or self.length_sd * np.linalg.norm(c)
        self.swivel_sd, self.incl_sd = noise.swivel_sd, noise.inclinometer_sd
        self.dl_sd = noise.length_change_sd
        self.with_incl = formulation.inclinometer_residuals and layout.m == 6
        self.rows_per_sample = 2 * layout.n_cables + (2 if self.with_incl else 0)
        self.n_velocity = len(data.stencils) * layout.n_cables
        self.n_prior = layout.delta_slice.stop - layout.delta_slice.start
        self.n_rows = layout.n_samples * self.rows_per_sample + self.n_velocity + self.n_prior
        self._pattern = self._build_pattern()

    # -- residuals ---------------------------------------------------------------------
    def evaluate(
        self, x: np.ndarray, kin: tuple[InverseKinematics, Jacobians] | None = None
    ) -> np.ndarray:
        lay, dat = self.layout, self.data
        u = unpack(x, lay, dat)
        ik, jac = kin if kin is not None else self.robot.kinematics_batch(u.poses, check=False)
        swivel = ik.swivel - dat.swivel - (u.sigma0 if u.sigma0 is not None else 0.0)
        swivel = (swivel + np.pi) % (2 * np.pi) - np.pi
        lengths = ik.lengths - u.l0 - u.segment_changes[dat.segment_index]
        per_sample = [swivel / self.swivel_sd, lengths / self.length_sd]
        if self.with_incl:
            per_sample.append((u.poses[:, 3:5] - dat.roll_pitch) / self.incl_sd)
        parts = [np.hstack(per_sample).ravel()]
        if self.n_velocity:
            parts.append(self._velocity(u.poses, jac).ravel() / self.velocity_sd)
        if self.n_prior:
            prior = (u.segment_changes[1:] - dat.segment_dl[1:]).ravel()
            parts.append(prior / self.dl_sd)
        return np.concatenate(parts)

    def _velocity(self, poses: np.ndarray, jac: Jacobians) -> np.ndarray:
        st = self.data.stencils
        v = np.einsum("j,Kjc->Kc", self.data.coefficients, poses[st])
        return np.einsum("Kic,Kc->Ki", jac.lengths[st[:, 0]], v)

    # -- Jacobian ----------------------------------------------------------------------
    def jacobian(
        self, x: np.ndarray, kin: tuple[InverseKinematics, Jacobians] | None = None
    ) -> sp.csr_matrix:
        lay = self.layout
        u = unpack(x, lay, self.data)
        ik, jac = kin if kin is not None else self.robot.kinematics_batch(u.poses, check=False)
        cols = list(lay.pose_cols)
        blocks = [jac.swivel[..., cols] / self.swivel_sd, jac.lengths[..., cols] / self.length_sd]
        values = [np.concatenate(blocks, axis=1).ravel()]
        if self.with_incl:
            values.append(np.full(2 * lay.n_samples, 1.0 / self.incl_sd))
        values.append(self._global_values())
        if self.n_velocity:
            values.append(self._velocity_values(u.poses, ik, jac, cols))
        rows, columns = self._pattern
        data = np.concatenate(values)
        return sp.csr_matrix((data, (rows, columns)), shape=(self.n_rows, lay.size))

    def _velocity_values(
        self, poses: np.ndarray, ik: InverseKinematics, jac: Jacobians, cols: list[int]
    ) -> np.ndarray:
        st, c = self.data.stencils, self.data.coefficients
        k = st[:, 0]
        v = np.einsum("j,Kjc->Kc", c, poses[st])
        hess = length_hessians(self.robot, poses[k], _take(ik, k), _take_jac(jac, k))
        own = np.einsum("Kicd,Kd->Kic", hess, v)[..., cols]  # (K, n, m)
        J = jac.lengths[k][..., cols]
        stencil = c[None, :, None, None] * J[:, None]  # (K, N+1, n, m)
        stencil[:, 0] += own
        return (np.swapaxes(stencil, 1, 2) / self.velocity_sd).ravel()

    def _global_values(self) -> np.ndarray:
        lay = self.layout
        n, N = lay.n_cables, lay.n_samples
        vals = []
        if lay.has_sigma0:
            vals.append(np.full(N * n, -1.0 / self.swivel_sd))
        vals.append(np.full(N * n, -1.0 / self.length_sd))
        if lay.has_deltas:
            moved = np.count_nonzero(self.data.segment_index > 0)
            vals.append(np.full(moved * n, -1.0 / self.length_sd))
            vals.append(np.full(self.n_prior, 1.0 / self.dl_sd))
        return np.concatenate(vals)

    def _build_pattern(self) -> tuple[np.ndarray, np.ndarray]:
        """Row and column indices of every Jacobian entry, in the order of the values."""
        lay, dat = self.layout, self.data
        n, N, m, R = lay.n_cables, lay.n_samples, lay.m, self.rows_per_sample
        pose_idx = lay.pose_index()
        first = np.arange(N)[:, None] * R
        rows, cols = [], []
        r = (first[:, :, None] + np.arange(2 * n)[None, :, None]) + 0 * pose_idx[:, None, :]
        rows.append(r.ravel())
        cols.append(np.broadcast_to(pose_idx[:, None, :], (N, 2 * n, m)).ravel())
        if self.with_incl:
            rows.append((first + 2 * n + np.arange(2)).ravel())
            cols.append(pose_idx[:, 3:5].ravel())
        swivel_rows = (first + np.arange(n)).ravel()
        length_rows = (first + n + np.arange(n)).ravel()
        cable = np.tile(np.arange(n), N)
        if lay.has_sigma0:
            rows.append(swivel_rows)
            cols.append(lay.sigma0_slice.start + cable)
        rows.append(length_rows)
        cols.append(lay.l0_slice.start + cable)
        if lay.has_deltas:
            seg = np.repeat(dat.segment_index, n)
            moved = seg > 0
            rows.append(length_rows[moved])
            cols.append(lay.delta_slice.start + (seg[moved] - 1) * n + cable[moved])
            prior_rows = N * R + self.n_velocity + np.arange(self.n_prior)
            rows.append(prior_rows)
            cols.append(lay.delta_slice.start + np.arange(self.n_prior))
        if self.n_velocity:
            st = dat.stencils
            K, S = st.shape
            vrows = (
                N * R + np.arange(K)[:, None, None, None] * n + np.arange(n)[None, :, None, None]
            )
            vcols = pose_idx[st][:, None, :, :]  # (K, 1, S, m)
            shape = (K, n, S, m)
            rows.append(np.broadcast_to(vrows, shape).ravel())
            cols.append(np.broadcast_to(vcols, shape).ravel())
        return np.concatenate(rows), np.concatenate(cols)


def _take(ik: InverseKinematics, k: int | np.ndarray) -> InverseKinematics:
    from cdpr_pin.model.robot import InverseKinematics

    g = ik.geometry
    geo = type(g)(*(getattr(g, f)[k] for f in g.__dataclass_fields__))
    return InverseKinematics(ik.lengths[k], ik.swivel[k], ik.tangency[k], ik.p_WA[k], geo)


def _take_jac(jac: Jacobians, k: int | np.ndarray) -> Jacobians:
    return type(jac)(*(getattr(jac, f)[k] for f in jac.__dataclass_fields__))
