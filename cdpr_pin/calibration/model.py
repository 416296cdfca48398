"""Per-sample residual rows of the calibration and their analytic Jacobians (issue 16).

Rows of sample k (:class:`~cdpr_pin.calibration.data.RowLayout`), unweighted:

* lengths  ``l(zeta_k) - l0 - d_k - c (tau_k - tau_ref) - s dl_k + dl/dD dD + dl/da da``
  with ``d_k`` the measured change ``dl_k`` or, with estimated segment changes, the unknown
  change of the sample's segment (Eq. 3.2 with the segment change); ``l(zeta)`` Eq. 2.23;
* swivel   ``wrap(sigma(zeta_k) - sigma_k - sigma0)`` (Eqs. 2.10, 3.1, 3.14);
* roll, pitch  ``tilt(R_PI^T R_k^T e_up) - rp_meas(t_k + lag)`` (:mod:`.measurement`);
* yaw      ``wrap(heading(R_k R_PI) - yaw_meas(t_k + lag) - yaw_offset)``;
* equilibrium (optional) ``W(zeta_k, tau_k)`` with the COG offset (statics.wrench).

Pose Jacobian A_k (m, 6): ``J_l``, ``J_sigma`` (Eqs. 2.51-2.53, ``Robot.kinematics_batch``),
``d tilt / d g . R_PI^T R^T [e_up]x H``, ``d heading / d w . H``, ``dW/dzeta``.
Global Jacobian B_k (m, q), compact (:mod:`.layout`): -1 (l0, sigma0, segment changes),
``-(tau - tau_ref)`` (compliance), ``-dl`` (scale), ``d tilt / d g [g_I]x J_r`` (mount),
``-d rp_meas / dt`` (lag), -1 (yaw offset), ``-t_i``, ``t_i^T R`` (pulley, anchor
corrections, first order: the model error is ``|d|^2 / l``, 14 um for 5 mm at 1.8 m), and
``-[m g]x R`` (COG, moment rows).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, overload

import numpy as np

from cdpr_pin.calibration.data import CalibrationData
from cdpr_pin.calibration.layout import LOCAL, GlobalLayout
from cdpr_pin.calibration.measurement import (
    ShiftedSignal,
    heading,
    right_jacobian,
    rotation_from_vector,
    tilt_angles,
    tilt_jacobian,
    up_vector,
)
from cdpr_pin.kinematics import NUMBA
from cdpr_pin.kinematics.spatial import skew, wrap_angle

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from cdpr_pin.model.robot import Robot


#: the cable rows from the compiled kernel (:func:`~cdpr_pin.kinematics.compiled.pose_rows_into`)
#: and the per-sample loops of :mod:`.schur` from :mod:`.kernels` when numba is installed
#: (:data:`cdpr_pin.kinematics.NUMBA`), else the numpy code; a switch for the tests, which
#: compare both
COMPILED = NUMBA


@dataclass(frozen=True)
class CableRows:
    """Lengths, swivel angles (N, n), rotations R_WP (N, 3, 3), the proper Jacobians of the
    lengths and swivel angles (N, n, 6) and H (N, 3, 3) (Eq. 2.27) of N poses; with
    ``twists`` the twist rows (N, n, 6) too. Jacobians None without ``jacobians``."""

    lengths: np.ndarray
    swivel: np.ndarray
    R_WP: np.ndarray
    J_lengths: np.ndarray | None = None
    J_swivel: np.ndarray | None = None
    H: np.ndarray | None = None
    xi_lengths: np.ndarray | None = None
    xi_swivel: np.ndarray | None = None


def cable_rows(robot: Robot, poses: np.ndarray, jacobians: bool = True, twists: bool = False,
               lengths_only: bool = False) -> CableRows:  # fmt: skip
    """The cable rows of the residuals at ``poses`` (N, 6), no singularity check (NaN
    there): by the compiled kernel (:data:`COMPILED`, not for ``twists``), else by
    ``robot.kinematics_batch`` (``lengths_only``: there without the swivel rows and angles,
    which are then None). The compiled loop replaces ~100 numpy calls per evaluation:
    the calibration's small batches (80-2,200 poses) cost calls, not arithmetic."""
    if COMPILED and not twists:
        from cdpr_pin.kinematics import compiled  # first use: imports numba

        lengths, swivel, R, H, J_l, J_s = compiled.batch_rows(
            poses, robot.orientation, robot.fast_kinematics.cables, jacobians
        )
        if not jacobians:
            return CableRows(lengths, swivel, R)
        return CableRows(lengths, swivel, R, J_l, J_s, H)
    if not jacobians:
        ik = robot.inverse_kinematics_batch(poses, check=False)
        return CableRows(ik.lengths, ik.swivel, ik.R_WP)
    if lengths_only:
        ik, jac = robot.kinematics_batch(poses, check=False, jacobians=("lengths",), angles=False)
        return CableRows(ik.lengths, ik.swivel, ik.R_WP, jac.lengths, None, jac.D[:, 3:, 3:])
    ik, jac = robot.kinematics_batch(poses, check=False, jacobians=("lengths", "swivel"))
    return CableRows(ik.lengths, ik.swivel, ik.R_WP, jac.lengths, jac.swivel, jac.D[:, 3:, 3:],
                     jac.xi_lengths, jac.xi_swivel)  # fmt: skip


class Problem:
    """One log, one robot, the estimated globals and the current noise model.

    ``sd`` (m,) standard deviation of each row type [SI]; ``tau_ref`` (n,) the reference
    tension of l0 (mean tension: l0 is the length at the mean load); ``mount0`` (3,) and
    ``lag0`` the known inclinometer mount and delay around which the nuisances are estimated.
    """

    def __init__(self, robot: Robot, data: CalibrationData, layout: GlobalLayout, sd: ArrayLike,
                 tau_ref: ArrayLike | None = None, mount0: ArrayLike = (0.0, 0.0, 0.0),
                 lag0: float = 0.0) -> None:  # fmt: skip
        self.robot, self.data, self.layout = robot, data, layout
        self.rows = data.rows
        self.sd = np.asarray(sd, dtype=float).copy()
        self.up = up_vector(robot)
        self.R0 = rotation_from_vector(mount0)
        self.lag0 = float(lag0)
        self.columns = layout.columns(data.segment)
        n = data.n_cables
        if tau_ref is None and data.tensions is not None:
            tau = np.where(data.valid[:, self.rows.lengths], data.tensions, np.nan)
            tau_ref = np.nan_to_num(np.nanmean(np.where(np.isfinite(tau), tau, np.nan), axis=0))
        self.tau_ref = None if tau_ref is None else np.asarray(tau_ref, dtype=float)
        self.dtau = (
            np.zeros((data.n_samples, n)) if data.tensions is None
            else np.nan_to_num(data.tensions - self.tau_ref)
        )  # fmt: skip
        self.dl = np.nan_to_num(data.length_changes)
        self.incl = (
            None if data.roll_pitch is None else ShiftedSignal(data.t, data.roll_pitch, data.run)
        )
        self.yaw_signal = None if data.yaw is None else ShiftedSignal(
            data.t, np.nan_to_num(data.yaw), data.run)  # fmt: skip

    @property
    def m(self) -> int:
        return self.rows.m

    @property
    def n_samples(self) -> int:
        return self.data.n_samples

    def weights(self, rows: np.ndarray | None = None) -> np.ndarray:
        """(N, m) row weights ``valid / sd``."""
        w = self.data.valid / self.sd[None, :]
        return w if rows is None else w[rows]

    # -- residuals -----------------------------------------------------------------------
    def _mount(self, values: dict) -> tuple[np.ndarray, np.ndarray]:
        a = np.zeros(3)
        if "mount" in values:
            m = np.asarray(values["mount"], dtype=float)
            a[: len(m)] = m
        return a, self.R0 @ rotation_from_vector(a)

    def _lag(self, values: dict) -> float:
        return self.lag0 + (float(values["lag"][0]) if "lag" in values else 0.0)

    def length_terms(self, values: dict, sel: np.ndarray | slice) -> np.ndarray:
        """The data-and-nuisance part subtracted from l(zeta) in the length rows."""
        out = values["l0"][None, :] + np.zeros((len(self.dl[sel]), 1))
        if LOCAL in values and self.layout.local:
            out = out + values[LOCAL][self.data.segment[sel]]
        else:
            out = out + self.dl[sel]
        if "compliance" in values:
            out = out + values["compliance"] * self.dtau[sel]
        if "length_scale" in values:
            out = out + values["length_scale"] * self.dl[sel]
        return out

    @overload
    def evaluate(self, poses: ArrayLike, g: np.ndarray, jacobians: Literal[False],
                 rows: np.ndarray | None = None,
                 global_jacobian: bool = True) -> np.ndarray: ...  # fmt: skip

    @overload
    def evaluate(self, poses: ArrayLike, g: np.ndarray, jacobians: Literal[True] = True,
                 rows: np.ndarray | None = None, global_jacobian: bool = True,
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]: ...  # fmt: skip

    def evaluate(self, poses: ArrayLike, g: np.ndarray, jacobians: bool = True,
                 rows: np.ndarray | None = None, global_jacobian: bool = True,
                 ) -> np.ndarray | tuple[np.ndarray, np.ndarray, np.ndarray | None]:  # fmt: skip
        """Unweighted residuals r (N, m) and, with ``jacobians``, A (N, m, 6) and the compact
        B (N, m, q) (None without ``global_jacobian``) at ``poses`` (N, 6) of the samples
        ``rows`` (None: all)."""
        sel = slice(None) if rows is None else rows
        R, _n = self.rows, self.data.n_cables
        values = self.layout.unpack(g)
        poses = np.asarray(poses, dtype=float)
        twists = (
            jacobians
            and global_jacobian
            and (self.layout.has("pulleys") or self.layout.has("anchors"))
        )
        ik = jac = cable_rows(self.robot, poses, jacobians, twists)
        N = len(poses)
        r = np.zeros((N, R.m))
        r[:, R.lengths] = ik.lengths - self.length_terms(values, sel)
        swivel = ik.swivel - self.data.swivel[sel]
        if "sigma0" in values:
            swivel = swivel - values["sigma0"]
        r[:, R.swivel] = wrap_angle(swivel)
        Rw = ik.R_WP
        ctx = self._context(Rw, values)
        R_PI = ctx["R_PI"]
        if self.incl is not None:
            r[:, R.roll_pitch] = wrap_angle(tilt_angles(ctx["g_I"]) - ctx["meas"][sel])
        if self.yaw_signal is not None:
            yaw, dyaw_left, ctx["dyaw_right"] = heading(Rw @ R_PI)
            ymeas = ctx["ymeas"]
            r[:, R.yaw] = wrap_angle(yaw - ymeas[sel, 0] - values.get("yaw_offset", [0.0])[0])
        if R.statics:
            r[:, R.equilibrium], statics_terms = self._equilibrium(poses, values, sel)
            ctx["statics"] = statics_terms
        r[~self.data.valid[sel]] = 0.0  # missing readings: NaN there
        if not jacobians:
            return r
        g_I = ctx["g_I"]
        A = np.zeros((N, R.m, 6))
        A[:, R.lengths] = jac.J_lengths
        A[:, R.swivel] = jac.J_swivel
        H = jac.H
        if g_I is not None:
            Jt = tilt_jacobian(g_I)  # (N, 2, 3)
            # d tilt / d w = Jt R_PI^T R^T [e_up]x; the constant factors as (2N, 3) products
            left = (Jt.reshape(-1, 3) @ R_PI.T).reshape(N, 2, 3) @ np.swapaxes(Rw, 1, 2)
            left = (left.reshape(-1, 3) @ skew(self.up)).reshape(N, 2, 3)
            A[:, R.roll_pitch, 3:] = left @ H
        if self.yaw_signal is not None:
            A[:, R.yaw, 3:] = np.einsum("kj,kji->ki", dyaw_left, H)
        if R.statics:
            A[:, R.equilibrium] = self._equilibrium_jacobian(statics_terms, values, sel)
        if not global_jacobian:
            return r, A, None
        return r, A, self._global_jacobian(N, sel, jac, Rw, ctx)

    def _context(self, Rw: np.ndarray, values: dict) -> dict:
        """The inclinometer and yaw terms shared by the residuals and both Jacobians:
        ``a``, ``R_PI``, ``g_I`` (N, 3) (None without inclinometer), readings at the lag
        (``meas``, ``ymeas``) and their slopes."""
        a, R_PI = self._mount(values)
        lag = self._lag(values)
        ctx: dict = {"a": a, "R_PI": R_PI, "g_I": None}
        if self.incl is not None:
            g_P = np.einsum("kji,j->ki", Rw, self.up)  # R^T e_up
            ctx["g_I"] = g_P @ R_PI  # rows (R_PI^T g_P)^T
            ctx["meas"], ctx["slope"] = self.incl.at(lag)
        if self.yaw_signal is not None:
            ctx["ymeas"], ctx["yslope"] = self.yaw_signal.at(lag)
        return ctx

    def global_jacobian(self, poses: ArrayLike, g: np.ndarray,
                        rows: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
        """The compact B (N, m, q) of :meth:`evaluate` alone: from the rotations of the poses
        (no cable kinematics) unless pulley or anchor corrections are estimated."""
        if self.layout.has("pulleys") or self.layout.has("anchors"):
            return self.evaluate(poses, g, rows=rows)[2]  # type: ignore[return-value]
        sel = slice(None) if rows is None else rows
        poses = np.asarray(poses, dtype=float)
        Rw = self.robot.orientation.matrix(poses[:, 3:])
        ctx = self._context(Rw, self.layout.unpack(g))
        if self.yaw_signal is not None:
            ctx["dyaw_right"] = heading(Rw @ ctx["R_PI"])[2]
        if self.rows.statics:
            ctx["statics"] = self._equilibrium(poses, self.layout.unpack(g), sel)[1]
        return self._global_jacobian(len(poses), sel, None, Rw, ctx)

    def _global_jacobian(self, N: int, sel: np.ndarray | slice, jac: CableRows | None,
                         Rw: np.ndarray, ctx: dict) -> np.ndarray:  # fmt: skip
        R, n, lay = self.rows, self.data.n_cables, self.layout
        B = np.zeros((N, R.m, lay.q))
        sl = lay.slices()
        idx = np.arange(n)
        lr, sr = R.lengths.start, R.swivel.start
        if "l0" in sl:
            B[:, lr + idx, sl["l0"].start + idx] = -1.0
        if "sigma0" in sl:
            B[:, sr + idx, sl["sigma0"].start + idx] = -1.0
        if "compliance" in sl:
            B[:, lr + idx, sl["compliance"].start + idx] = -self.dtau[sel]
        if "length_scale" in sl:
            B[:, lr + idx, sl["length_scale"].start + idx] = -self.dl[sel]
        if lay.local:
            local = lay.common_size + idx
            on = self.data.segment[sel] > 0
            B[:, lr + idx, local] = np.where(on[:, None], -1.0, 0.0)
        if jac is not None and ("pulleys" in sl or "anchors" in sl):
            self._geometry_columns(B, sl, jac, Rw)
        g_I, Jr = ctx["g_I"], right_jacobian(ctx["a"])
        k = sl["mount"].stop - sl["mount"].start if "mount" in sl else 0
        if g_I is not None:
            rp = R.roll_pitch
            if k:
                B[:, rp, sl["mount"]] = (tilt_jacobian(g_I) @ skew(g_I) @ Jr)[..., :k]
            if "lag" in sl:
                B[:, rp, sl["lag"].start] = -ctx["slope"][sel]
        if self.yaw_signal is not None:
            y = R.yaw
            if k:
                B[:, y, sl["mount"]] = (ctx["dyaw_right"] @ Jr)[:, :k]
            if "lag" in sl:
                B[:, y, sl["lag"].start] = -ctx["yslope"][sel, 0]
            if "yaw_offset" in sl:
                B[:, y, sl["yaw_offset"].start] = -1.0
        if "cog" in sl and R.statics:
            weight = self.robot.platform.mass * np.asarray(self.robot.platform.gravity, float)
            mom = slice(R.equilibrium.start + 3, R.equilibrium.stop)
            B[:, mom, sl["cog"]] = -skew(weight)[None] @ Rw
        if "tension_offsets" in sl and R.statics:  # dW/db_i = xi_i (tau - b in W)
            B[:, R.equilibrium, sl["tension_offsets"]] = np.swapaxes(ctx["statics"].xi, 1, 2)
        if "tension_scales" in sl and R.statics:  # dW/ds_i = tau_i xi_i (tau - s tau in W)
            tau = np.nan_to_num(self.data.tensions[sel])
            xi = ctx["statics"].xi * tau[..., None]
            B[:, R.equilibrium, sl["tension_scales"]] = np.swapaxes(xi, 1, 2)
        return B

    def _geometry_columns(
        self, B: np.ndarray, sl: dict[str, slice], jac: CableRows, Rw: np.ndarray
    ) -> None:
        """First-order pulley (world) and anchor (platform) position corrections."""
        R, n = self.rows, self.data.n_cables
        for name, sign in (("pulleys", -1.0), ("anchors", 1.0)):
            if name not in sl:
                continue
            start = sl[name].start
            for i in range(n):
                cols = slice(start + 3 * i, start + 3 * i + 3)
                t_l, t_s = jac.xi_lengths[:, i, :3], jac.xi_swivel[:, i, :3]  # d/d(anchor, W)
                if name == "anchors":
                    t_l, t_s = np.einsum("ki,kij->kj", t_l, Rw), np.einsum("ki,kij->kj", t_s, Rw)
                B[:, R.lengths.start + i, cols] = sign * t_l
                B[:, R.swivel.start + i, cols] = sign * t_s

    def retract(self, poses: np.ndarray, g: np.ndarray, rows: np.ndarray | None = None,
                first: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:  # fmt: skip
        """Poses moved back onto their constant-length manifolds ``l(zeta) = l0 + d + ...``:
        one Newton step on the controlled coordinates, free ones held (Eq. 2.92); samples
        with a missing length reading are left as they are. With stiff length rows (a tight
        length model) Gauss-Newton steps are tangent to a curved valley; the retraction lets
        them be long. ``first``: the length residuals and their Jacobian at ``poses`` if
        known (as :func:`newton_lengths`)."""
        sel = slice(None) if rows is None else rows
        target = self.length_terms(self.layout.unpack(g), sel)
        use = np.all(self.data.valid[sel, self.rows.lengths], axis=1)
        return newton_lengths(self.robot, poses, target, use, iterations=1, first=first)

    # -- statics -------------------------------------------------------------------------
    def _equilibrium(
        self, poses: np.ndarray, values: dict, sel: np.ndarray | slice
    ) -> tuple[np.ndarray, Any]:
        from cdpr_pin.statics import wrench

        terms = wrench.pose_terms(self.robot, poses)
        W = wrench.residual(terms, self._tensions(values, sel))
        if "cog" in values:
            weight = self.robot.platform.mass * np.asarray(self.robot.platform.gravity, float)
            W[:, 3:] += np.cross(terms.R @ values["cog"], weight)
        return W, terms

    def _tensions(self, values: dict, sel: np.ndarray | slice) -> np.ndarray:
        """The load-cell tensions of the samples ``sel``, their offsets ``b`` and scale errors
        ``s`` removed if estimated: ``tau - b - s tau``."""
        tau = np.nan_to_num(self.data.tensions[sel])
        out = tau - values["tension_offsets"] if "tension_offsets" in values else tau
        return out - values["tension_scales"] * tau if "tension_scales" in values else out

    def _equilibrium_jacobian(
        self, terms: Any, values: dict, sel: np.ndarray | slice
    ) -> np.ndarray:
        from cdpr_pin.statics import wrench

        return wrench.residual_jacobian(self.robot, terms, self._tensions(values, sel))


def newton_lengths(robot: Robot, poses: ArrayLike, target: np.ndarray,
                   use: ArrayLike | None = None, iterations: int = 1, max_step: float = 0.05,
                   first: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:  # fmt: skip
    """Batched Newton steps on the controlled coordinates towards the lengths ``target``
    (N, n) with the free coordinates held (Eq. 2.92), steps clipped to ``max_step``; each
    pose keeps its best iterate (smallest |l - target|). ``use`` (N,) bool: poses to move.
    ``first``: ``(l - target, dl/dzeta)`` (N, n), (N, n, 6) at ``poses``, known to the
    caller: one step from them, returned without evaluating it (the caller judges it)."""
    poses = np.array(poses, dtype=float)
    cols = list(robot.controlled)
    if len(cols) != target.shape[1]:
        return poses
    use = np.ones(len(poses), dtype=bool) if use is None else np.asarray(use, dtype=bool)
    use &= np.all(np.isfinite(target), axis=1)
    best = np.full(len(poses), np.inf)
    out = poses.copy()
    for _ in range(iterations + 1):
        if first is not None and _ == 0:
            err, J = first
        else:
            rows = cable_rows(robot, poses, lengths_only=True)
            err, J = rows.lengths - target, np.asarray(rows.J_lengths)
        size = np.max(np.abs(err), axis=1)
        better = use & (size < best)
        out[better], best[better] = poses[better], size[better]
        if _ == iterations:
            break
        Jc = J[:, :, cols]
        ok = use & np.isfinite(size) & np.all(np.isfinite(Jc), axis=(1, 2))
        if not ok.any():
            break
        try:
            step = -np.linalg.solve(Jc[ok], err[ok][..., None])[..., 0]
        except np.linalg.LinAlgError:
            break
        moved = poses[ok]
        moved[:, cols] += np.clip(step, -max_step, max_step)
        poses[ok] = moved
        if first is not None:
            return poses
    return out


def sample_costs(problem: Problem, poses: ArrayLike, g: np.ndarray,
                 rows: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Unweighted residuals (N, m) and per-sample costs ``0.5 |r w|^2`` (N,) (inf if NaN)."""
    r = problem.evaluate(poses, g, jacobians=False, rows=rows)
    z = r * problem.weights(rows)
    cost = 0.5 * np.einsum("km,km->k", z, z)
    return r, np.where(np.isfinite(cost), cost, np.inf)
