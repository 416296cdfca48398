"""Inverse kinematics + Jacobians per pose: single pose (Pinocchio path) and batched
(closed forms), against a SciPy finite-difference Jacobian baseline measured in the same run.

Run: ``python benchmarks/bench_kinematics.py`` (writes results/kinematics.{json,md}).
"""

from __future__ import annotations

import numpy as np
from common import time_call, write_report
from scipy.optimize import approx_fprime

import cdpr_pin


def poses(robot, count, seed=0):
    rng = np.random.default_rng(seed)
    out = np.tile(robot.home_pose, (count, 1))
    out[:, :3] += rng.uniform([-0.4, -0.3, -0.3], [0.4, 0.3, 0.3], (count, 3))
    out[:, 3:] += rng.uniform(-0.2, 0.2, (count, 3))
    return out


def fd_baseline(robot, zeta):
    """IK plus the three Jacobians by SciPy forward differences (7 IK evaluations)."""

    def f(z):
        ik = robot.inverse_kinematics(z)
        return np.concatenate([ik.lengths, ik.swivel, ik.tangency])

    return f(zeta), approx_fprime(zeta, f, 1e-7)


def bench(robot_name: str, n_single=2000, n_batch=100_000):
    robot = cdpr_pin.embedded_robot(robot_name)
    Z = poses(robot, n_single)
    it = iter(np.tile(Z, (20, 1)))
    single = time_call(lambda: robot.kinematics(next(it)), repeat=7, number=n_single)
    it2 = iter(np.tile(Z, (20, 1)))
    base = time_call(lambda: fd_baseline(robot, next(it2)), repeat=3, number=n_single // 4)
    Zb = poses(robot, n_batch, seed=1)
    batch = time_call(lambda: robot.kinematics_batch(Zb), repeat=5)
    return {
        "robot": robot_name,
        "single_us": single["median_s"] * 1e6,
        "fd_baseline_us": base["median_s"] * 1e6,
        "ratio_vs_fd": base["median_s"] / single["median_s"],
        "batch_poses_per_s": n_batch / batch["median_s"],
        "batch_us_per_pose": batch["median_s"] / n_batch * 1e6,
        "batch_vs_single_loop": (single["median_s"] * n_batch) / batch["median_s"],
    }


def main():
    results = [bench(name) for name in cdpr_pin.embedded_names()]
    rows = [
        (
            r["robot"],
            f"{r['single_us']:.1f}",
            f"{r['fd_baseline_us']:.1f}",
            f"{r['ratio_vs_fd']:.1f}x",
            f"{r['batch_poses_per_s']:,.0f}",
            f"{r['batch_vs_single_loop']:.0f}x",
        )
        for r in results
    ]
    header = (
        "robot",
        "single IK+J [us]",
        "SciPy FD baseline [us]",
        "speed-up",
        "batch [poses/s]",
        "batch vs single loop",
    )
    write_report(
        "kinematics",
        {"results": results, "targets": {"single_us": 50, "batch_poses_per_s": 100_000}},
        rows,
        header,
    )


if __name__ == "__main__":
    main()
