"""Issue 10: the fault table and the false-alarm rate of the calibration's consistency check.

For configs C and D of the thesis robot (``cdpr_pin.experiments.runner``, default
calibration ``calibrate(robot, log)``):

* clean logs over ``--clean-seeds`` seeds: how many are flagged (false alarms), the error and
  whether 3 reported sd cover it;
* every fault of :data:`cdpr_pin.calibration.faults.FAULTS` over ``--fault-seeds`` seeds:
  flagged or not, the l0 error, the reported sd, the channels named first, and any "ok and
  wrong" result (ok with an error beyond 3 reported sd: must be 0).

Writes analysis/results/calibration_faults.{json,md}. Usage:
``python analysis/calibration_faults.py [--clean-seeds 20] [--fault-seeds 3]``.
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

import numpy as np

import cdpr_pin
from cdpr_pin.calibration import calibrate
from cdpr_pin.calibration.faults import FAULTS, inject
from cdpr_pin.experiments.runner import run_experiment

OUT = Path(__file__).resolve().parent / "results"


def one(robot, log, truth) -> dict:
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = calibrate(robot, log)
    err = np.abs(res.initial_lengths - truth.initial_lengths)
    return {"ok": bool(res.ok), "flagged": not res.consistent, "converged": bool(res.converged),
            "max_error_mm": float(1e3 * err.max()), "max_std_mm": float(1e3 * res.std.max()),
            "ok_and_wrong": bool(res.ok and np.any(err > 3 * res.std)),
            "named": list(res.consistency.flagged[:3]) if res.consistency else [],
            "chi2_ratio": float(res.consistency.chi2_ratio) if res.consistency else float("nan"),
            "time_s": time.perf_counter() - t0}  # fmt: skip


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", default="C,D")
    ap.add_argument("--clean-seeds", type=int, default=20)
    ap.add_argument("--fault-seeds", type=int, default=3)
    args = ap.parse_args(argv)
    robot = cdpr_pin.thesis_robot()
    runs = []
    for cfg in args.configs.split(","):
        for seed in range(args.clean_seeds):
            log, truth = run_experiment(robot, cfg, seed=seed)
            runs.append({"config": cfg, "seed": seed, "fault": "clean", **one(robot, log, truth)})
            print(runs[-1])
            if seed >= args.fault_seeds:
                continue
            for fault in FAULTS:
                bad = inject(log, fault, seed)
                runs.append({"config": cfg, "seed": seed, "fault": fault,
                             **one(robot, bad, truth)})  # fmt: skip
                print(runs[-1])
    OUT.mkdir(exist_ok=True)
    (OUT / "calibration_faults.json").write_text(json.dumps(runs, indent=2) + "\n")
    lines = ["| config | fault | runs | flagged | ok and wrong | median max l0 error [mm] | "
             "median max reported sd [mm] | median time [s] | named first (example) |",
             "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for cfg in args.configs.split(","):
        for fault in ("clean", *FAULTS):
            rs = [r for r in runs if r["config"] == cfg and r["fault"] == fault]
            if not rs:
                continue
            named = next((r["named"][0] for r in rs if r["named"]), "-")
            lines.append(
                f"| {cfg} | {fault} | {len(rs)} | {sum(r['flagged'] for r in rs)} | "
                f"{sum(r['ok_and_wrong'] for r in rs)} | "
                f"{np.median([r['max_error_mm'] for r in rs]):.1f} | "
                f"{np.median([r['max_std_mm'] for r in rs]):.1f} | "
                f"{np.median([r['time_s'] for r in rs]):.1f} | {named} |"
            )
    clean = [r for r in runs if r["fault"] == "clean"]
    lines += ["", f"False alarms on clean logs: {sum(r['flagged'] for r in clean)} of "
              f"{len(clean)}; faults flagged: "
              f"{sum(r['flagged'] for r in runs if r['fault'] != 'clean')} of "
              f"{sum(r['fault'] != 'clean' for r in runs)}."]  # fmt: skip
    (OUT / "calibration_faults.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
