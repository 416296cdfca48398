"""Direct-kinematics speed (issue 12): old vs new in the same run, against the floors.

Items (thesis and offset robots, 100 Hz trajectories, CPU time of one thread,
``time.process_time``):

1. warm-started single solve (guess = previous sample): ``direct_kinematics`` one-shot (with
   an explicit kernel ``kinematics=``, and without: the old code then used a kernel cached on
   the robot, the new one builds it unless the robot offers ``fast_kinematics``) and
   ``DKSolver.solve``, timed with the access of ``.ok`` (the old result computed its SVD on
   that access; the new one has every check done in the solve); each variant in its own pass
   over the trajectory, as in a control loop (interleaving the variants sample by sample
   adds ~5 us to each through cache pollution);
2. warm-started series (``direct_kinematics_series``) [samples/s];
3. batch of 10,000 independent samples (``direct_kinematics_batch``) [samples/s], lengths +
   roll/pitch, guesses 3 mm / 5 mrad away; and the floor: a plain numpy vectorized Newton on
   the same problem (component-wise closed forms, fixed 3 iterations, no checks);
4. a numba prototype of the single warm-started solve (Newton, lengths + roll/pitch, same
   closed forms, no checks), if numba is importable (it is not a dependency).

"Old" runs a checkout of another commit in a subprocess (``--baseline DIR``); old and new
workers alternate ``--rounds`` times and the median over the rounds counts (the machine is
shared). The worker imports the layout of issue 11 (``cdpr_pin.dk.solver``,
``cdpr_pin.dk.batch``, ``cdpr_pin.kinematics.fast``) or, failing that, the flat modules before
it (``cdpr_pin.dk``, ``cdpr_pin.dk_batch``, ``cdpr_pin.dk_problem``), so the pre-layout commit
d9e0cb2 is the baseline of the issue-11 no-regression rule: ``git archive d9e0cb2 | tar -x -C
/tmp/base11``.

Run: ``python benchmarks/bench_dk_speed.py --baseline /tmp/base11 --rounds 3`` (writes
results/dk_speed.{json,md}); ``CDPR_PIN_NUMBA=0 python benchmarks/bench_dk_speed.py --baseline
/tmp/base11 --rounds 3 --name dk_speed_python`` times the pure-Python solve (numba not used).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from common import trajectory

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CASES = [("thesis", ("lengths",)), ("thesis", ("lengths", "swivel")), ("offset", ("lengths",)),
         ("offset", ("lengths", "swivel"))]  # fmt: skip
N_TRAJ, N_BATCH = 300, 10_000
#: CPU time of this process (the machine is shared: wall time counts the other users' load)
CLOCK = time.process_time


def batch_poses(robot, n=N_BATCH, seed=1):
    rng = np.random.default_rng(seed)
    poses = np.tile(robot.home_pose, (n, 1))
    poses[:, :3] += rng.uniform(-0.2, 0.2, (n, 3))
    poses[:, 3:] += rng.uniform(-0.1, 0.1, (n, 3))
    guesses = poses + np.c_[rng.uniform(-3e-3, 3e-3, (n, 3)), rng.uniform(-5e-3, 5e-3, (n, 3))]
    return poses, guesses


def measurements(robot, zetas, sensors):
    ik = robot.inverse_kinematics_batch(zetas)
    out = {"roll_pitch": zetas[:, 3:5]}
    for name in sensors:
        out[name] = getattr(ik, name)
    return out


def worker() -> dict:
    """Times of the items 1-3 with the cdpr_pin on sys.path (old or new)."""
    import cdpr_pin

    solver_module, direct_kinematics_batch, direct_kinematics_series = _dk_modules()
    DKSolver, LeanKinematics = solver_module.DKSolver, _lean_kinematics()
    direct_kinematics = solver_module.direct_kinematics
    out = {"package": str(Path(cdpr_pin.__file__).parent)}
    out["compiled"] = bool(getattr(solver_module, "COMPILED", False))  # the numba solve
    for name, sensors in CASES:
        robot = cdpr_pin.embedded_robot(name)
        zetas = trajectory(robot)
        m = measurements(robot, zetas, sensors)
        solver = DKSolver(robot, sensors=(*sensors, "roll_pitch"))
        kin = LeanKinematics(robot)  # an explicit kernel (the old code also cached one)
        direct_kinematics(robot, zetas[0], **{k: v[0] for k, v in m.items()})  # warm caches
        times, n_ok = single_times(robot, zetas, m, solver, kin)
        t_one, t_solver, t_bare = times["one_shot"], times["solver"], times["one_shot_no_kernel"]
        t0 = CLOCK()
        series = direct_kinematics_series(robot, zetas[0], **m)
        t_series = CLOCK() - t0
        case = f"{name} {'+'.join(sensors)}+rp"
        out[case] = {
            "one_shot_us": 1e6 * float(np.median(t_one)),
            "one_shot_no_kernel_us": 1e6 * float(np.median(t_bare)),
            "solver_us": 1e6 * float(np.median(t_solver)),
            "series_per_s": len(zetas) / t_series,
            "series_failed": int(series.n_failed),
            "single_ok": int(n_ok),
        }
        if sensors == ("lengths",):
            poses, guesses = batch_poses(robot)
            mb = measurements(robot, poses, sensors)
            dt = floor = np.inf
            for _ in range(2):  # batch and floor interleaved (same load)
                t0 = CLOCK()
                res = direct_kinematics_batch(robot, guesses, **mb)
                t1 = CLOCK()
                numpy_newton(robot, guesses, mb["lengths"], mb["roll_pitch"])
                dt, floor = min(dt, t1 - t0), min(floor, CLOCK() - t1)
            out[case]["batch_per_s"] = N_BATCH / dt
            out[case]["floor_per_s"] = N_BATCH / floor
            out[case]["batch_converged"] = float(np.mean(res.converged))
    return out


def _dk_modules():
    """``(solver module, direct_kinematics_batch, direct_kinematics_series)`` of the package on
    sys.path: the layout of issue 11 (``cdpr_pin.dk.solver``, ``cdpr_pin.dk.batch``) or the
    flat one before it (``cdpr_pin.dk``, ``cdpr_pin.dk_batch``, e.g. d9e0cb2)."""
    import importlib

    try:
        solver = importlib.import_module("cdpr_pin.dk.solver")
        batch = importlib.import_module("cdpr_pin.dk.batch")
    except ModuleNotFoundError:  # pre-layout tree: dk.py, dk_batch.py at the top level
        solver = importlib.import_module("cdpr_pin.dk")
        batch = importlib.import_module("cdpr_pin.dk_batch")
    return solver, batch.direct_kinematics_batch, batch.direct_kinematics_series


def _lean_kinematics():
    """The scalar DK kernel class: ``kinematics.fast.LeanKinematics`` or, before issue 11,
    ``dk_problem.LeanKinematics``."""
    try:
        from cdpr_pin.kinematics.fast import LeanKinematics
    except ModuleNotFoundError:
        from cdpr_pin.dk_problem import LeanKinematics
    return LeanKinematics


def _accepts_kinematics(direct_kinematics) -> bool:
    import inspect

    return "kinematics" in inspect.signature(direct_kinematics).parameters


def single_times(robot, zetas, m, solver, kin) -> tuple[dict, int]:
    """Per-solve CPU times of the three single-solve variants, each in its own pass over the
    trajectory (as in a control loop), and the number of ok ``DKSolver`` solves. A tree whose
    ``direct_kinematics`` takes no ``kinematics=`` (its kernel cached on the robot) times the
    one-shot call without it in both one-shot variants."""
    solver_module = _dk_modules()[0]
    direct_kinematics = solver_module.direct_kinematics
    extra = {"kinematics": kin} if _accepts_kinematics(direct_kinematics) else {}
    samples = [{key: arr[k] for key, arr in m.items()} for k in range(len(zetas))]
    variants = {
        "one_shot": lambda k: direct_kinematics(robot, zetas[k - 1], **samples[k],
                                                **extra).ok,
        "solver": lambda k: solver.solve(zetas[k - 1], **samples[k]).ok,
        "one_shot_no_kernel": lambda k: direct_kinematics(robot, zetas[k - 1], **samples[k]).ok,
    }  # fmt: skip
    times, n_ok = {}, 0
    for key, call in variants.items():
        t = []
        for k in range(1, len(zetas)):
            t0 = CLOCK()
            ok = call(k)
            t.append(CLOCK() - t0)
            n_ok += ok if key == "solver" else 0
        times[key] = t
    return times, n_ok


# -- floors ---------------------------------------------------------------------------------
def _constants(robot):
    pul = robot.pulleys
    return (robot.p_PA.T.copy(), pul.p_WD.T.copy(), pul.R_WD.transpose(2, 1, 0).copy(),
            np.asarray(pul.radius, float))  # fmt: skip


def numpy_newton(robot, guesses, lengths, rp, iterations=3):
    """Plain vectorized Newton, lengths + fixed roll/pitch (x, y, z, yaw), no checks."""
    a, d, axes, r = _constants(robot)  # a, d (3, n); axes (3 axes, 3 comps, n)
    X = guesses[:, [0, 1, 2, 5]].copy()
    cf, sf = np.cos(rp[:, :1]), np.sin(rp[:, :1])
    ct, st = np.cos(rp[:, 1:]), np.sin(rp[:, 1:])
    u = sf * a[1] + cf * a[2]
    bx, by, bz = ct * a[0] + st * u, cf * a[1] - sf * a[2], ct * u - st * a[0]
    for _ in range(iterations):
        cp, sp = np.cos(X[:, 3:]), np.sin(X[:, 3:])
        wx, wy = cp * bx - sp * by, sp * bx + cp * by
        v = (wx + X[:, :1] - d[0], wy + X[:, 1:2] - d[1], bz + X[:, 2:3] - d[2])
        vi, vj, vk = (sum(axes[k][c] * v[c] for c in range(3)) for k in range(3))
        vu = np.hypot(vi, vj)
        e = vu - r
        dist = np.hypot(e, vk)
        tang = np.arctan2(vk, e) + np.arccos(r / dist)
        res = r * (np.pi - tang) + np.sqrt(dist * dist - r * r) - lengths
        s = np.sin(tang) / vu
        t0, t1, t2 = s * vi, s * vj, -np.cos(tang)
        t = [t0 * axes[0][c] + t1 * axes[1][c] + t2 * axes[2][c] for c in range(3)]
        J = np.stack([t[0], t[1], t[2], t[1] * wx - t[0] * wy], axis=2)
        X -= np.linalg.solve(J, res[..., None])[..., 0]
    return X


def numba_prototype(robot, zetas, lengths):
    """Median time [us] of a numba-compiled warm-started Newton solve (lengths + fixed
    roll/pitch, same closed forms, no checks), or None without numba."""
    try:
        import numba
    except ImportError:
        return None
    a, d, axes, r = _constants(robot)

    @numba.njit(cache=False)
    def solve(x0, L, phi, theta, a, d, axes, r):  # pragma: no cover (compiled)
        x = x0.copy()
        n = L.shape[0]
        cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
        J = np.empty((n, 4))
        res = np.empty(n)
        for _ in range(8):
            cp, sp = np.cos(x[3]), np.sin(x[3])
            for i in range(n):
                u = sf * a[1, i] + cf * a[2, i]
                bx, by = ct * a[0, i] + st * u, cf * a[1, i] - sf * a[2, i]
                bz = ct * u - st * a[0, i]
                wx, wy = cp * bx - sp * by, sp * bx + cp * by
                v0, v1, v2 = wx + x[0] - d[0, i], wy + x[1] - d[1, i], bz + x[2] - d[2, i]
                vi = axes[0, 0, i] * v0 + axes[0, 1, i] * v1 + axes[0, 2, i] * v2
                vj = axes[1, 0, i] * v0 + axes[1, 1, i] * v1 + axes[1, 2, i] * v2
                vk = axes[2, 0, i] * v0 + axes[2, 1, i] * v1 + axes[2, 2, i] * v2
                vu = np.hypot(vi, vj)
                e = vu - r[i]
                dist = np.hypot(e, vk)
                tang = np.arctan2(vk, e) + np.arccos(r[i] / dist)
                res[i] = r[i] * (np.pi - tang) + np.sqrt(dist * dist - r[i] * r[i]) - L[i]
                s = np.sin(tang) / vu
                t0, t1, t2 = s * vi, s * vj, -np.cos(tang)
                tx = t0 * axes[0, 0, i] + t1 * axes[1, 0, i] + t2 * axes[2, 0, i]
                ty = t0 * axes[0, 1, i] + t1 * axes[1, 1, i] + t2 * axes[2, 1, i]
                tz = t0 * axes[0, 2, i] + t1 * axes[1, 2, i] + t2 * axes[2, 2, i]
                J[i, 0], J[i, 1], J[i, 2], J[i, 3] = tx, ty, tz, ty * wx - tx * wy
            dx = np.linalg.lstsq(J, -res)[0]
            x += dx
            if np.max(np.abs(dx)) < 1e-12:
                break
        return x

    rp = zetas[:, 3:5]
    x0 = zetas[0, [0, 1, 2, 5]].copy()
    solve(x0, lengths[0], rp[0, 0], rp[0, 1], a, d, axes, r)  # compile
    times = []
    for k in range(1, len(zetas)):
        x0 = zetas[k - 1, [0, 1, 2, 5]].copy()
        t0 = CLOCK()
        solve(x0, lengths[k], rp[k, 0], rp[k, 1], a, d, axes, r)
        times.append(CLOCK() - t0)
    return 1e6 * float(np.median(times))


def floors() -> dict:
    import cdpr_pin

    out = {}
    for name in ("thesis", "offset"):
        robot = cdpr_pin.embedded_robot(name)
        poses, guesses = batch_poses(robot)
        m = measurements(robot, poses, ("lengths",))
        best = np.inf
        for _ in range(3):
            t0 = CLOCK()
            X = numpy_newton(robot, guesses, m["lengths"], m["roll_pitch"])
            best = min(best, CLOCK() - t0)
        err = float(np.abs(X - poses[:, [0, 1, 2, 5]]).max())
        zetas = trajectory(robot)
        lengths = robot.inverse_kinematics_batch(zetas).lengths
        out[name] = {"numpy_newton_per_s": N_BATCH / best, "numpy_newton_max_error": err,
                     "numba_single_us": numba_prototype(robot, zetas, lengths)}  # fmt: skip
    return out


def run_worker(path: Path | None) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    env["PYTHONPATH"] = str(path if path is not None else ROOT)
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker"]
    text = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout
    return json.loads(text.strip().splitlines()[-1])


def median_of(runs: list[dict]) -> dict:
    """Per case and item, the median over the rounds (the machine is shared)."""
    out = {}
    for case in runs[0]:
        if not isinstance(runs[0][case], dict):  # package path, compiled flag
            continue
        out[case] = {key: float(np.median([r[case][key] for r in runs])) for key in runs[0][case]}
    return out


def report(p) -> str:
    L = ["# Benchmark: dk_speed (direct kinematics, old vs new in the same run)", "",
         f"Machine: {p['machine']}; old = {p['baseline']}; median of {p['rounds']} alternating "
         "rounds; load average at start "
         f"{p['load']:.1f}; CPU time; compiled (numba) solve used (old, new): "
         f"{p.get('compiled')}.", "",
         "| case | item | old | new | new / old |", "|---|---|---|---|---|"]  # fmt: skip
    for case, new in p["new"].items():
        old = p["old"].get(case, {})
        for key, unit in (("one_shot_us", "us"), ("one_shot_no_kernel_us", "us"),
                          ("solver_us", "us"),
                          ("series_per_s", "samples/s"), ("batch_per_s", "samples/s")):  # fmt: skip
            if key not in new or key == "floor_per_s":
                continue
            o = old.get(key, float("nan"))
            ratio = new[key] / o if key.endswith("_us") else o / new[key]
            label = key.replace("_us", "").replace("_per_s", "")
            L.append(f"| {case} | {label} [{unit}] | {o:,.1f} | {new[key]:,.1f} | "
                     f"{ratio:.2f} (time) |")  # fmt: skip
    L += ["", "Floors (same run):", "", "| robot | numpy vectorized Newton [samples/s] | "
          "new batch / floor (time, interleaved) | numba single solve [us] |",
          "|---|---|---|---|"]  # fmt: skip
    for name, f in p["floors"].items():
        case = p["new"][f"{name} lengths+rp"]
        nb = "not installed" if f["numba_single_us"] is None else f"{f['numba_single_us']:.1f}"
        L.append(f"| {name} | {case['floor_per_s']:,.0f} | "
                 f"{case['floor_per_s'] / case['batch_per_s']:.2f}x | {nb} |")  # fmt: skip
    return "\n".join(L) + "\n"


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--worker", action="store_true")
    parser.add_argument("--baseline", type=Path, help="checkout of the old commit")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--name", default="dk_speed", help="results file name (e.g. dk_speed_"
                        "python with CDPR_PIN_NUMBA=0: the pure-Python solve)")  # fmt: skip
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(worker()))
        return
    from common import machine, write_text_report

    load = os.getloadavg()[0]
    old_runs, new_runs = [], []
    for k in range(args.rounds):
        sys.stderr.write(f"round {k + 1}/{args.rounds}\n")
        if args.baseline is not None:
            old_runs.append(run_worker(args.baseline))
        new_runs.append(run_worker(None))
    payload = {
        "benchmark": "dk_speed", "machine": machine(), "load": load, "rounds": args.rounds,
        "baseline": str(args.baseline), "old": median_of(old_runs) if old_runs else {},
        "new": median_of(new_runs), "floors": floors(),
        "packages": [old_runs[0]["package"] if old_runs else None, new_runs[0]["package"]],
        "compiled": [old_runs[0].get("compiled") if old_runs else None,
                     new_runs[0]["compiled"]],
        "targets": {"batch_per_s": 200_000, "batch_vs_floor": 3.0, "single_us": 25.0},
    }  # fmt: skip
    write_text_report(args.name, payload, report(payload))


if __name__ == "__main__":
    main()
