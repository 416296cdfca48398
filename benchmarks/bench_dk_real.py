"""Direct kinematics on the full IRMA4U FreeMotion02 log (4,933 rows, real data, issue 16)
against its Vicon poses: per sample, lengths + swivel + roll/pitch (fixed and weighted
roll/pitch, default, measured and hardware noise) and lengths + roll/pitch alone (branch
check); smoothed over the whole log (:func:`cdpr_pin.dk.direct_kinematics_smooth`): as before
its automatic defaults (plain, and with every option by hand), with its defaults (tilt bias
and compliance chosen automatically, errors correlated in the uncertainty) with and without
the inclinometer's yaw as a drifting heading and the load cells, and the white-noise
uncertainty.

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
from cdpr_pin.dk import direct_kinematics_series, direct_kinematics_smooth
from cdpr_pin.dk.smoother import HARDWARE_STD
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
    ("lengths+swivel+rp, fixed, hardware sd", ("lengths", "swivel"), "fixed", HARDWARE_STD),
]
#: smoothed cases: (name, heading: the inclinometer yaw, tensions: the load cells, options).
#: "before": the options of the smoother before its defaults became automatic.
SMOOTHED = [
    ("before: smoothed, tilt off, no stretch, white sd", False, False,
     {"tilt_bias": "off", "compliance": "off", "uncertainty": "white", "noise": "fixed"}),
    ("before: + heading + stretch + tilt bias (options)", True, True,
     {"tilt_bias": "on", "compliance": "estimate", "uncertainty": "white", "noise": "fixed"}),
    ("defaults, lengths+swivel+rp+tau", False, True, {}),
    ("defaults + heading (cdpr dk --smooth on a log with yaw, tau_i)", True, True, {}),
    ("defaults + heading, no tau", True, False, {}),
    ("defaults + heading, white sd (uncertainty='white')", True, True, {"uncertainty": "white"}),
]  # fmt: skip


def load(folder: Path):
    data = np.loadtxt(folder / "freemotion02.csv", delimiter=",", comments="#", skiprows=9)
    truth = np.load(folder / "freemotion02_vicon.npz")["zeta"]
    robot = cdpr_pin.load_grab_json(folder / "robot.json", far_side_wrap=True)  # as calibrated
    meas = {"swivel": data[:, 2:6], "lengths": data[:, 6:10], "roll_pitch": data[:, 10:12]}
    return robot, data[:, 1].astype(int), meas, truth


def robot_signals(folder: Path) -> dict:
    """What the robot logs besides the CSV: times, load cells, inclinometer yaw (no truth)."""
    npz = np.load(folder / "freemotion02_vicon.npz")
    return {"t": npz["t"], "tau": npz["tau"], "yaw": npz["yaw_inclinometer_raw"],
            "vicon_compliance": npz["compliance"]}  # fmt: skip


def errors(zeta_rpy, truth):
    rpy = get_orientation("rpy")
    pos = 1e3 * np.linalg.norm(zeta_rpy[:, :3] - truth[:, :3], axis=1)
    M = np.swapaxes(rpy.matrix(zeta_rpy[:, 3:]), 1, 2) @ rpy.matrix(truth[:, 3:])
    angle = np.degrees(np.arccos(np.clip(0.5 * (np.einsum("nii->n", M) - 1.0), -1.0, 1.0)))
    yaw = np.degrees(np.abs((zeta_rpy[:, 5] - truth[:, 5] + np.pi) % (2 * np.pi) - np.pi))
    return pos, angle, yaw


def components(zeta_rpy, truth):
    """Per-coordinate errors (N, 6) [m, rad], angles wrapped."""
    e = zeta_rpy - truth
    e[:, 3:] = (e[:, 3:] + np.pi) % (2 * np.pi) - np.pi
    return e


def smoothed(robot, segment, meas, truth, sig):
    results, rows = [], []
    for name, heading, tensions, options in SMOOTHED:
        kw = dict(options)
        if heading:
            kw["heading"] = sig["yaw"]
        if tensions:
            kw["tensions"] = sig["tau"]
        t0 = time.process_time()
        res = direct_kinematics_smooth(robot, truth[0], **meas, t=sig["t"], segment=segment, **kw)
        cpu = time.process_time() - t0
        pos, angle, yaw = errors(res.zeta_rpy, truth)
        cover = np.mean(np.abs(components(res.zeta_rpy, truth)) <= 2 * res.std, axis=0)
        r = {
            "case": name, "options": options, "rows": len(pos), "ok": int(res.ok.sum()),
            "not_converged": int((~res.converged).sum()), "choices": dict(res.choices),
            "median_position_mm": float(np.median(pos)),
            "median_angle_deg": float(np.median(angle)), "median_yaw_deg": float(np.median(yaw)),
            "p95_position_mm": float(np.percentile(pos, 95)),
            "coverage_2sd": dict(zip(("x", "y", "z", "roll", "pitch", "yaw"), cover.tolist())),
            "coverage_2sd_position": float(np.mean(cover[:3])),
            "coverage_2sd_angle": float(np.mean(cover[3:])),
            "process_std": res.process_std.tolist(), "segments": len(res.restarts),
            "iterations": list(res.iterations), "cpu_seconds": cpu,
            "variance_inflation": None if res.variance_inflation is None
            else res.variance_inflation.tolist(),
            "compliance_estimated": None if res.compliance is None else res.compliance.tolist(),
            "compliance_vicon_fitted": sig["vicon_compliance"].tolist(),
        }  # fmt: skip
        results.append(r)
        rows.append((name, r["ok"], r["not_converged"], f"{r['median_position_mm']:.2f}",
                     f"{r['median_angle_deg']:.2f}", f"{r['median_yaw_deg']:.2f}",
                     f"{r['p95_position_mm']:.1f}", " ".join(f"{c:.2f}" for c in cover),
                     f"{r['coverage_2sd_position']:.2f} / {r['coverage_2sd_angle']:.2f}",
                     f"{cpu:.1f}"))  # fmt: skip
        print(name, r["median_position_mm"], r["median_angle_deg"], cover.round(2), res.choices,
              flush=True)  # fmt: skip
    return results, rows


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
        reasons: dict[str, int] = {}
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
            "median_yaw_deg": float(np.median(yaw)),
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
    sm_results, sm_rows = smoothed(robot, segment, meas, truth, robot_signals(folder))
    sm_header = ("smoothed case", "ok", "not converged", "median pos [mm]",
                 "median angle [deg]", "median yaw [deg]", "p95 pos [mm]",
                 "2-sd coverage x y z roll pitch yaw", "coverage position / angle",
                 "CPU [s]")  # fmt: skip
    payload = {"data": str(folder), "results": results, "smoothed": sm_results,
               "targets": targets}  # fmt: skip
    write_report("dk_real", payload, rows, header)
    append_table("dk_real", sm_rows, sm_header)


def append_table(name, rows, header):
    """A second table (the smoothed cases) appended to results/<name>.md."""
    from common import RESULTS

    lines = ["", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    with open(RESULTS / f"{name}.md", "a") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
