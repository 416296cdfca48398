"""Residuals of the dynamic self-calibration and their Jacobian from the tangent equations.

For every swing the free motion (:mod:`.dynamics`) is integrated from its chart state
(:mod:`.chart`) and the predicted signals (:mod:`.sensors`) are compared with the measured
ones at the sample times. Residual rows of swing k, sample j: ``[wrap(sigma_pred - sigma0 -
sigma_meas) / sd_s, (tilt_pred - tilt_meas) / sd_i]``; prior rows ``(delta_k - dl_k) /
sd_dl`` and, if asked for, ``(theta - theta_nominal) / sd_theta`` on the mass properties
and the damping.

Jacobian: one complex-step direction (:mod:`cdpr_pin.kinematics.complex_step`) per column
``u`` (f), ``u_dot`` (f), locked lengths L (n), COG (3), inertia parameters (6), damping (1),
all K x C motions integrated in one batch (:mod:`.integrate`): the tangent equations, no
finite differences. ``l0`` and ``delta_k`` act through ``L_k = l0 + delta_k`` and share the L
columns; ``sigma0`` enters the incremental swivel rows with the coefficient -1 / sd_s.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.dynamic import chart as chart_mod
from cdpr_pin.calibration.dynamic import integrate, sensors
from cdpr_pin.calibration.dynamic.body import (
    MassProperties,
    inertia_from_parameters,
    inertia_prior_sds,
)
from cdpr_pin.calibration.dynamic.dynamics import FreeMotion, MotionParameters, cable_model
from cdpr_pin.calibration.dynamic.problem import DynamicOptions, Layout, SwingData
from cdpr_pin.kinematics import complex_step as cs
from cdpr_pin.kinematics.spatial import wrap_angle

if TYPE_CHECKING:
    from cdpr_pin.calibration.problem import NoiseModel
    from cdpr_pin.model.robot import Robot


@dataclass(frozen=True)
class Estimate:
    """A point of the estimator (real arrays, SI units); ``inertia`` the log-Cholesky
    parameters (:mod:`.body`)."""

    chart: chart_mod.Chart
    u_dot: np.ndarray  # (K, f) velocity coordinates in the chart (u = 0 at its reference)
    w: np.ndarray  # (K, n) warm start of the chart Newton
    deltas: np.ndarray  # (K, n) length changes, row 0 = 0
    l0: np.ndarray  # (n,)
    sigma0: np.ndarray | None  # (n,)
    p_PG: np.ndarray  # (3,)
    inertia: np.ndarray  # (6,)
    damping: float

    @property
    def lengths(self) -> np.ndarray:
        """Locked lengths (K, n) of the swings [m]."""
        return self.l0[None] + self.deltas

    @property
    def I_G(self) -> np.ndarray:
        return inertia_from_parameters(self.inertia)


@dataclass(frozen=True)
class Linearization:
    """Per-swing weighted residuals and Jacobians (zero rows where a sample is missing)."""

    r: np.ndarray  # (K, m)
    Jb: np.ndarray  # (K, m, nb) block columns (delta columns zero for swing 0)
    Jg: np.ndarray  # (K, m, ng) global columns
    r_prior_g: np.ndarray  # (p,) prior rows on the globals
    J_prior_g: np.ndarray  # (p, ng)
    r_prior_b: np.ndarray  # (K, n) or (K, 0): length-change prior rows (Jacobian 1 / sd)
    x0: np.ndarray  # (K, 13) initial states

    @property
    def cost(self) -> float:
        """``chi-square / 2`` of all rows."""
        prior = (self.r_prior_g**2).sum() + (self.r_prior_b[1:] ** 2).sum()
        return 0.5 * float((self.r**2).sum() + prior)


class DynamicModel:
    """The measurement model of a log (module docstring); ``nominal`` mass properties are the
    chart metric and the prior's centre, ``noise`` a
    :class:`~cdpr_pin.calibration.NoiseModel` (residual weights)."""

    def __init__(
        self,
        robot: Robot,
        data: SwingData,
        options: DynamicOptions,
        layout: Layout,
        noise: NoiseModel,
    ) -> None:
        self.robot, self.data, self.options, self.layout = robot, data, options, layout
        self.noise = noise
        self.cables = cable_model(robot)
        self.nominal = MassProperties.of_robot(robot)
        self.W = self.nominal.mass_matrix
        pos = options.inclinometer_position
        self.p_PS = self.nominal.p_PG if pos is None else np.asarray(pos, dtype=float)
        self.gravity = robot.platform.gravity

    @property
    def channels(self) -> tuple[str, ...]:
        """Names of the residual channels of a sample."""
        out = []
        if self.options.swivel != "none":
            out += [f"sigma_{i + 1}" for i in range(self.layout.n_cables)]
        if self.options.inclinometer != "none":
            out += ["roll", "pitch"]
        return tuple(out)

    def n_use(self, window: float | None) -> int:
        """Samples per swing fitted in a time window [s] (None: all)."""
        s_max = self.data.s_max
        return s_max if window is None else min(s_max, round(window / self.data.dt) + 1)

    # -- simulation -----------------------------------------------------------------------
    def simulate(
        self,
        est: Estimate,
        rows: np.ndarray,
        u: np.ndarray,
        u_dot: np.ndarray,
        L: np.ndarray,
        p_PG: np.ndarray,
        inertia: np.ndarray,
        damping: float | np.ndarray,
        n_use: int,
    ) -> tuple:
        """Initial states (B, 13), chart ``w`` (B, n), predicted signals {channel group: (B,
        S, c)} and sampled states of B motions (any dtype: tangents pass)."""
        opt = self.options
        x0, w = chart_mod.initial_states(self.cables, est.chart, rows, u, u_dot, L, est.w[rows])
        mass = self.nominal.mass
        params = MotionParameters(
            L, p_PG, inertia_from_parameters(inertia), damping, mass, self.gravity
        )
        rhs = FreeMotion(self.cables, params, opt.baumgarte)
        s = integrate.sample(rhs, x0, n_use, self.data.dt, opt.substeps)
        out = {}
        if opt.swivel != "none":
            out["swivel"] = sensors.swivel_angles(self.robot, s.x)
        if opt.inclinometer != "none":
            out["tilt"] = sensors.tilt(s.x, s.v_dot, opt.inclinometer, self.p_PS, self.gravity)
        return x0, w, out, s

    def simulate_at(self, est: Estimate, u: np.ndarray | None, n_use: int) -> tuple:
        """:meth:`simulate` of the K swings at ``est`` moved by chart steps ``u`` (K, f)."""
        K = self.data.n_swings
        return self.simulate(
            est,
            np.arange(K),
            u,
            est.u_dot,
            est.lengths,
            np.tile(est.p_PG, (K, 1)),
            np.tile(est.inertia, (K, 1)),
            np.full(K, est.damping),
            n_use,
        )

    # -- residuals ------------------------------------------------------------------------
    def weighted(self, est: Estimate, out: dict, n_use: int) -> np.ndarray:
        """Weighted residual channels (K, S, c) of real predictions ``out``."""
        d, parts = self.data, []
        if "swivel" in out:
            ds = out["swivel"] - d.swivel[:, :n_use]
            if est.sigma0 is not None:
                ds = ds - est.sigma0
            parts.append(wrap_angle(ds) / self.noise.swivel_sd)
        if "tilt" in out:
            parts.append((out["tilt"] - d.roll_pitch[:, :n_use]) / self.noise.inclinometer_sd)
        return np.concatenate(parts, axis=-1) * d.mask(n_use)[:, :, None]

    def prior_sds(self) -> dict:
        """{global: sd (size,)} of the Gaussian priors on the globals. The inertia prior of
        relative sd s on the second moments of the mass is ``s / 2`` on every ``log L_kk``
        and ``s / 2 sqrt(L_ii L_jj)`` on ``L_ij`` (nominal L, :mod:`.body`)."""
        opt, est = self.options, self.layout.estimate
        out = {}
        if "cog" in est and opt.cog_prior_sd is not None:
            out["cog"] = np.full(3, opt.cog_prior_sd)
        if "inertia" in est and opt.inertia_prior_sd is not None:
            out["inertia"] = inertia_prior_sds(
                self.nominal.inertia_parameters, opt.inertia_prior_sd
            )
        if "damping" in est and opt.damping_prior is not None:
            out["damping"] = np.array([float(opt.damping_prior[1])])
        return out

    def _prior_rows(self, est: Estimate) -> tuple[np.ndarray, np.ndarray]:
        sl, ng = self.layout.global_slices(), self.layout.n_globals
        damping = self.options.damping_prior
        centre = {
            "cog": self.nominal.p_PG,
            "inertia": self.nominal.inertia_parameters,
            "damping": np.array([float(damping[0]) if damping else 0.0]),
        }
        value = {"cog": est.p_PG, "inertia": est.inertia, "damping": np.array([est.damping])}
        r, J = [np.zeros(0)], [np.zeros((0, ng))]
        for name, sd in self.prior_sds().items():
            r.append((value[name] - centre[name]) / sd)
            rows = np.zeros((len(sd), ng))
            rows[:, sl[name]] = np.diag(1.0 / sd)
            J.append(rows)
        return np.concatenate(r), np.vstack(J)

    def _delta_prior(self, est: Estimate) -> np.ndarray:
        if not self.layout.has_deltas:
            return np.zeros((self.data.n_swings, 0))
        return (est.deltas - self.data.dl) / self.noise.length_change_sd

    def cost(
        self, est: Estimate, window: float | None = None, u: np.ndarray | None = None
    ) -> tuple[float, np.ndarray, np.ndarray]:
        """Cost (chi-square / 2) at ``est`` moved by chart steps ``u`` (K, f), and the initial
        states and chart ``w`` reached (real arithmetic only)."""
        n_use = self.n_use(window)
        u = np.zeros((self.data.n_swings, self.layout.n_free)) if u is None else u
        x0, w, out, _ = self.simulate_at(est, u, n_use)
        r = self.weighted(est, out, n_use)
        rg = self._prior_rows(est)[0]
        rb = self._delta_prior(est)
        return 0.5 * float((r**2).sum() + (rb[1:] ** 2).sum() + (rg**2).sum()), x0, w

    # -- tangents -------------------------------------------------------------------------
    def directions(self) -> list[tuple[str, int]]:
        """Names and sizes of the complex-step directions (the Jacobian's columns)."""
        lay = self.layout
        dirs = [("u", lay.n_free), ("u_dot", lay.n_free), ("L", lay.n_cables)]
        sizes = {"cog": 3, "inertia": 6, "damping": 1}
        return dirs + [(name, sizes[name]) for name in lay.estimate]

    def linearize(self, est: Estimate, window: float | None = None) -> Linearization:
        """Residuals and Jacobians at ``est`` (the tangent equations in one complex batch)."""
        K, lay, h = self.data.n_swings, self.layout, cs.STEP
        dirs = self.directions()
        C = sum(size for _, size in dirs)
        E, col = {}, 0
        for name, size in dirs:
            E[name] = np.eye(C)[:, col : col + size]
            col += size
        zeros = {"cog": (3,), "inertia": (6,), "damping": ()}

        def seeded(name: str, value: np.ndarray) -> np.ndarray:
            value = np.broadcast_to(value, (K, C, *zeros.get(name, value.shape[-1:])))
            if name not in E:
                return value.astype(complex)
            tangent = E[name] if name != "damping" else E[name][:, 0]
            return value + 1j * h * tangent

        n_use = self.n_use(window)
        x0, _, out, _ = self.simulate(
            est,
            np.repeat(np.arange(K), C),
            seeded("u", np.zeros((K, 1, lay.n_free))).reshape(K * C, -1),
            seeded("u_dot", est.u_dot[:, None]).reshape(K * C, -1),
            seeded("L", est.lengths[:, None]).reshape(K * C, -1),
            seeded("cog", est.p_PG).reshape(K * C, 3),
            seeded("inertia", est.inertia).reshape(K * C, 6),
            seeded("damping", np.asarray(est.damping)).reshape(K * C),
            n_use,
        )
        out = {k: v.reshape(K, C, *v.shape[1:]) for k, v in out.items()}
        r = self.weighted(est, {k: np.real(v[:, 0]) for k, v in out.items()}, n_use)
        tang = self._tangent_channels(out, n_use)  # (K, m, C)
        return self._assemble(est, r.reshape(K, -1), tang, dirs, np.real(x0[::C]))

    def _tangent_channels(self, out: dict[str, np.ndarray], n_use: int) -> np.ndarray:
        parts = []
        if "swivel" in out:
            parts.append(cs.tangent(out["swivel"]) / self.noise.swivel_sd)
        if "tilt" in out:
            parts.append(cs.tangent(out["tilt"]) / self.noise.inclinometer_sd)
        t = np.concatenate(parts, axis=-1) * self.data.mask(n_use)[:, None, :, None]
        K, C = t.shape[:2]
        return np.moveaxis(t.reshape(K, C, -1), 1, 2)

    def _assemble(self, est: Estimate, r: np.ndarray, tang: np.ndarray,
                  dirs: list[tuple[str, int]], x0: np.ndarray) -> Linearization:  # fmt: skip
        lay = self.layout
        K, m, _ = tang.shape
        f, n = lay.n_free, lay.n_cables
        cols, c = {}, 0
        for name, size in dirs:
            cols[name], c = slice(c, c + size), c + size
        Jb = np.zeros((K, m, lay.block_size))
        Jb[:, :, :f] = tang[:, :, cols["u"]]
        Jb[:, :, f : 2 * f] = tang[:, :, cols["u_dot"]]
        if lay.block_size > 2 * f:
            Jb[1:, :, 2 * f :] = tang[1:, :, cols["L"]]
        sl = lay.global_slices()
        Jg = np.zeros((K, m, lay.n_globals))
        Jg[:, :, sl["l0"]] = tang[:, :, cols["L"]]
        if lay.has_sigma0:
            S, c = m // len(self.channels), len(self.channels)
            block = np.zeros((S, c, n))
            block[:, :n, :] = -np.eye(n) / self.noise.swivel_sd
            mask = self.data.mask(S)
            Jg[:, :, sl["sigma0"]] = (block[None] * mask[:, :, None, None]).reshape(K, m, n)
        for name in lay.estimate:
            Jg[:, :, sl[name]] = tang[:, :, cols[name]]
        r_g, J_g = self._prior_rows(est)
        return Linearization(r, Jb, Jg, r_g, J_g, self._delta_prior(est), x0)

    # -- updates --------------------------------------------------------------------------
    def apply(self, est: Estimate, db: np.ndarray, dg: np.ndarray) -> tuple[Estimate, np.ndarray]:
        """The point moved by block steps ``db`` (K, nb) and global steps ``dg`` (ng,), not
        yet re-centred, and the chart steps ``u`` (K, f)."""
        lay, f = self.layout, self.layout.n_free
        sl = lay.global_slices()
        deltas = est.deltas.copy()
        if lay.block_size > 2 * f:
            deltas[1:] += db[1:, 2 * f :]

        def moved(name: str, value: np.ndarray) -> np.ndarray:
            return value + dg[sl[name]] if name in sl else value

        new = replace(
            est,
            u_dot=est.u_dot + db[:, f : 2 * f],
            deltas=deltas,
            l0=moved("l0", est.l0),
            sigma0=None if est.sigma0 is None else moved("sigma0", est.sigma0),
            p_PG=moved("cog", est.p_PG),
            inertia=moved("inertia", est.inertia),
            damping=float(moved("damping", np.array([est.damping]))[0]),
        )
        return new, db[:, :f]

    def recentre(self, est: Estimate, x0: np.ndarray) -> Estimate:
        """The estimate with its chart moved to the initial states ``x0`` (K, 13)."""
        chart, u_dot = chart_mod.recentre(self.cables, est.chart, x0)
        return replace(est, chart=chart, u_dot=u_dot, w=np.zeros_like(est.w))

    def prediction(self, est: Estimate) -> tuple[dict, np.ndarray, np.ndarray]:
        """Real predicted signals {group: (K, S, c)}, states (K, S, 13) and body accelerations
        (K, S, 6) of the whole swings at ``est``."""
        u = np.zeros((self.data.n_swings, self.layout.n_free))
        _, _, out, s = self.simulate_at(est, u, self.data.s_max)
        return out, s.x, s.v_dot
