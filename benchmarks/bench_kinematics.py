"""Inverse kinematics + Jacobians: single pose (``robot.kinematics``, the scalar kernel) and
batched (``robot.kinematics_batch``, component-wise closed forms), each next to floors measured
in the same run:

- single pose: Pinocchio forward kinematics + the n anchor frame Jacobians (C++, what the
  cable formulas build on), and a SciPy forward-difference Jacobian of the IK (7 IK calls);
- batch: a plain numpy-vectorized implementation of the same outputs (lengths, swivel and
  tangency angles and their three proper Jacobians, no validation, no result objects),
  written here independently of the package.

Times are CPU times (``time.process_time``, min over repeats: the machine is shared).
Run: ``python benchmarks/bench_kinematics.py`` (writes results/kinematics.{json,md}).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from common import cpu_time, write_report
from scipy.optimize import approx_fprime

import cdpr_pin

BATCH_SIZES = (10_000, 100_000)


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


def pinocchio_floor(model, data, ids, q):
    """Pinocchio FK + the anchor frame Jacobians at a configuration q (no cable formulas)."""
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    return [pin.getFrameJacobian(model, data, i, pin.LOCAL_WORLD_ALIGNED) for i in ids]


def numpy_floor(robot, Z):
    """Plain vectorized numpy: lengths, swivel, tangency and J_l, J_sigma, J_psi (N, n, 6)
    for an RPY robot (D = blockdiag(I, H_rpy)), straight from Eqs. 2.10-2.53."""
    pul = robot.pulleys
    phi, th, ps = Z[:, 3], Z[:, 4], Z[:, 5]
    cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(th), np.sin(th)
    cp, sp = np.cos(ps), np.sin(ps)
    R = np.empty((len(Z), 3, 3))
    R[:, 0] = np.stack([cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf], 1)
    R[:, 1] = np.stack([sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf], 1)
    R[:, 2] = np.stack([-st, ct * sf, ct * cf], 1)
    a = np.einsum("Nij,nj->Nni", R, robot.p_PA)  # a' (N, n, 3)
    varrho = a + Z[:, None, :3] - pul.p_WD
    loc = np.einsum("Nni,nij->Nnj", varrho, pul.R_WD)
    r = pul.radius
    vu = np.hypot(loc[..., 0], loc[..., 1])
    sigma = np.arctan2(loc[..., 1], loc[..., 0])
    e = vu - r
    dist = np.hypot(e, loc[..., 2])
    rho = np.sqrt(dist**2 - r**2)
    psi = np.arctan2(loc[..., 2], e) + np.arccos(r / dist)
    length = r * (np.pi - psi) + rho
    cs, ss = loc[..., 0] / vu, loc[..., 1] / vu
    u = cs[..., None] * pul.R_WD[:, :, 0] + ss[..., None] * pul.R_WD[:, :, 1]
    w = cs[..., None] * pul.R_WD[:, :, 1] - ss[..., None] * pul.R_WD[:, :, 0]
    k = pul.R_WD[:, :, 2]
    n = np.cos(psi)[..., None] * u + np.sin(psi)[..., None] * k
    t = np.sin(psi)[..., None] * u - np.cos(psi)[..., None] * k
    H = np.zeros((len(Z), 3, 3))
    H[:, 0, 0], H[:, 1, 0], H[:, 2, 0] = cp * ct, sp * ct, -st
    H[:, 0, 1], H[:, 1, 1], H[:, 2, 2] = -sp, cp, 1.0
    out = []
    for v in (t, w / vu[..., None], n / rho[..., None]):
        J = np.empty((*v.shape[:-1], 6))
        J[..., :3] = v
        J[..., 3:] = np.einsum("Nni,Nij->Nnj", np.cross(a, v), H)
        out.append(J)
    return length, sigma, psi, out


def bench(robot_name: str, n_single=2000):
    robot = cdpr_pin.embedded_robot(robot_name)
    Z = poses(robot, n_single)
    it = iter(np.tile(Z, (40, 1)))
    single = cpu_time(lambda: robot.kinematics(next(it)), repeat=7, number=n_single)
    plat = robot.platform
    it_p = iter(np.tile([robot.configuration(z) for z in Z], (40, 1)))
    pin_floor = cpu_time(
        lambda: pinocchio_floor(plat.model, plat.data, plat.anchor_ids, next(it_p)),
        repeat=7,
        number=n_single,
    )
    it2 = iter(np.tile(Z, (10, 1)))
    base = cpu_time(lambda: fd_baseline(robot, next(it2)), repeat=3, number=n_single // 4)
    out = {
        "robot": robot_name,
        "single_us": single * 1e6,
        "pinocchio_floor_us": pin_floor * 1e6,
        "single_vs_pinocchio_floor": single / pin_floor,
        "fd_baseline_us": base * 1e6,
        "ratio_vs_fd": base / single,
    }
    for size in BATCH_SIZES:
        Zb = poses(robot, size, seed=1)
        t_pkg = cpu_time(lambda Zb=Zb: robot.kinematics_batch(Zb), repeat=5)
        t_floor = cpu_time(lambda Zb=Zb: numpy_floor(robot, Zb), repeat=5)
        out[f"batch_{size}_poses_per_s"] = size / t_pkg
        out[f"batch_{size}_floor_poses_per_s"] = size / t_floor
        out[f"batch_{size}_vs_floor"] = t_pkg / t_floor
    ik, jac = robot.kinematics_batch(Zb[:1000])
    length, sigma, psi, (J_l, J_s, J_p) = numpy_floor(robot, Zb[:1000])
    out["floor_max_difference"] = float(
        max(np.abs(length - ik.lengths).max(), np.abs(sigma - ik.swivel).max(),
            np.abs(psi - ik.tangency).max(), np.abs(J_l - jac.lengths).max(),
            np.abs(J_s - jac.swivel).max(), np.abs(J_p - jac.tangency).max())
    )  # fmt: skip
    return out


def main():
    results = [bench(name) for name in cdpr_pin.embedded_names()]
    rows = []
    for r in results:
        rows.append(
            (
                r["robot"],
                f"{r['single_us']:.1f}",
                f"{r['pinocchio_floor_us']:.1f} ({r['single_vs_pinocchio_floor']:.1f}x)",
                f"{r['fd_baseline_us']:.0f} ({r['ratio_vs_fd']:.1f}x faster)",
                *(
                    f"{r[f'batch_{s}_poses_per_s']:,.0f} / {r[f'batch_{s}_floor_poses_per_s']:,.0f}"
                    f" ({r[f'batch_{s}_vs_floor']:.2f}x)"
                    for s in BATCH_SIZES
                ),
            )
        )
    header = (
        "robot",
        "single IK+J [us]",
        "Pinocchio FK + frame Jacobians [us] (ratio)",
        "SciPy FD [us]",
        *(f"batch {s:,} [poses/s]: package / numpy floor (ratio)" for s in BATCH_SIZES),
    )
    write_report(
        "kinematics",
        {
            "results": results,
            "timer": "CPU time (process_time), min over repeats",
            "targets": {"batch_poses_per_s": 700_000, "batch_vs_floor": 1.5},
        },
        rows,
        header,
    )


if __name__ == "__main__":
    main()
