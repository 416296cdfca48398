"""Benchmark: ml_dynamic on Config D (11 swings, 2,200 samples) next to the kinematic method.

For absolute and incremental swivel encoders: the kinematic ``ml_inclinometer``
(:func:`cdpr_pin.calibration.calibrate`, the baseline, measured in the same run) and the
whole ``calibrate_dynamic`` (which starts from that kinematic result, so its time includes
it), CPU (``time.process_time``, fair on the shared machine) and wall time, median over
``--repeats`` runs; the target of issue 17 is <= 30 s for Config D.

Writes benchmarks/results/calibration_dynamic.{json,md}. Usage:
``python benchmarks/bench_calibration_dynamic.py [--repeats 3] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np
from common import write_report

import cdpr_pin
from cdpr_pin.calibration import calibrate
from cdpr_pin.calibration.dynamic import calibrate_dynamic
from cdpr_pin.experiments import run_experiment


def timed(fn):
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - wall, time.process_time() - cpu


def measure(robot, log, truth, repeats):
    """Median (wall, cpu) of the kinematic method and of ml_dynamic, and the last results."""
    kin, dyn = [], []
    for _ in range(repeats):
        res_k, w, c = timed(lambda: calibrate(robot, log, "ml_inclinometer"))
        kin.append((w, c))
        res_d, w, c = timed(lambda: calibrate_dynamic(robot, log))
        dyn.append((w, c))
    med = [tuple(statistics.median(x[i] for x in runs) for i in (0, 1)) for runs in (kin, dyn)]
    return med, res_k, res_d


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    robot = cdpr_pin.thesis_robot()
    rows, payload = [], {"config": "D", "seed": args.seed, "repeats": args.repeats, "runs": []}
    for encoders in ("absolute", "incremental"):
        log, truth = run_experiment(robot, "D", seed=args.seed, encoders=encoders)
        ((kw, kc), (dw, dc)), res_k, res_d = measure(robot, log, truth, args.repeats)
        l0 = truth.initial_lengths
        run = {
            "encoders": encoders,
            "kinematic_wall_s": kw,
            "kinematic_cpu_s": kc,
            "dynamic_total_wall_s": dw,
            "dynamic_total_cpu_s": dc,
            "cpu_ratio": dc / kc,
            "dynamic_iterations": res_d.iterations,
            "dynamic_status": res_d.status,
            "kinematic_max_error_mm": float(1e3 * np.abs(res_k.initial_lengths - l0).max()),
            "dynamic_max_error_mm": float(1e3 * np.abs(res_d.initial_lengths - l0).max()),
        }
        payload["runs"].append(run)
        print(run, file=sys.stderr)
        rows.append((
            encoders, f"{kc:.2f} / {kw:.2f}", f"{dc:.2f} / {dw:.2f}", f"{dc / kc:.1f}",
            "yes" if max(dc, dw) <= 30.0 else f"no ({max(dc, dw):.1f} s)",
            f"{run['kinematic_max_error_mm']:.2f}", f"{run['dynamic_max_error_mm']:.2f}",
        ))  # fmt: skip
    header = ("swivel encoders", "ml_inclinometer CPU / wall [s]",
              "ml_dynamic total CPU / wall [s]", "CPU ratio", "<= 30 s",
              "kinematic max l0 error [mm]", "ml_dynamic max l0 error [mm]")  # fmt: skip
    write_report("calibration_dynamic", payload, rows, header)
    return 0


if __name__ == "__main__":
    sys.exit(main())
