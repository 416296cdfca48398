"""Static workspace of the thesis robot (10,000 points): vectorized Newton (analytic
Jacobians, all points at once) against SciPy solving the same points one by one with
finite-difference Jacobians (``scipy.optimize.fsolve``, measured on a subsample and
extrapolated), plus the per-point :func:`inverse_geometrico_static` time, and a 1e6-point
workspace (100 x 100 x 100 x 1) with its CPU time and peak traced memory (numpy arrays,
``tracemalloc``; targets 30 s and 300 MB).

Run: ``python benchmarks/bench_statics.py`` (writes results/statics.{json,md}).
"""

from __future__ import annotations

import sys
import time
import tracemalloc

import numpy as np
from common import time_call, write_report
from scipy.optimize import fsolve

import cdpr_pin
from cdpr_pin.reporting import progress
from cdpr_pin.statics import inverse as inv
from cdpr_pin.statics import inverse_geometrico_static, static_workspace, workspace_grid, wrench


def scipy_point(robot, controlled):
    """fsolve on the six equilibrium equations, forward-difference Jacobian (baseline)."""
    c = controlled[None]
    x0 = inv.default_guess(robot, c)[0]

    def F(x):
        zeta = inv.assemble_poses(robot, c, x[None, :2])
        return wrench.residual(wrench.pose_terms(robot, zeta), x[None, 2:])[0]

    x, info, ier, _ = fsolve(F, x0, full_output=True, xtol=1e-12)
    return x, ier == 1, np.linalg.norm(info["fvec"])


def large_workspace(robot, side: int = 100) -> dict:
    """CPU / wall time and peak traced memory of a side^3-point static workspace."""
    grid = workspace_grid(robot, shape=(side, side, side, 1))
    tracemalloc.start()
    c0, t0 = time.process_time(), time.perf_counter()
    ws = static_workspace(robot, grid)
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return {"points": len(grid), "cpu_s": cpu, "wall_s": wall, "peak_mb": peak / 1e6,
            "feasible": int(ws.feasible.sum())}  # fmt: skip


def main(n_baseline: int = 300) -> None:
    robot = cdpr_pin.thesis_robot()
    grid = workspace_grid(robot)  # default box, 25 x 20 x 20 x 1 = 10,000 points
    ws = static_workspace(robot, grid, progress=progress)
    vec = time_call(lambda: static_workspace(robot, grid), repeat=3)

    rng = np.random.default_rng(0)
    sub = rng.choice(len(grid), n_baseline, replace=False)
    t0 = time.perf_counter()
    base = [scipy_point(robot, grid[k]) for k in sub]
    t_base = (time.perf_counter() - t0) / n_baseline
    sys.stderr.write(f"baseline: {n_baseline} points in {t_base * n_baseline:.2f} s\n")
    ok = np.array([b[1] for b in base])
    x_base = np.array([b[0] for b in base])
    diff = np.abs(x_base[ok, :2] - ws.zeta[sub][ok][:, list(robot.free)]).max()

    it = iter(np.tile(grid[sub], (10, 1)))
    single = time_call(lambda: inverse_geometrico_static(robot, next(it)), repeat=3, number=100)

    big = large_workspace(robot)
    t_vec = vec["median_s"]
    t_base_total = t_base * len(grid)
    payload = {
        "robot": "thesis",
        "grid_points": len(grid),
        "feasible_points": int(ws.feasible.sum()),
        "converged_points": int(ws.converged.sum()),
        "vectorized_s": t_vec,
        "baseline_per_point_s": t_base,
        "baseline_points_measured": n_baseline,
        "baseline_extrapolated_s": t_base_total,
        "baseline_converged_fraction": float(ok.mean()),
        "speedup_vs_baseline": t_base_total / t_vec,
        "max_free_coordinate_difference_rad": float(diff),
        "per_point_inverse_geometrico_static_s": single["median_s"],
        "per_point_speedup_vs_baseline": t_base / single["median_s"],
        "workspace_1e6": big,
    }
    rows = [
        ("static_workspace, 10,000 points (vectorized Newton)", f"{t_vec:.3f} s", "1"),
        (
            f"fsolve + FD Jacobian, per point x 10,000 (from {n_baseline})",
            f"{t_base_total:.2f} s",
            f"{t_base_total / t_vec:.1f}",
        ),
        ("inverse_geometrico_static, one point", f"{single['median_s'] * 1e3:.2f} ms", "-"),
        ("fsolve + FD Jacobian, one point", f"{t_base * 1e3:.2f} ms", "-"),
        ("feasible points (tau in [1 N, inf), stable)", f"{int(ws.feasible.sum())}", "-"),
        ("max |zeta_f difference| vectorized vs fsolve", f"{diff:.1e} rad", "-"),
        (
            f"static_workspace, {big['points']:,} points: CPU / wall, peak traced memory",
            f"{big['cpu_s']:.1f} s / {big['wall_s']:.1f} s, {big['peak_mb']:.0f} MB",
            "-",
        ),
    ]
    write_report("statics", payload, rows, ("case", "time / value", "baseline / vectorized"))


if __name__ == "__main__":
    main()
