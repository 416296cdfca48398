"""Direct kinematics on the full IRMA4U FreeMotion02 log (4,933 rows, real data, issue 16)
against its Vicon poses: lengths + swivel + roll/pitch (fixed and weighted roll/pitch, default
and measured noise) and lengths + roll/pitch alone (branch check).

Run: ``python benchmarks/bench_dk_real.py [DATA_DIR]`` (default ../shared/data/irma4u_freemotion02
next to the repository; writes results/dk_real.{json,md}).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from common import write_report

import cdpr_pin
from cdpr_pin.dk import direct_kinematics_series
from cdpr_pin.kinematics.orientation import get as get_orientation

_ROOT = Path(__file__).resolve().parents[1]  # the repository; shared/ lies beside it
DEFAULT = next(
    (p / "shared/data/irma4u_freemotion02" for p in (_ROOT.parent, _ROOT.parent.parent)
     if (p / "shared/data/irma4u_freemotion02").is_dir()),
    _ROOT.parent / "shared/data/irma4u_freemotion02",
)  # fmt: skip
MEASURED = {"lengths": 0.7e-3, "swivel": np.radians(0.16), "roll_pitch": np.radians(0.4)}
CASES = [
    ("lengths+swivel+rp, fixed, default sd", ("lengths", "swivel"), "fixed", None),
    ("lengths+swivel+rp, weighted, measured sd", ("lengths", "swivel"), "weighted", MEASURED),
    ("lengths+rp, fixed, default sd", ("lengths",), "fixed", None),
]


def load(folder: Path):
    data = np.loadtxt(folder / "freemotion02.csv", delimiter=",", comments="#", skiprows=9)
    truth = np.load(folder / "freemotion02_vicon.npz")["zeta"]
    robot = cdpr_pin.load_grab_json(folder / "robot.json", far_side_wrap=True)  # as calibrated
    meas = {"swivel": data[:, 2:6], "lengths": data[:, 6:10], "roll_pitch": data[:, 10:12]}
    return robot, data[:, 1].astype(int), meas, truth


def errors(zeta_rpy, truth):
    rpy = get_orientation("rpy")
    pos = 1e3 * np.linalg.norm(zeta_rpy[:, :3] - truth[:, :3], axis=1)
    M = np.swapaxes(rpy.matrix(zeta_rpy[:, 3:]), 1, 2) @ rpy.matrix(truth[:, 3:])
    angle = np.degrees(np.arccos(np.clip(0.5 * (np.einsum("nii->n", M) - 1.0), -1.0, 1.0)))
    yaw = np.degrees(np.abs((zeta_rpy[:, 5] - truth[:, 5] + np.pi) % (2 * np.pi) - np.pi))
    return pos, angle, yaw


def main():
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT
    robot, segment, meas, truth = load(folder)
    results, rows = [], []
    for name, sensors, mode, weights in CASES:
        kw = {k: meas[k] for k in (*sensors, "roll_pitch")}
        t0 = time.perf_counter()
        res = direct_kinematics_series(
            robot, truth[0], **kw, weights=weights, roll_pitch_mode=mode, segment=segment
        )
        elapsed = time.perf_counter() - t0
        pos, angle, yaw = errors(res.zeta_rpy, truth)
        reasons = {}
        for why in res.failures.values():
            key = why.split(":")[0]
            reasons[key] = reasons.get(key, 0) + 1
        r = {
            "case": name,
            "rows": len(pos),
            "ok": int(res.ok.sum()),
            "not_converged": int((~res.converged).sum()),
            "median_position_mm": float(np.median(pos)),
            "median_angle_deg": float(np.median(angle)),
            "p95_position_mm": float(np.percentile(pos, 95)),
            "yaw_plus_180_rows": int(np.count_nonzero(yaw > 135)),
            "ok_and_yaw_plus_180": int(np.count_nonzero(res.ok & (yaw > 135))),
            "median_iterations": float(np.median(res.iterations)),
            "seconds": elapsed,
            "reasons": reasons,
        }
        results.append(r)
        rows.append((
            name, r["ok"], r["not_converged"], f"{r['median_position_mm']:.2f}",
            f"{r['median_angle_deg']:.2f}", f"{r['p95_position_mm']:.1f}", r["yaw_plus_180_rows"],
            r["ok_and_yaw_plus_180"], f"{r['seconds']:.1f}",
        ))  # fmt: skip
    header = ("case", "ok", "not converged", "median pos [mm]", "median angle [deg]",
              "p95 pos [mm]", "yaw+180 rows", "ok on yaw+180", "time [s]")  # fmt: skip
    targets = {"median_position_mm": 1.5, "median_angle_deg": 0.6, "reference": [1.84, 0.81]}
    write_report("dk_real", {"data": str(folder), "results": results, "targets": targets}, rows,
                 header)  # fmt: skip


if __name__ == "__main__":
    main()
