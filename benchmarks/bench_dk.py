"""Direct kinematics (issue 4): speed against SciPy, batch throughput, conditioning, noise.

1. Warm-started single solves along a 100 Hz trajectory (each sample starts from the previous
   sample's pose), ``cdpr_pin.direct_kinematics`` against ``scipy.optimize.least_squares``
   (MINPACK Levenberg-Marquardt, finite-difference Jacobian) on the same residual function
   and the same problems, in the same run; median time per solve and the ratio.
2. Throughput: the warm-started series over the trajectory and the vectorized batch over
   independent samples (guesses 5 mm / 0.5 deg away).
3. Conditioning of lengths + roll/pitch (smallest singular value of dl/d(x, y, z, yaw) and its
   condition number) and with swivel angles added, over equilibrium poses.
4. Monte-Carlo of bounded noise: largest ratio of the DK error to the first-order bound
   (Eqs. 4.46-4.47, 4.61-4.62, ``cdpr_pin.sensitivity.max_errors``).

Run: ``python benchmarks/bench_dk.py`` (writes results/dk.{json,md}; progress on stderr).
"""

from __future__ import annotations

import json
import sys
import time
import warnings
from functools import partial

import numpy as np
from common import RESULTS, machine, trajectory
from scipy.optimize import least_squares

import cdpr_pin
from cdpr_pin import sensitivity, statics
from cdpr_pin.dk.batch import direct_kinematics_batch, direct_kinematics_series
from cdpr_pin.dk.problem import DEFAULT_STD, DKProblem
from cdpr_pin.dk.solver import DKSolver, direct_kinematics
from cdpr_pin.kinematics.fast import LeanKinematics

N_TRAJ, N_BATCH, N_EQ = 300, 4000, 60
SETS = {"lengths+rp": ("lengths",), "swivel+rp": ("swivel",), "all": ("lengths", "swivel")}
CASES = [
    ("thesis", "lengths+rp"),
    ("thesis", "swivel+rp"),
    ("thesis", "all"),
    ("offset", "lengths+rp"),
    ("offset", "all"),
]


def log(msg):
    sys.stderr.write(msg + "\n")
    sys.stderr.flush()


def meas(robot, zetas, sensors):
    ik = robot.inverse_kinematics_batch(zetas)
    out = {"roll_pitch": zetas[:, 3:5]}
    if "lengths" in sensors:
        out["lengths"] = ik.lengths
    if "swivel" in sensors:
        out["swivel"] = ik.swivel
    return out


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def _scipy(problem, x0, method):
    return least_squares(
        problem.weighted_residual,
        x0,
        jac="2-point",
        method=method,
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
    )


def bench_single(robot, sensors):
    zetas = trajectory(robot)
    m = meas(robot, zetas, sensors)
    kin = LeanKinematics(robot)
    solver = DKSolver(robot, sensors=(*sensors, "roll_pitch"))
    t = {"one_shot": [], "solver": [], "lm": [], "trf": [], "one_shot_after_solver": []}
    err = {k: [] for k in t}
    iters = []
    for k in range(1, len(zetas)):
        sample = {name: arr[k] for name, arr in m.items()}
        guess, true = zetas[k - 1], zetas[k]
        dt, res = timed(partial(direct_kinematics, robot, guess, **sample, kinematics=kin))
        t["one_shot"].append(dt)
        iters.append(res.iterations)
        err["one_shot"].append(np.abs(res.zeta - true).max() if res.converged else np.inf)
        dt, res = timed(partial(solver.solve, guess, **sample))
        t["solver"].append(dt)
        err["solver"].append(np.abs(res.zeta - true).max() if res.converged else np.inf)
        # the same one-shot call again, not first after SciPy (caches warm, as for the solver)
        dt, res = timed(partial(direct_kinematics, robot, guess, **sample, kinematics=kin))
        t["one_shot_after_solver"].append(dt)
        err["one_shot_after_solver"].append(
            np.abs(res.zeta - true).max() if res.converged else np.inf
        )
        problem = DKProblem(robot, **sample, kinematics=kin)
        x0 = problem.unknowns_of(guess)
        for method in ("lm", "trf"):
            dt, sol = timed(partial(_scipy, problem, x0, method))
            t[method].append(dt)
            ok = sol.success
            err[method].append(np.abs(problem.pose(sol.x) - true).max() if ok else np.inf)
    med = {k: float(np.median(v)) for k, v in t.items()}
    return {
        "samples": len(iters),
        "median_us": {k: 1e6 * v for k, v in med.items()},
        "p90_us": {k: 1e6 * float(np.percentile(v, 90)) for k, v in t.items()},
        "speedup_one_shot_vs_lm": med["lm"] / med["one_shot"],
        "speedup_one_shot_vs_trf": med["trf"] / med["one_shot"],
        "speedup_solver_vs_lm": med["lm"] / med["solver"],
        "speedup_solver_vs_trf": med["trf"] / med["solver"],
        "iterations_median": float(np.median(iters)),
        "iterations_max": int(np.max(iters)),
        "max_error": {k: float(np.max(v)) for k, v in err.items()},
    }


def bench_throughput(robot, sensors):
    zetas = trajectory(robot)
    m = meas(robot, zetas, sensors)
    dt_series, res = timed(lambda: direct_kinematics_series(robot, zetas[0], **m))
    rng = np.random.default_rng(1)
    poses = np.tile(robot.home_pose, (N_BATCH, 1))
    poses[:, :3] += rng.uniform(-0.2, 0.2, (N_BATCH, 3))
    poses[:, 3:] += rng.uniform(-0.1, 0.1, (N_BATCH, 3))
    guesses = (
        poses
        + np.c_[rng.uniform(-3e-3, 3e-3, (N_BATCH, 3)), rng.uniform(-5e-3, 5e-3, (N_BATCH, 3))]
    )
    mb = meas(robot, poses, sensors)
    dt_batch, bres = timed(lambda: direct_kinematics_batch(robot, guesses, **mb))
    return {
        "series_samples_per_s": len(zetas) / dt_series,
        "series_failed": res.n_failed,  # not ok: not converged or flagged by the checks
        "batch_samples": N_BATCH,
        "batch_samples_per_s": N_BATCH / dt_batch,
        "batch_us_per_sample": 1e6 * dt_batch / N_BATCH,
        "batch_converged_fraction": float(bres.converged.mean()),
        "batch_max_error_converged": float(np.abs(bres.zeta - poses)[bres.converged].max()),
    }


def equilibria(robot, count=N_EQ, seed=7, spread=None):
    spread = spread if spread is not None else {"thesis": 0.3, "offset": 0.05}[robot.name]
    return statics.random_equilibria(robot, count, np.random.default_rng(seed), spread)


def conditioning(robot, poses):
    _, jac = robot.kinematics_batch(poses)
    c = [0, 1, 2, 5]
    J_l = jac.lengths[:, :, c]
    sv_l = np.linalg.svd(J_l, compute_uv=False)
    w = np.r_[np.full(4, 1 / DEFAULT_STD["lengths"]), np.full(4, 1 / DEFAULT_STD["swivel"])]
    J_ls = np.concatenate([jac.lengths[:, :, c], jac.swivel[:, :, c]], axis=1) * w[:, None]
    sv_ls = np.linalg.svd(J_ls, compute_uv=False)
    sv_lw = sv_l * w[0]
    yaw_sd = lambda J: np.sqrt(np.linalg.inv(np.swapaxes(J, 1, 2) @ J)[:, 3, 3])  # noqa: E731
    return {
        "poses": len(poses),
        "lengths_rp_min_singular_value_m_per_unit": [
            float(sv_l[:, -1].min()),
            float(sv_l[:, -1].max()),
        ],
        "lengths_rp_condition": [
            float((sv_l[:, 0] / sv_l[:, -1]).min()),
            float((sv_l[:, 0] / sv_l[:, -1]).max()),
        ],
        "lengths_rp_weighted_condition": [
            float((sv_lw[:, 0] / sv_lw[:, -1]).min()),
            float((sv_lw[:, 0] / sv_lw[:, -1]).max()),
        ],
        "all_weighted_condition": [
            float((sv_ls[:, 0] / sv_ls[:, -1]).min()),
            float((sv_ls[:, 0] / sv_ls[:, -1]).max()),
        ],
        "lengths_rp_yaw_sd_deg": [
            float(np.degrees(yaw_sd(J_l * w[0])).min()),
            float(np.degrees(yaw_sd(J_l * w[0])).max()),
        ],
        "all_yaw_sd_deg": [
            float(np.degrees(yaw_sd(J_ls)).min()),
            float(np.degrees(yaw_sd(J_ls)).max()),
        ],
    }


def noise_ratios(robot, measured, d_theta, d_tilt, poses, draws=24, seed=0):
    rng = np.random.default_rng(seed)
    worst, failed, total = [0.0, 0.0], 0, 0
    for zeta in poses:
        pb, yb = sensitivity.max_errors(
            robot, zeta, measured=measured, measurement_bound=d_theta, tilt_bound=d_tilt
        )
        ik = robot.inverse_kinematics(zeta)
        exact = ik.lengths if measured == "lengths" else ik.swivel
        for k in range(draws):
            if k % 2:
                dm, dt = d_theta * rng.choice([-1, 1], 4), d_tilt * rng.choice([-1, 1], 2)
            else:
                dm, dt = rng.uniform(-d_theta, d_theta, 4), rng.uniform(-d_tilt, d_tilt, 2)
            res = direct_kinematics(
                robot, zeta, **{measured: exact + dm}, roll_pitch=zeta[3:5] + dt
            )
            total += 1
            if not res.converged:
                failed += 1
                continue
            worst[0] = max(worst[0], np.linalg.norm(res.zeta[:3] - zeta[:3]) / pb)
            worst[1] = max(worst[1], abs(res.zeta[5] - zeta[5]) / yb)
    return {
        "measured": measured,
        "bound": d_theta,
        "tilt_bound": d_tilt,
        "max_ratio_position": worst[0],
        "max_ratio_yaw": worst[1],
        "not_converged_fraction": failed / total,
        "solves": total,
    }


NOISE = [
    ("thesis", "lengths", 1e-3, np.radians(0.2)),
    ("thesis", "lengths", 0.02, np.radians(0.2)),
    ("offset", "lengths", 5e-5, np.radians(0.01)),
    ("offset", "lengths", 1e-3, np.radians(0.2)),
    ("thesis", "swivel", np.radians(0.002), np.radians(0.01)),
    ("thesis", "swivel", np.radians(0.5), np.radians(0.2)),
]


def main():
    warnings.simplefilter("error")
    robots = {n: cdpr_pin.embedded_robot(n) for n in ("thesis", "offset")}
    single, through = {}, {}
    for k, (name, sset) in enumerate(CASES):
        log(f"[{k + 1}/{len(CASES)}] single solves + throughput: {name} {sset}")
        single[f"{name} {sset}"] = bench_single(robots[name], SETS[sset])
        through[f"{name} {sset}"] = bench_throughput(robots[name], SETS[sset])
    cond, noise = {}, []
    for name, robot in robots.items():
        log(f"conditioning + noise: {name}")
        poses = equilibria(robot)
        cond[name] = conditioning(robot, poses)
        for rname, measured, d_theta, d_tilt in NOISE:
            if rname == name:
                noise.append(
                    {"robot": name, **noise_ratios(robot, measured, d_theta, d_tilt, poses[:15])}
                )
    payload = {
        "benchmark": "dk",
        "machine": machine(),
        "single": single,
        "throughput": through,
        "conditioning": cond,
        "noise": noise,
    }
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "dk.json").write_text(json.dumps(payload, indent=2) + "\n")
    text = report(payload)
    (RESULTS / "dk.md").write_text(text)
    print(text)


def report(p) -> str:
    L = [
        "# Benchmark: dk (direct kinematics)",
        "",
        f"Machine: {p['machine']}",
        "",
        "## Warm-started single solve (100 Hz trajectory, guess = previous sample)",
        "",
        "Median [us] per solve; SciPy = `least_squares(jac='2-point')` on the same residual "
        "function (xtol = ftol = gtol = 1e-12), `lm` = MINPACK, `trf` = SciPy's default.",
        "",
        "| case | direct_kinematics | DKSolver.solve | SciPy lm | SciPy trf | speed-up vs lm "
        "(one-shot / solver) | vs trf | iterations (median/max) | max error (ours / lm) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    warm = []
    for case, s in p["single"].items():
        m, e = s["median_us"], s["max_error"]
        L.append(
            f"| {case} | {m['one_shot']:.0f} | {m['solver']:.0f} | {m['lm']:.0f} | "
            f"{m['trf']:.0f} | {s['speedup_one_shot_vs_lm']:.1f}x / "
            f"{s['speedup_solver_vs_lm']:.1f}x | {s['speedup_one_shot_vs_trf']:.1f}x / "
            f"{s['speedup_solver_vs_trf']:.1f}x | {s['iterations_median']:.0f}/"
            f"{s['iterations_max']} | {e['one_shot']:.1e} / {e['lm']:.1e} |"
        )
        if "one_shot_after_solver" in m:
            warm.append(f"{case} {m['one_shot_after_solver']:.0f}")
    if warm:
        L += [
            "",
            "Each sample is timed in the order one-shot, solver, SciPy lm, SciPy trf, so the "
            "one-shot call runs first after SciPy (CPU caches cold). The same one-shot call "
            "timed again right after the solver [us]: " + ", ".join(warm) + ".",
        ]
    L += [
        "",
        "## Throughput",
        "",
        "| case | series [samples/s] | series failed | batch "
        "[samples/s] | batch [us/sample] | batch converged |",
        "|---|---|---|---|---|---|",
    ]
    for case, s in p["throughput"].items():
        L.append(
            f"| {case} | {s['series_samples_per_s']:.0f} | {s['series_failed']} | "
            f"{s['batch_samples_per_s']:.0f} | {s['batch_us_per_sample']:.1f} | "
            f"{s['batch_converged_fraction']:.3f} |"
        )
    L += [
        "",
        "## Conditioning over equilibrium poses (min-max)",
        "",
        "| robot | sigma_min(dl/d(x,y,z,yaw)) | cond(dl/d(x,y,z,yaw)) | yaw sd, lengths+rp "
        "[deg] | weighted cond, all | yaw sd, all [deg] |",
        "|---|---|---|---|---|---|",
    ]
    fmt = lambda v, f: f"{v[0]:{f}} - {v[1]:{f}}"  # noqa: E731
    for name, c in p["conditioning"].items():
        L.append(
            f"| {name} | {fmt(c['lengths_rp_min_singular_value_m_per_unit'], '.4f')} | "
            f"{fmt(c['lengths_rp_condition'], '.1f')} | "
            f"{fmt(c['lengths_rp_yaw_sd_deg'], '.2f')} | "
            f"{fmt(c['all_weighted_condition'], '.1f')} | "
            f"{fmt(c['all_yaw_sd_deg'], '.2f')} |"
        )
    L += [
        "",
        "## Bounded noise: largest error / first-order bound (Eqs. 4.46-4.47, 4.61-4.62)",
        "",
        "| robot | measured | bound | tilt bound [deg] | position | yaw | not converged |",
        "|---|---|---|---|---|---|---|",
    ]
    for n in p["noise"]:
        b = (
            f"{n['bound'] * 1e3:.3g} mm"
            if n["measured"] == "lengths"
            else (f"{np.degrees(n['bound']):.3g} deg")
        )
        L.append(
            f"| {n['robot']} | {n['measured']} | {b} | {np.degrees(n['tilt_bound']):.3g} | "
            f"{n['max_ratio_position']:.3f} | {n['max_ratio_yaw']:.3f} | "
            f"{n['not_converged_fraction']:.2f} |"
        )
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    main()
