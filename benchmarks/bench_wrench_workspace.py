"""Wrench-feasible workspace of the 6- and 8-cable embedded robots (15,309-pose grids around
home): the vectorized hyperplane test against the brute force of one HiGHS LP per pose and
wrench vertex (measured on every 100th pose and extrapolated), and whether they agree.

Run: ``python benchmarks/bench_wrench_workspace.py`` (writes results/wrench_workspace.{json,md}).
"""

from __future__ import annotations

import time

import numpy as np
from common import time_call, write_report

import cdpr_pin
from cdpr_pin.statics import wrench_workspace as W

#: robot -> (position half-widths [m], angle half-width [rad], force, moment, tension limits)
CASES = {
    "ipanema8": ((1.8, 1.3, 0.9), 0.1, (20.0,) * 3, (2.0,) * 3, (1.0, 720.0)),
    "robocrane6": ((2.0, 2.0, 1.4), 0.3, (1.0,) * 3, (0.2,) * 3, None),
}
SHAPE = (9, 9, 7, 3, 3, 3)


def main(stride: int = 100) -> None:
    rows, payload = [], {"shape": SHAPE, "stride": stride, "cases": {}}
    for name, (span, angle, force, moment, limits) in CASES.items():
        robot = cdpr_pin.embedded_robot(name)
        half = np.r_[span, angle, angle, angle]
        grid = W.pose_grid(np.column_stack([robot.home_pose - half, robot.home_pose + half]), SHAPE)
        wrenches = W.box_wrenches(force, moment)
        ws = W.wrench_feasible(robot, grid, wrenches, limits)
        vec = time_call(lambda: W.wrench_feasible(robot, grid, wrenches, limits), repeat=3)  # noqa: B023
        sub = grid[::stride]
        t0 = time.perf_counter()
        brute = W.wrench_feasible_bruteforce(robot, sub, wrenches, limits)
        per_pose_lp = (time.perf_counter() - t0) / len(sub)
        per_pose = vec["median_s"] / len(grid)
        agree = bool(np.array_equal(brute, ws.feasible[::stride]))
        payload["cases"][name] = {
            "poses": len(grid),
            "feasible": int(ws.feasible.sum()),
            "vertices": len(wrenches),
            "tension_limits": list(ws.tension_limits),
            "hyperplane_s_per_pose": per_pose,
            "lp_s_per_pose": per_pose_lp,
            "ratio": per_pose_lp / per_pose,
            "agree_on_subsample": agree,
        }
        rows.append(
            (
                name,
                len(grid),
                int(ws.feasible.sum()),
                f"{1e3 * per_pose:.3f}",
                f"{1e3 * per_pose_lp:.1f}",
                f"{per_pose_lp / per_pose:.0f}",
                agree,
            )
        )
    header = (
        "robot",
        "poses",
        "feasible",
        "hyperplane [ms/pose]",
        "LP [ms/pose]",
        "ratio",
        "agree",
    )
    write_report("wrench_workspace", payload, rows, header)


if __name__ == "__main__":
    main()
