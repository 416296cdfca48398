"""Benchmark (issue 12): speed and memory of the default (maximum-likelihood) calibration.

Cases, each in a fresh subprocess (so that the peak RSS is its own):

* Config D (2,200 samples, 11 swings; the simulator of ``cdpr_pin.experiments``);
* many swings of the thesis robot from ``cdpr_pin.calibration.synthetic`` (S swings x P
  samples, incremental swivel + inclinometer): 48 x 200 (the issue's case), and the scans
  S in (6, 12, 24, 48) at P = 200 and P in (50, 100, 200, 400) at S = 12, whose log-log
  slopes are the time exponents in the number of swings and in N;
* 48 x 200 once more with the default BLAS threads (OMP/OPENBLAS_NUM_THREADS unset; the
  calibration pins BLAS to one thread itself with threadpoolctl).

Per case: wall and CPU time [s], time of the guess, peak RSS [MB] (``ru_maxrss`` of the
child, so it includes the interpreter and the imports: ``baseline`` is the same child that
only imports the package and builds the log), iterations, max |l0 error| [mm], ok.
Writes benchmarks/results/calibration_speed.json and .md. Usage:
``python benchmarks/bench_calibration_speed.py [--quick]`` (quick: the scans at 3 points).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import write_report

ONE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _child(spec: dict) -> dict:
    """Run one case in this process (the subprocess side) and return its figures."""
    import resource
    import time
    import warnings

    import cdpr_pin
    from cdpr_pin.calibration import calibrate, synthetic
    from cdpr_pin.experiments.runner import run_experiment

    robot = cdpr_pin.thesis_robot()
    if spec["kind"] == "config":
        log, truth = run_experiment(robot, spec["config"], seed=0)
    else:
        xs, ys, zs = np.linspace(-0.5, 0.5, 4), np.linspace(-0.3, 0.3, 4), (0.0, -0.2, -0.4)
        centres = [(x, y, z) for z in zs for x in xs for y in ys]
        centres = (centres * (1 + spec["swings"] // len(centres)))[: spec["swings"]]
        log, truth = synthetic.make_log(robot, centres, seed=0,
                                        n_samples=spec["swings"] * spec["per"],
                                        swivel="incremental")  # fmt: skip
    base_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    if spec.get("baseline"):
        return {"peak_rss_mb": base_rss, "samples": log.n_samples}
    warnings.simplefilter("ignore")
    w0, c0 = time.perf_counter(), time.process_time()
    res = calibrate(robot, log)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    return {
        "samples": int(log.n_samples),
        "swings": len(log.segments),
        "wall_s": wall,
        "cpu_s": cpu,
        "guess_s": res.timings.guess_s,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "rss_before_mb": base_rss,
        "iterations": int(res.iterations),
        "max_l0_error_mm": float(1e3 * np.abs(res.initial_lengths - truth.initial_lengths).max()),
        "ok": bool(res.ok),
        "status": res.status[:120],
    }


def run_case(spec: dict, threads: str = "one") -> dict:
    env = dict(os.environ)
    for key in ONE_THREAD:
        env.pop(key, None)
    if threads == "one":
        env.update(ONE_THREAD)
    out = subprocess.run([sys.executable, __file__, "--child", json.dumps(spec)], env=env,
                         capture_output=True, text=True, check=True)  # fmt: skip
    result = json.loads(out.stdout.strip().splitlines()[-1])
    print(spec, threads, {k: result[k] for k in ("wall_s", "cpu_s") if k in result},
          file=sys.stderr)  # fmt: skip
    return {**spec, "threads": threads, **result}


def slope(xs, ys) -> float:
    return float(np.polyfit(np.log(xs), np.log(ys), 1)[0])


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the scans at 3 points")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(_child(json.loads(args.child))))
        return
    swings = (6, 12, 24, 48) if not args.quick else (6, 12, 24)
    pers = (50, 100, 200, 400) if not args.quick else (50, 100, 200)
    cases = {"D": run_case({"kind": "config", "config": "D"})}
    cases["48x200"] = run_case({"kind": "swings", "swings": 48, "per": 200})
    cases["48x200 default BLAS"] = run_case({"kind": "swings", "swings": 48, "per": 200},
                                            threads="default")  # fmt: skip
    cases["48x200 baseline"] = run_case({"kind": "swings", "swings": 48, "per": 200,
                                         "baseline": True})  # fmt: skip
    scan_s = [cases["48x200"] if s == 48 else run_case({"kind": "swings", "swings": s,
                                                         "per": 200}) for s in swings]  # fmt: skip
    scan_n = [run_case({"kind": "swings", "swings": 12, "per": p}) for p in pers]
    exponents = {
        "time_vs_swings_at_200": slope(
            [c["samples"] for c in scan_s], [c["cpu_s"] for c in scan_s]
        ),
        "time_vs_samples_per_swing_at_12": slope(
            [c["samples"] for c in scan_n], [c["cpu_s"] for c in scan_n]
        ),
    }
    targets = {"D_s": 0.5, "48x200_s": 3.0, "48x200_mb": 100.0, "exponent": 1.1}
    payload = {"cases": cases, "scan_swings": scan_s, "scan_samples": scan_n,
               "exponents": exponents, "targets": targets}  # fmt: skip
    rows = []
    for name, c in cases.items():
        if "wall_s" not in c:
            rows.append((name, c["samples"], "-", "-", "-", f"{c['peak_rss_mb']:.0f}", "-", "-"))
            continue
        rows.append((name, c["samples"], f"{c['wall_s']:.2f}", f"{c['cpu_s']:.2f}",
                     f"{c['guess_s']:.2f}", f"{c['peak_rss_mb']:.0f}", c["iterations"],
                     f"{c['max_l0_error_mm']:.2f} ({'ok' if c['ok'] else 'not ok'})"))  # fmt: skip
    for c in scan_s + scan_n:
        rows.append((f"scan {c['swings']}x{c['per']}", c["samples"], f"{c['wall_s']:.2f}",
                     f"{c['cpu_s']:.2f}", f"{c['guess_s']:.2f}", f"{c['peak_rss_mb']:.0f}",
                     c["iterations"], f"{c['max_l0_error_mm']:.2f}"))  # fmt: skip
    e_s = exponents["time_vs_swings_at_200"]
    rows.append(("exponent in N (swings, 200 each)", "", "", f"{e_s:.2f}", "", "", "", ""))
    rows.append(
        (
            "exponent in N (12 swings, longer)",
            "",
            "",
            f"{exponents['time_vs_samples_per_swing_at_12']:.2f}",
            "",
            "",
            "",
            "",
        )
    )
    write_report("calibration_speed", payload, rows,
                 ("case", "samples", "wall [s]", "CPU [s]", "guess [s]", "peak RSS [MB]",
                  "iterations", "max l0 error [mm]"))  # fmt: skip


if __name__ == "__main__":
    main()
