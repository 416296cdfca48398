"""Free-motion simulation: 10 s of locked-winch swing sampled at 1 kHz (target: <= 0.5 s).

``simulate`` (default: adaptive DOP853 with dense output at the 1 kHz samples, projected on
the constraints) next to, measured in the same run on the same equations of motion:

- the fixed-step RKMK4 integrator at 1 ms (``method="rkmk4"``, the previous default);
- SciPy ``solve_ivp`` (RK45, rtol 1e-10, atol 1e-12) on the state (p, quaternion, body twist)
  with our right-hand side and dense output at 1 kHz, no constraint stabilization: adaptive
  steps, and with ``max_step = 1 ms``;
- a "naive" right-hand side built from the general single-pose API (``robot.kinematics``
  and ``robot.second_derivatives``) in the RKMK4 integrator, timed over 1 s, scaled to 10 s.

Wall and CPU times are reported (the machine may be shared: see the load average).

Run: ``python benchmarks/bench_simulation.py`` (writes results/simulation.{json,md}).
"""

from __future__ import annotations

import os
import time

import numpy as np
from common import write_report
from scipy.integrate import solve_ivp

import cdpr_pin
from cdpr_pin import simulation, statics
from cdpr_pin.simulation.dynamics import LockedCableDynamics, quaternion_matrix
from cdpr_pin.simulation.integrator import _dexp_inv

DURATION, DT = 10.0, 1e-3
CENTRE = {
    "thesis": ([0.0, 0.0, -1.0, 0.0], None),
    "offset": ([0.0, -0.4, -1.0, 0.05], [0.0, -0.4, -1.0, -0.104, -0.030, 0.05]),
}


def start(robot):
    controlled, guess = CENTRE[robot.name]
    eq = statics.inverse_geometrico_static(robot, controlled, guess=guess)
    return simulation.initial_state(robot, eq.zeta, free_velocity=[0.02, -0.016])


def run_ours(robot, s0, repeat=3, method="dop853"):
    """Median wall and min CPU time [s] of ``repeat`` runs (CPU time is less sensitive to
    other processes on a shared machine)."""
    walls, cpus, traj = [], [], None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        traj = simulation.simulate(
            robot, s0.q, s0.v_body, s0.locked_lengths, DURATION, DT, method=method
        )
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return float(np.median(walls)), float(min(cpus)), traj


def accuracy(traj, M):
    kinetic = 0.5 * np.einsum("Ni,ij,Nj->N", traj.v_body, M, traj.v_body)
    return (
        float(np.ptp(traj.energy) / kinetic.max()),
        float(np.abs(traj.lengths - traj.locked_lengths).max()),
    )


def _quat_rhs(dyn):
    def rhs(_, y):
        q = y[:7].copy()
        q[3:] /= np.linalg.norm(q[3:])
        v = y[7:]
        a = dyn.accelerations(q, v)[0]
        x, yq, z, w = q[3:]
        wx, wy, wz = v[3:]
        dquat = 0.5 * np.array(
            [w * wx + yq * wz - z * wy, w * wy + z * wx - x * wz,
             w * wz + x * wy - yq * wx, -x * wx - yq * wy - z * wz]
        )  # fmt: skip
        R = quaternion_matrix(q)
        return np.concatenate([R @ v[:3], dquat, a])

    return rhs


def run_scipy(robot, s0, max_step=np.inf):
    dyn = LockedCableDynamics(robot, s0.locked_lengths)
    t_eval = np.arange(0.0, DURATION + 0.5 * DT, DT)
    y0 = np.concatenate([s0.q, s0.v_body])
    t0 = time.perf_counter()
    sol = solve_ivp(
        _quat_rhs(dyn), (0, DURATION), y0, t_eval=t_eval, rtol=1e-10, atol=1e-12, max_step=max_step
    )
    wall = time.perf_counter() - t0
    Q = sol.y[:7].T.copy()
    Q[:, 3:] /= np.linalg.norm(Q[:, 3:], axis=1)[:, None]
    lengths = np.array([dyn.cables(q).lengths for q in Q[::10]])
    energy = dyn.energy(Q, sol.y[7:].T)
    return wall, sol.nfev, lengths, energy


class NaiveDynamics(LockedCableDynamics):
    """Same KKT solve; J and drift from the general single-pose API (Pinocchio frames)."""

    def accelerations(self, q, v_b, baumgarte=None):
        robot = self.robot
        zeta = robot.pose_from_configuration(q)
        R = robot.orientation.matrix(zeta[3:])
        jac = robot.jacobians(zeta)
        T = np.zeros((6, 6))
        T[:3, :3] = T[3:, 3:] = R
        J = jac.xi_lengths @ T
        v = T @ v_b
        zeta_dot = np.linalg.solve(jac.D, v)
        # drift = l_ddot at zero body acceleration: v_dot = [R (omega_b x v_lin_b); 0]
        v_dot = np.concatenate([R @ np.cross(v_b[3:], v_b[:3]), np.zeros(3)])
        zeta_ddot = np.linalg.solve(jac.D, v_dot - np.concatenate([np.zeros(3),
                    robot.orientation.H_dot(zeta[3:], zeta_dot[3:]) @ zeta_dot[3:]]))  # fmt: skip
        drift = robot.second_derivatives(zeta, zeta_dot, zeta_ddot).lengths
        f = -self.platform.nonlinear_effects(q, v_b)
        MiJt = self.M_inv @ J.T
        a_free = self.M_inv @ f
        tau = np.linalg.solve(J @ MiJt, J @ a_free + drift)
        return a_free - MiJt @ tau, tau, None


def run_naive(robot, s0, duration=1.0):
    import pinocchio as pin

    dyn = NaiveDynamics(robot, s0.locked_lengths)
    model = robot.platform.model
    q, v = s0.q.copy(), s0.v_body.copy()
    t0 = time.perf_counter()
    for _ in range(round(duration / DT)):
        a1 = dyn.accelerations(q, v)[0]
        v2, xi2 = v + 0.5 * DT * a1, 0.5 * DT * v
        a2 = dyn.accelerations(pin.integrate(model, q, xi2), v2)[0]
        d2 = _dexp_inv(xi2, v2)
        v3, xi3 = v + 0.5 * DT * a2, 0.5 * DT * d2
        a3 = dyn.accelerations(pin.integrate(model, q, xi3), v3)[0]
        d3 = _dexp_inv(xi3, v3)
        v4, xi4 = v + DT * a3, DT * d3
        a4 = dyn.accelerations(pin.integrate(model, q, xi4), v4)[0]
        d4 = _dexp_inv(xi4, v4)
        q = pin.integrate(model, q, DT / 6 * (v + 2 * d2 + 2 * d3 + d4))
        v = v + DT / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    return (time.perf_counter() - t0) * DURATION / duration, q


def bench(name):
    robot = cdpr_pin.embedded_robot(name)
    s0 = start(robot)
    M = LockedCableDynamics(robot, s0.locked_lengths).M
    wall, cpu, traj = run_ours(robot, s0)
    rk_wall, rk_cpu, rk_traj = run_ours(robot, s0, method="rkmk4")
    drift, length_error = accuracy(traj, M)
    rk_drift, rk_length_error = accuracy(rk_traj, M)
    kinetic = 0.5 * np.einsum("Ni,ij,Nj->N", traj.v_body, M, traj.v_body)
    sp_wall, nfev, sp_lengths, sp_energy = run_scipy(robot, s0)
    sp1_wall, sp1_nfev, sp1_lengths, _ = run_scipy(robot, s0, max_step=DT)
    naive_wall, q_naive = run_naive(robot, s0)
    # the naive RHS must integrate the same motion (checked after 1 s)
    same = np.abs(q_naive - traj.q[round(1.0 / DT)]).max()
    return {
        "robot": name,
        "steps": len(traj.t) - 1,
        "wall_s": wall,
        "cpu_s": cpu,
        "us_per_sample": cpu / (len(traj.t) - 1) * 1e6,
        "energy_drift_rel_kinetic": drift,
        "length_error_m": length_error,
        "projections": traj.projections,
        "rkmk4_wall_s": rk_wall,
        "rkmk4_cpu_s": rk_cpu,
        "rkmk4_energy_drift_rel_kinetic": rk_drift,
        "rkmk4_length_error_m": rk_length_error,
        "speedup_vs_rkmk4": rk_cpu / cpu,
        "dop853_vs_rkmk4_max_zeta_difference": float(np.abs(traj.zeta - rk_traj.zeta).max()),
        "scipy_wall_s": sp_wall,
        "scipy_nfev": int(nfev),
        "scipy_energy_drift_rel_kinetic": float(np.ptp(sp_energy) / kinetic.max()),
        "scipy_length_error_m": float(np.abs(sp_lengths - s0.locked_lengths).max()),
        "ratio_vs_scipy": sp_wall / wall,
        "scipy_1khz_wall_s": sp1_wall,
        "scipy_1khz_nfev": int(sp1_nfev),
        "scipy_1khz_length_error_m": float(np.abs(sp1_lengths - s0.locked_lengths).max()),
        "ratio_vs_scipy_1khz": sp1_wall / wall,
        "naive_wall_s_est": naive_wall,
        "ratio_vs_naive": naive_wall / wall,
        "naive_vs_ours_state_diff_1s": float(same),
    }


def main():
    results = [bench(name) for name in cdpr_pin.embedded_names() if name in CENTRE]
    rows = [
        (
            r["robot"],
            f"{r['wall_s']:.2f} / {r['cpu_s']:.2f}",
            f"{r['rkmk4_wall_s']:.2f} / {r['rkmk4_cpu_s']:.2f} ({r['speedup_vs_rkmk4']:.1f}x)",
            f"{r['energy_drift_rel_kinetic']:.1e} / {r['rkmk4_energy_drift_rel_kinetic']:.1e}",
            f"{r['length_error_m']:.1e} / {r['rkmk4_length_error_m']:.1e}",
            f"{r['scipy_wall_s']:.2f} ({r['ratio_vs_scipy']:.1f}x)",
            f"{r['scipy_length_error_m']:.1e}",
            f"{r['scipy_1khz_wall_s']:.2f} ({r['ratio_vs_scipy_1khz']:.1f}x)",
            f"{r['naive_wall_s_est']:.2f} ({r['ratio_vs_naive']:.1f}x)",
        )
        for r in results
    ]
    header = (
        "robot",
        "10 s at 1 kHz (DOP853), wall / CPU [s]",
        "RKMK4 1 ms, wall / CPU [s] (CPU ratio)",
        "energy drift / max kinetic: DOP853 / RKMK4",
        "max |l - L| [m]: DOP853 / RKMK4",
        "SciPy RK45 [s] (ratio)",
        "SciPy max |l - L| [m]",
        "SciPy RK45 max_step 1 ms [s] (ratio)",
        "naive RHS [s] (ratio)",
    )
    write_report(
        "simulation",
        {
            "results": results,
            "targets": {"cpu_s": 0.5},
            "duration_s": DURATION,
            "dt_s": DT,
            "load_average": os.getloadavg(),
        },
        rows,
        header,
    )


if __name__ == "__main__":
    main()
