"""Direct-kinematics speed, old vs new paired in one process (issue 11's no-regression rule on a
shared machine): the warm-started ``DKSolver.solve(...).ok`` and the series, each tree in its
own pass over the 100 Hz trajectory, passes alternating old/new; per pass the median CPU time
of one solve (series: of the whole call); the figure is the median over the passes of the
new/old ratio of the same pair of passes (both see the same load).

The old tree (the pre-layout commit d9e0cb2, relative imports) is imported as ``cdpr_pin_old``
from a copy made in a temporary folder, so that both trees live in one process:
``git -C <repo> archive d9e0cb2 | tar -x -C /tmp/base11``, then
``CDPR_PIN_NUMBA=0 python benchmarks/bench_dk_paired.py --baseline /tmp/base11 --passes 9``
(writes results/dk_paired_python.{json,md}; without ``CDPR_PIN_NUMBA=0`` the new tree uses
the compiled loop if numba is installed: ``--name dk_paired``).
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import shutil
import statistics
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

from bench_dk_speed import CASES, measurements
from common import machine, trajectory, write_text_report

CLOCK = time.process_time


def old_package(baseline: Path, folder: Path) -> None:
    """Copy ``baseline/cdpr_pin`` to ``folder/cdpr_pin_old`` (absolute self-imports renamed)
    and link its robot files, so that ``import cdpr_pin_old`` works next to ``cdpr_pin``."""
    target = folder / "cdpr_pin_old"
    shutil.copytree(baseline / "cdpr_pin", target)
    for path in target.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        new = re.sub(r'(from |["\'f]")cdpr_pin\.', r"\1cdpr_pin_old.", text)
        if new != text:
            path.write_text(new, encoding="utf-8")
    (folder / "urdf").symlink_to(baseline / "urdf")


def solver_pass(solver, zetas, samples) -> float:
    """Median CPU time [us] of one warm-started solve (guess = previous sample), ``.ok`` read."""
    times = []
    for k in range(1, len(zetas)):
        t0 = CLOCK()
        _ = solver.solve(zetas[k - 1], **samples[k]).ok
        times.append(CLOCK() - t0)
    return 1e6 * statistics.median(times)


def series_pass(series, robot, zetas, m) -> float:
    """CPU time [us] per sample of one series call."""
    t0 = CLOCK()
    series(robot, zetas[0], **m)
    return 1e6 * (CLOCK() - t0) / len(zetas)


def paired(old, new, passes: int) -> dict:
    """Medians of old, new and of the per-pair ratios (and their range) over ``passes``."""
    old(), new()  # warm up both
    pairs = [(old(), new()) for _ in range(passes)]
    ratios = [b / a for a, b in pairs]
    return {"old": statistics.median(a for a, _ in pairs),
            "new": statistics.median(b for _, b in pairs),
            "ratio": statistics.median(ratios), "min": min(ratios), "max": max(ratios)}  # fmt: skip


def run(passes: int) -> dict:
    import cdpr_pin
    from cdpr_pin.dk.batch import direct_kinematics_series
    from cdpr_pin.dk.solver import DKSolver

    old_dk = importlib.import_module("cdpr_pin_old.dk")
    old_loader = importlib.import_module("cdpr_pin_old.loader")
    old_series = importlib.import_module("cdpr_pin_old.dk_batch").direct_kinematics_series
    out = {}
    for name, sensors in CASES:
        robot, robot_old = cdpr_pin.embedded_robot(name), old_loader.embedded_robot(name)
        zetas = trajectory(robot)
        m = measurements(robot, zetas, sensors)
        samples = [{key: arr[k] for key, arr in m.items()} for k in range(len(zetas))]
        new = DKSolver(robot, sensors=(*sensors, "roll_pitch"))
        old = old_dk.DKSolver(robot_old, sensors=(*sensors, "roll_pitch"))
        case = f"{name} {'+'.join(sensors)}+rp"
        out[case] = {
            "solver_us": paired(partial(solver_pass, old, zetas, samples),
                                partial(solver_pass, new, zetas, samples), passes),
            "series_us_per_sample": paired(
                partial(series_pass, old_series, robot_old, zetas, m),
                partial(series_pass, direct_kinematics_series, robot, zetas, m), passes),
        }  # fmt: skip
        sys.stderr.write(f"{case}: {out[case]['solver_us']['ratio']:.2f}\n")
    return out


def report(p: dict) -> str:
    L = ["# Benchmark: dk_paired (direct kinematics, old vs new in one process)", "",
         f"Machine: {p['machine']}; old = {p['baseline']} (imported as cdpr_pin_old); "
         f"{p['passes']} alternating pass pairs; CPU time; CDPR_PIN_NUMBA="
         f"{p['numba_env']!r}.", "",
         "| case | item | old | new | new / old (median of pairs) | range |",
         "|---|---|---|---|---|---|"]  # fmt: skip
    for case, items in p["cases"].items():
        for key, label in (("solver_us", "solver [us]"),
                           ("series_us_per_sample", "series [us/sample]")):  # fmt: skip
            r = items[key]
            L.append(f"| {case} | {label} | {r['old']:.1f} | {r['new']:.1f} | "
                     f"{r['ratio']:.2f} | {r['min']:.2f}-{r['max']:.2f} |")  # fmt: skip
    return "\n".join(L) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--baseline", type=Path, required=True, help="checkout of d9e0cb2")
    parser.add_argument("--passes", type=int, default=9)
    parser.add_argument("--name", default="dk_paired_python")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        old_package(args.baseline.resolve(), Path(tmp))
        sys.path.insert(0, tmp)
        cases = run(args.passes)
    payload = {"benchmark": "dk_paired", "machine": machine(), "baseline": str(args.baseline),
               "passes": args.passes, "numba_env": os.environ.get("CDPR_PIN_NUMBA"),
               "cases": cases}  # fmt: skip
    write_text_report(args.name, payload, report(payload))


if __name__ == "__main__":
    main()
