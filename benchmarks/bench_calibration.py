"""Benchmark: self-calibration of Config D (2,200 samples) against a SciPy baseline.

Same problem (the default improved formulation for the log's columns, final weights, same
data-only initial guess), solved by

* ``cdpr_pin.calibration.calibrate`` (Schur-complement LM, analytic sparse Jacobian);
* SciPy ``least_squares(method="trf", jac="2-point", jac_sparsity=...)`` (finite-difference
  sparse Jacobian), the baseline;
* SciPy TRF with our analytic sparse Jacobian (for reference).

Writes benchmarks/results/calibration.json and .md. Usage:
``python benchmarks/bench_calibration.py [--config D] [--seed 0] [--max-nfev 200]``.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

import cdpr_pin
from cdpr_pin.calibration import build, calibrate, formulation_for
from cdpr_pin.calibration.guess import initial_guess
from cdpr_pin.calibration.improved import best_method
from cdpr_pin.calibration.problem import unpack
from cdpr_pin.experiments.runner import run_experiment

OUT = Path(__file__).resolve().parent / "results"


def scipy_solve(res, layout, data, x0, jac, max_nfev, l0_true):
    kwargs = dict(method="trf", x_scale="jac", ftol=1e-10, xtol=1e-10, gtol=1e-10)
    if jac == "2-point":
        kwargs["jac_sparsity"] = res.jacobian(x0) != 0
    else:
        jac = res.jacobian
    t0 = time.perf_counter()
    out = least_squares(res.evaluate, x0, jac=jac, max_nfev=max_nfev, **kwargs)
    elapsed = time.perf_counter() - t0
    l0 = unpack(out.x, layout, data).l0
    return {
        "time_s": elapsed,
        "nfev": int(out.nfev),
        "njev": int(out.njev or 0),
        "converged": bool(out.status > 0),
        "cost": float(out.cost),
        "max_abs_l0_error_mm": float(1e3 * np.abs(l0 - l0_true).max()),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="D")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-nfev", type=int, default=200)
    args = ap.parse_args(argv)
    robot = cdpr_pin.thesis_robot()
    log, truth = run_experiment(robot, args.config, seed=args.seed)
    method = best_method(log)
    print(f"config {args.config}: {log.n_samples} samples, method {method}", file=sys.stderr)

    t0 = time.perf_counter()
    ours = calibrate(robot, log, method)
    t_ours = time.perf_counter() - t0
    l0_true = truth.initial_lengths
    results = {
        "config": args.config,
        "seed": args.seed,
        "n_samples": log.n_samples,
        "method": method,
        "n_unknowns": ours.n_unknowns,
        "n_equations": ours.n_equations,
        "machine": platform.processor() or platform.machine(),
        "cdpr_pin": {
            "time_s": t_ours,
            "iterations": ours.iterations,
            "converged": ours.converged,
            "cost": ours.cost,
            "max_abs_l0_error_mm": float(1e3 * np.abs(ours.initial_lengths - l0_true).max()),
        },
    }
    form = formulation_for(method, log)
    data, layout, res = build(robot, log, form)
    x0 = initial_guess(robot, data, layout, form)
    print("SciPy TRF, analytic sparse Jacobian ...", file=sys.stderr)
    results["scipy_trf_analytic"] = scipy_solve(
        res, layout, data, x0, "analytic", args.max_nfev, l0_true
    )
    print("SciPy TRF, finite-difference sparse Jacobian (baseline) ...", file=sys.stderr)
    results["scipy_trf_2point"] = scipy_solve(
        res, layout, data, x0, "2-point", args.max_nfev, l0_true
    )
    results["speedup_vs_2point"] = results["scipy_trf_2point"]["time_s"] / t_ours
    results["speedup_vs_trf_analytic"] = results["scipy_trf_analytic"]["time_s"] / t_ours
    OUT.mkdir(exist_ok=True)
    (OUT / "calibration.json").write_text(json.dumps(results, indent=2))
    (OUT / "calibration.md").write_text(markdown(results))
    print(markdown(results))
    return 0


def markdown(r) -> str:
    rows = [
        ("cdpr_pin calibrate (Schur LM)", r["cdpr_pin"], r["cdpr_pin"]["iterations"]),
        ("SciPy TRF, analytic sparse J", r["scipy_trf_analytic"], r["scipy_trf_analytic"]["nfev"]),
        (
            "SciPy TRF, 2-point sparse J (baseline)",
            r["scipy_trf_2point"],
            r["scipy_trf_2point"]["nfev"],
        ),
    ]
    lines = [
        f"# Calibration benchmark: Config {r['config']} (seed {r['seed']})",
        "",
        f"{r['n_samples']} samples, method `{r['method']}`, {r['n_unknowns']} unknowns, "
        f"{r['n_equations']} equations. Command: `python benchmarks/bench_calibration.py`.",
        "",
        "| solver | time [s] | iterations / nfev | converged | final cost "
        "| max abs l0 error [mm] |",
        "|---|---|---|---|---|---|",
    ]
    for name, v, it in rows:
        err, cost = v["max_abs_l0_error_mm"], v["cost"]
        lines.append(
            f"| {name} | {v['time_s']:.2f} | {it} | {v['converged']} | {cost:.2f} | {err:.3f} |"
        )
    lines += [
        "",
        f"Speed-up vs the finite-difference baseline: {r['speedup_vs_2point']:.1f}x; "
        f"vs SciPy TRF with the analytic Jacobian: {r['speedup_vs_trf_analytic']:.1f}x.",
        "The SciPy runs stop on max_nfev (not converged); compare the final costs (same",
        "objective): a lower cost is the better least-squares solution, whatever its l0 error.",
    ]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
