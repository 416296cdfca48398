"""Self-calibration on the full IRMA4U FreeMotion02 log (4,933 rows, real data, issue 16)
against the Vicon-fitted lengths: the four target variants of issue 16 from the raw
increments with the defaults (incremental / absolute swivel + inclinometer; the same with
the raw inclinometer and its mount and lag estimated). Each case is timed in CPU seconds
next to its own data-driven guess (the fixed part of a calibration, the baseline).

Run: ``python benchmarks/bench_calibration_real.py`` (data: ``$CDPR_REAL_DATA``, default as in
analysis/calibration_real.py, which builds the logs; writes results/calibration_real.{json,md}).
Targets: worst l0 error <= 5 mm (incremental), <= 2.5 mm (absolute), converged, the
reported 2 sd covering the reference.
"""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path

import numpy as np
from common import write_report

import cdpr_pin
from cdpr_pin.calibration import SensorModel, calibrate

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "analysis"))
import calibration_real as real  # the one place that builds the real logs

MOUNT = SensorModel(estimate_mount=3, estimate_lag=True)
CASES = [  # name, swivel, inclinometer, sensors, target [mm]
    ("incremental swivel + inclinometer", "incremental", "corrected", None, 5.0),
    ("absolute swivel + inclinometer", "absolute", "corrected", None, 2.5),
    ("incremental, raw inclinometer, mount + lag estimated", "incremental", "raw", MOUNT, 5.0),
    ("absolute, raw inclinometer, mount + lag estimated", "absolute", "raw", MOUNT, 2.5),
]


def main() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the JSON's pulley frames (loader)
        robot = cdpr_pin.load_grab_json(real.DATA / "robot.json")
    results, rows = [], []
    for name, swivel, incl, sensors, target in CASES:
        log, ref, _ = real.load(swivel, incl)
        c0 = time.process_time()
        res = calibrate(robot, log, sensors=sensors)
        cpu = time.process_time() - c0
        err = 1e3 * (res.initial_lengths - ref)
        sd = 1e3 * res.std
        worst = float(np.abs(err).max())
        covered = bool(np.all(np.abs(err) <= 2.0 * sd))
        r = {"case": name, "rows": log.n_samples, "converged": bool(res.converged),
             "ok": bool(res.ok), "error_mm": err.tolist(), "std_mm": sd.tolist(),
             "worst_mm": worst, "covered_2sd": covered, "target_mm": target,
             "met": bool(worst <= target and covered and res.converged),
             "iterations": int(res.iterations), "cpu_s": cpu,
             "guess_s": float(res.timings.guess_s)}  # fmt: skip
        results.append(r)
        rows.append((name, f"{worst:.1f} (<= {target:g})", ", ".join(f"{s:.1f}" for s in sd),
                     "yes" if covered else "no", "yes" if res.converged else "no",
                     res.iterations, f"{cpu:.1f}", f"{res.timings.guess_s:.1f}",
                     "yes" if r["met"] else "no"))  # fmt: skip
    header = ("case", "worst l0 error [mm]", "reported sd [mm]", "2 sd covers", "converged",
              "iterations", "CPU [s]", "guess wall [s]", "target met")  # fmt: skip
    write_report("calibration_real", {"data": str(real.DATA), "results": results}, rows, header)


if __name__ == "__main__":
    main()
