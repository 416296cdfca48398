"""Sensitivity map of 10,000 poses of the thesis robot (thesis Sec. 4.2.2): vectorized
``sensitivity_map`` against two baselines measured in the same run: the per-point loop of
``indices`` + ``max_errors`` (Pinocchio Jacobians) and a per-point SciPy loop with
finite-difference Jacobians of the inverse kinematics.

The poses are the equilibrium poses of the static workspace (``cdpr_pin.statics``) when that
module provides ``static_workspace``; otherwise a grid with roll = pitch = 0 (the cost of the
map does not depend on the tilt). The static-workspace time is reported separately.

Run: ``python benchmarks/bench_sensitivity.py`` (writes results/sensitivity.{json,md}).
"""

from __future__ import annotations

import time

import numpy as np
from common import time_call, write_report
from scipy.optimize import approx_fprime

import cdpr_pin
from cdpr_pin import sensitivity
from cdpr_pin.sensitivity.norms import norm_inf_2

N_POSES = 10_000
DL, DTILT = 0.02, np.radians(0.2)


def grid_poses(count):
    side = int(np.ceil(count ** (1 / 3)))
    x, y, z = np.meshgrid(
        np.linspace(-1.2, 1.2, side), np.linspace(-0.8, 0.8, side), np.linspace(-2.0, -0.4, side)
    )
    out = np.zeros((side**3, 6))
    out[:, 0], out[:, 1], out[:, 2] = x.ravel(), y.ravel(), z.ravel()
    return out[:count]


def equilibrium_poses(robot, count):
    """(poses, seconds of the static workspace or None, source)."""
    try:
        from cdpr_pin.statics import static_workspace, workspace_grid
    except ImportError:
        return grid_poses(count), None, "grid, roll = pitch = 0 (statics not available)"
    shape = (26, 22, 20, 1)  # statics default box, about 10,700 feasible points
    t0 = time.perf_counter()
    ws = static_workspace(robot, workspace_grid(robot, shape=shape))
    seconds = time.perf_counter() - t0
    zeta = np.asarray(ws.zeta)[np.asarray(ws.feasible, bool)]
    if len(zeta) < count:
        raise RuntimeError(f"only {len(zeta)} feasible points on the {shape} grid")
    source = f"static workspace, default box, {'x'.join(map(str, shape))} grid, first feasible"
    return zeta[:count], seconds, source


def point_loop(robot, zetas):
    for zeta in zetas:
        sensitivity.indices(robot, zeta)
        sensitivity.max_errors(robot, zeta, measurement_bound=DL, tilt_bound=DTILT)


def scipy_fd_point(robot, zeta):
    """Indices with a SciPy forward-difference Jacobian of the lengths (RPY robot)."""
    J = approx_fprime(zeta, lambda z: robot.inverse_kinematics(z).lengths, 1e-7)
    M = np.linalg.inv(J[:, [0, 1, 2, 5]])
    N = -M @ J[:, [3, 4]]
    return [norm_inf_2(M[:3]), norm_inf_2(M[3:]), norm_inf_2(N[:3]), norm_inf_2(N[3:])]


def main():
    robot = cdpr_pin.thesis_robot()
    zetas, ws_seconds, source = equilibrium_poses(robot, N_POSES)
    vec = time_call(
        lambda: sensitivity.sensitivity_map(robot, zetas, measurement_bound=DL, tilt_bound=DTILT),
        repeat=5,
    )
    loop = time_call(lambda: point_loop(robot, zetas), repeat=1)
    n_fd = 1000
    fd = time_call(lambda: [scipy_fd_point(robot, z) for z in zetas[:n_fd]], repeat=1)
    fd_total = fd["median_s"] * len(zetas) / n_fd
    smap = sensitivity.sensitivity_map(robot, zetas)
    check = sensitivity.indices(robot, zetas[123])
    assert abs(smap.position[123] - check.position) < 1e-9 * check.position
    payload = {
        "poses": len(zetas),
        "pose_source": source,
        "map_s": vec["median_s"],
        "point_loop_s": loop["median_s"],
        "scipy_fd_loop_s_extrapolated": fd_total,
        "scipy_fd_points_timed": n_fd,
        "speedup_vs_point_loop": loop["median_s"] / vec["median_s"],
        "speedup_vs_scipy_fd": fd_total / vec["median_s"],
        "static_workspace_s": ws_seconds,
        "under_10_s": vec["median_s"] + (ws_seconds or 0.0) < 10.0,
    }
    rows = [
        ("sensitivity_map (vectorized)", f"{vec['median_s'] * 1e3:.1f}", "1"),
        (
            "per-point loop (indices + max_errors)",
            f"{loop['median_s'] * 1e3:.1f}",
            f"{payload['speedup_vs_point_loop']:.1f}",
        ),
        (
            f"SciPy FD Jacobian loop (timed on {n_fd}, scaled)",
            f"{fd_total * 1e3:.1f}",
            f"{payload['speedup_vs_scipy_fd']:.1f}",
        ),
    ]
    if ws_seconds is not None:
        rows.append(
            ("static workspace (statics, not part of the map)", f"{ws_seconds * 1e3:.1f}", "-")
        )
    write_report(
        "sensitivity",
        payload,
        rows,
        (f"{len(zetas)} poses of the thesis robot ({source})", "time [ms]", "map is x faster"),
    )


if __name__ == "__main__":
    main()
