"""No-regression check (issue 11): the items the layout change must not slow down, old tree
against new tree in the same run, alternating rounds, CPU time, one BLAS thread.

Items (the direct kinematics ones, single warm-started, series and batch, are in
``bench_dk_speed.py``, which also takes ``--baseline``):

- single IK + Jacobians (``robot.kinematics``, thesis robot, 2,000 poses) [us];
- static workspace, 10,000 points (``statics.static_workspace`` on ``workspace_grid``) [s];
- free-motion simulation, 10 s at 1 kHz (``simulation.simulate``, default method) [s];
- default calibration of Config D (``calibration.calibrate``, 2,200 samples) [s], with its
  iterations and max l0 error (results may differ when the estimator changed on purpose).

Each item runs in a subprocess whose ``sys.path`` starts with the tree (``--baseline DIR``:
e.g. ``git archive d9e0cb2 | tar -x -C DIR``; the new tree is the installed package).
Writes results/regression.{json,md}. Usage:
``python benchmarks/bench_regression.py --baseline /tmp/base11 [--rounds 3]``.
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
ONE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
ITEMS = {
    "ik_jacobians_us": ("single IK + Jacobians", "us"),
    "workspace_10k_s": ("static workspace, 10,000 points", "s"),
    "simulation_10s_s": ("simulation, 10 s at 1 kHz", "s"),
    "calibration_D_s": ("calibration, Config D (defaults)", "s"),
}


def _cpu(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        c0 = time.process_time()
        fn()
        best = min(best, time.process_time() - c0)
    return best


def worker() -> dict:
    """CPU times of the items with the cdpr_pin first on sys.path."""
    import warnings

    import cdpr_pin
    from cdpr_pin import simulation, statics
    from cdpr_pin.calibration import calibrate

    try:
        from cdpr_pin.experiments.runner import run_experiment
    except ModuleNotFoundError:  # pre-layout tree
        from cdpr_pin.experiments import run_experiment
    warnings.simplefilter("ignore")
    robot = cdpr_pin.thesis_robot()
    rng = np.random.default_rng(0)
    zetas = robot.home_pose + rng.uniform(-1, 1, (2000, 6)) * [0.3, 0.2, 0.2, 0.1, 0.1, 0.1]
    out = {"package": str(Path(cdpr_pin.__file__).parent)}
    out["ik_jacobians_us"] = 1e6 * _cpu(lambda: [robot.kinematics(z) for z in zetas], 3) / 2000
    grid = statics.workspace_grid(robot)
    out["workspace_10k_s"] = _cpu(lambda: statics.static_workspace(robot, grid), 2)
    eq = statics.inverse_geometrico_static(robot, [0.0, 0.0, -1.0, 0.0])
    s0 = simulation.initial_state(robot, eq.zeta, free_velocity=[0.02, -0.016])
    out["simulation_10s_s"] = _cpu(
        lambda: simulation.simulate(robot, s0.q, s0.v_body, s0.locked_lengths, 10.0, 1e-3), 2
    )
    log, truth = run_experiment(robot, "D", seed=0)
    c0 = time.process_time()
    res = calibrate(robot, log)
    out["calibration_D_s"] = time.process_time() - c0
    out["calibration_D_iterations"] = int(res.iterations)
    err = np.abs(res.initial_lengths - truth.initial_lengths).max()
    out["calibration_D_error_mm"] = float(1e3 * err)
    return out


def run_worker(tree: Path | None) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(ONE_THREAD)
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    cmd = [sys.executable, __file__, "--worker"]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True, cwd="/")
    return json.loads(out.stdout.strip().splitlines()[-1])


def report(payload: dict) -> str:
    old, new = payload["old"], payload["new"]
    lines = ["# Benchmark: regression (old tree vs new tree, same run)", "",
             f"Machine: {payload['machine']}; old = {payload['baseline']}; median of "
             f"{payload['rounds']} alternating rounds; CPU time, one BLAS thread.", "",
             "| item | old | new | new / old |", "|---|---|---|---|"]  # fmt: skip
    for key, (label, unit) in ITEMS.items():
        lines.append(f"| {label} [{unit}] | {old[key]:.3g} | {new[key]:.3g} | "
                     f"{new[key] / old[key]:.2f} |")  # fmt: skip
    for tree in ("old", "new"):
        p = payload[tree]
        lines.append(f"\nConfig D, {tree}: {p['calibration_D_iterations']:.0f} iterations, max "
                     f"l0 error {p['calibration_D_error_mm']:.2f} mm.")  # fmt: skip
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worker", action="store_true")
    parser.add_argument("--baseline", type=Path, required="--worker" not in sys.argv)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(worker()))
        return
    from common import machine, write_text_report

    runs: dict[str, list[dict]] = {"old": [], "new": []}
    for k in range(args.rounds):
        print(f"round {k + 1}/{args.rounds}", file=sys.stderr)
        runs["old"].append(run_worker(args.baseline.resolve()))
        runs["new"].append(run_worker(None))
    payload: dict = {"benchmark": "regression", "machine": machine(), "rounds": args.rounds,
                     "baseline": str(args.baseline)}  # fmt: skip
    for tree, rs in runs.items():
        payload[tree] = {k: float(np.median([r[k] for r in rs])) for k in rs[0] if k != "package"}
        payload[tree]["package"] = rs[0]["package"]
    write_text_report("regression", payload, report(payload))


if __name__ == "__main__":
    main()
