"""DK fuzz (issue 10): 10,000 noise-free solves on the thesis and offset robots (lengths +
roll/pitch and all sensors) from guesses up to 0.3 m / 30 deg away (uniform in balls), off-
equilibrium roll/pitch; counts ok, ok-and-wrong (must be 0), not ok by reason, and the
slowest solve against its time budget. tests/test_dk_checks.py runs 1,000 of them. With
numba, every case runs twice: with the time budget (the pure-Python loop) and without (the
compiled loop of cdpr_pin.dk.compiled).

Run: ``python benchmarks/bench_dk_fuzz.py [--count 2500]`` (per case; writes
results/dk_fuzz.{json,md}).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import write_report

import cdpr_pin
from cdpr_pin import statics
from cdpr_pin.dk import direct_kinematics, solver
from cdpr_pin.kinematics.spatial import rotation_angle, rpy_matrix

CASES = [("thesis", ("lengths",)), ("thesis", ("lengths", "swivel")), ("offset", ("lengths",)),
         ("offset", ("lengths", "swivel"))]  # fmt: skip
YAW_SPREAD = {"thesis": 0.3, "offset": 0.05}
BUDGET = 0.05  # [s] per solve


def ball(rng, count, radius):
    d = rng.normal(size=(count, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d * radius * rng.uniform(0, 1, (count, 1)) ** (1 / 3)


def run(name, sensors, count, seed, budget=BUDGET):
    robot = cdpr_pin.embedded_robot(name)
    rng = np.random.default_rng(seed)
    eq = statics.random_equilibria(robot, 60, np.random.default_rng(7), YAW_SPREAD[name])
    poses = eq[rng.integers(0, len(eq), count)]
    poses[:, 3:5] += rng.uniform(-0.1, 0.1, (count, 2))
    guesses = poses.copy()
    guesses[:, :3] += ball(rng, count, 0.3)
    guesses[:, 3:] += ball(rng, count, np.radians(30))
    ik = robot.inverse_kinematics_batch(poses, check=False)
    n_ok = n_wrong = n_singular_guess = 0
    reasons, worst = {}, 0.0
    t_start = time.perf_counter()
    for k in range(count):
        meas = {"roll_pitch": poses[k, 3:5]}
        for s in sensors:
            meas[s] = getattr(ik, s)[k]
        t0 = time.perf_counter()
        try:
            res = direct_kinematics(robot, guesses[k], **meas, time_budget=budget)
        except cdpr_pin.exceptions.SingularPoseError:
            n_singular_guess += 1
            continue
        worst = max(worst, time.perf_counter() - t0)
        if res.ok:
            n_ok += 1
            dp = np.linalg.norm(res.zeta[:3] - poses[k, :3])
            da = rotation_angle(rpy_matrix(res.zeta[3:]), rpy_matrix(poses[k, 3:]))
            n_wrong += bool(dp > 1e-6 or da > 1e-6)
        else:
            key = res.status.split(":")[0].split("(")[0].strip()[:50]
            reasons[key] = reasons.get(key, 0) + 1
    return {
        "robot": name, "sensors": "+".join(sensors) + "+rp", "solves": count, "ok": n_ok,
        "path": "Python loop, time budget" if budget is not None else "compiled, no budget",
        "ok_and_wrong": n_wrong, "singular_guess": n_singular_guess, "worst_s": worst,
        "mean_us": 1e6 * (time.perf_counter() - t_start) / count, "reasons": reasons,
    }  # fmt: skip


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--count", type=int, default=2500)
    args = parser.parse_args()
    budgets = [BUDGET, None] if solver.COMPILED else [BUDGET]  # None: the compiled loop
    results = [run(n, s, args.count, k, b) for k, (n, s) in enumerate(CASES) for b in budgets]
    rows = [
        (r["robot"], r["sensors"], r["path"], r["solves"], r["ok"], r["ok_and_wrong"],
         f"{1e3 * r['worst_s']:.1f}", f"{r['mean_us']:.0f}",
         "; ".join(f"{k}: {v}" for k, v in sorted(r["reasons"].items(), key=lambda i: -i[1])[:3]))
        for r in results
    ]  # fmt: skip
    header = ("robot", "sensors", "solve path", "solves", "ok", "ok and wrong", "slowest [ms]",
              "mean [us]", "main reasons (not ok)")  # fmt: skip
    write_report("dk_fuzz", {"results": results, "budget_s": BUDGET}, rows, header)


if __name__ == "__main__":
    main()
