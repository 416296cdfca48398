"""Issue 16: the default calibration on the real IRMA4U FreeMotion02 log, against Vicon.

Data: ``$CDPR_REAL_DATA`` (default ``/work/shared/data/irma4u_freemotion02``, see its README):
``robot.json`` (Bologna JSON), ``freemotion02.csv`` (Vicon-aligned signals) and
``freemotion02_vicon.npz`` (raw increments, Vicon truth, fitted offsets and mount). One
segment (the winches hold the lengths), 4,933 rows at 100 Hz, six hand-swung episodes.

Variants (all from the RAW increments, defaults only unless said):

* ``incremental``: ``dsigma_i`` = raw swivel increments, roll/pitch with the fitted mount
  removed, load cells (compliance estimated);
* ``absolute``: absolute swivel angles (the Vicon-fitted offsets added), otherwise the same;
* ``incremental, raw inclinometer``: roll/pitch rotated back to the sensor frame and delayed
  by the fitted 10.3 ms lag, i.e. what the robot logs; the mount (3 angles) and the lag
  estimated (``SensorModel(estimate_mount=3, estimate_lag=True)``);
* ``absolute, raw inclinometer, mount not modelled``: the same log with the defaults (the
  1.9 deg mount and the lag unmodelled): does the consistency check notice?
* ``... + episode blocks``: the jackknife over the six swing episodes
  (``CalibrationOptions(blocks=episodes)``) instead of the default 5 s time blocks;
* ``absolute + tape``: one extra length reference (cable 1 to 0.5 mm, the Vicon value) as
  a prior on l0 (``CalibrationOptions(length_references=...)``);
* ``incremental, compliance off``: the stretch term switched off (``compliance=False``);
* ``absolute, rows 0::8`` and ``rows 4::8``: two interleaved halves of the 25 Hz rows: the
  scatter of the weak direction between two nearly identical logs.

Reference l0: the Vicon-fitted ``L_offset + dl_raw[0]`` (README: a few mm of disagreement
is the limit of this truth). Writes analysis/results/calibration_real.{json,md}. Usage:
``python analysis/calibration_real.py [--rows K]`` (every K-th row; default 1).
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings
from pathlib import Path

import numpy as np

import cdpr_pin
from cdpr_pin.calibration import CalibrationOptions, SensorModel, calibrate
from cdpr_pin.calibration.measurement import tilt_angles, tilt_from_roll_pitch
from cdpr_pin.experiments.logs import MeasurementLog

DATA = Path(os.environ.get("CDPR_REAL_DATA", "/work/shared/data/irma4u_freemotion02"))
OUT = Path(__file__).resolve().parent / "results"
EPISODE_CUTS = (12.0, 19.5, 28.2, 40.5, 44.0)  # [s], data README


def _csv():
    lines = [x for x in open(DATA / "freemotion02.csv") if not x.startswith("#")]
    return np.genfromtxt(lines, delimiter=",", names=True)


def load(swivel: str, inclinometer: str, step: int = 1, start: int = 0):
    """(MeasurementLog, reference l0 [m], episode labels) of one variant (rows start::step)."""
    d, c = np.load(DATA / "freemotion02_vicon.npz"), _csv()
    t = d["t"]
    rp = np.column_stack([c["roll"], c["pitch"]])
    if inclinometer == "raw":
        g_sensor = tilt_from_roll_pitch(rp) @ d["R_platform_inclinometer"]  # R_PI^T g_P
        lag = float(d["dt_enc"] - d["dt_inc"])
        rp = np.column_stack([np.interp(t - lag, t, v) for v in tilt_angles(g_sensor).T])
    sw = d["dsigma_raw"] - d["dsigma_raw"][0]
    kw = {"swivel_increments": sw} if swivel == "incremental" else {
        "swivel": d["sigma_offset"] + d["dsigma_raw"]}  # fmt: skip
    rows = np.arange(start, len(t), step)
    log = MeasurementLog(t=t[rows], segment=np.zeros(len(rows), dtype=int), roll_pitch=rp[rows],
                         tensions=d["tau"][rows], source=f"freemotion02/{swivel}/{inclinometer}",
                         **{k: v[rows] for k, v in kw.items()})  # fmt: skip
    return log, d["L_offset"] + d["dl_raw"][0], np.searchsorted(EPISODE_CUTS, t[rows])


def run(robot, name, swivel, inclinometer, step, sensors=None, options=None, start=0) -> dict:
    log, ref, _ = load(swivel, inclinometer, step, start)
    t0, c0 = time.perf_counter(), time.process_time()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = calibrate(robot, log, sensors=sensors, options=options)
    err = res.initial_lengths - ref
    weak = res.observability.weakest(1)
    out = {
        "variant": name, "rows": log.n_samples, "wall_s": time.perf_counter() - t0,
        "cpu_s": time.process_time() - c0,
        "converged": res.converged, "ok": res.ok, "status": res.status,
        "iterations": res.iterations, "error_mm": 1e3 * err, "std_mm": 1e3 * res.std,
        "covered_2sd": bool(np.all(np.abs(err) <= 2 * res.std)),
        "max_error_mm": float(1e3 * np.abs(err).max()),
        "std_variants_mm": {k: 1e3 * v for k, v in res.std_variants.items()},
        "n_eff": res.n_eff, "blocks": f"{res.blocks} {res.block_kind}",
        "noise": {c.name: (c.sd, c.estimated) for c in res.noise},
        "nuisances": {k: e.display() for k, e in res.nuisances.items()},
        "weakest": weak, "warnings": [str(w.message)[:200] for w in caught],
    }  # fmt: skip
    print(f"{name}: max err {out['max_error_mm']:.1f} mm, sd {np.round(out['std_mm'], 1)}, "
          f"covered {out['covered_2sd']}, {res.status[:100]}, {out['cpu_s']:.0f} s")  # fmt: skip
    return out


def tension_information(robot) -> dict:
    """Can the load cells see the weak direction? The equilibrium residual
    ``W(zeta, tau)`` at the Vicon poses (diagnosis only; nothing here enters an estimator):
    its mean near rest (speed < 5 cm/s), its rms during the swings, and how much a common
    1 mm x-shift of every pose (the weak direction) changes it."""
    from scipy.signal import savgol_filter

    from cdpr_pin.statics import wrench

    d = np.load(DATA / "freemotion02_vicon.npz")
    zeta, tau = d["zeta"], d["tau"]
    speed = np.linalg.norm(savgol_filter(zeta[:, :3], 21, 3, deriv=1, delta=0.01, axis=0), axis=1)
    W = wrench.residual_at(robot, zeta, tau)
    shifted = zeta + np.array([1e-3, 0, 0, 0, 0, 0])
    dW = wrench.residual_at(robot, shifted, tau) - W
    rest = speed < 0.05
    out = {"rest_rows": int(rest.sum()), "rest_mean_N_Nm": W[rest].mean(0),
           "rest_sd_N_Nm": W[rest].std(0), "rms_N_Nm": np.sqrt(np.mean(W**2, axis=0)),
           "per_mm_x_shift_N_Nm": dW.mean(0)}  # fmt: skip
    print("tension information:", {k: np.round(v, 3) for k, v in out.items()})
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1, help="use every K-th row")
    args = ap.parse_args(argv)
    robot = cdpr_pin.load_grab_json(DATA / "robot.json")
    _, ref, episodes = load("absolute", "corrected", args.rows)
    mount = SensorModel(estimate_mount=3, estimate_lag=True)
    runs = [
        run(robot, "incremental", "incremental", "corrected", args.rows),
        run(robot, "absolute", "absolute", "corrected", args.rows),
        run(robot, "incremental, raw inclinometer (mount + lag estimated)", "incremental",
            "raw", args.rows, sensors=mount),
        run(robot, "absolute, raw inclinometer (mount + lag estimated)", "absolute", "raw",
            args.rows, sensors=mount),
        run(robot, "absolute, raw inclinometer, mount not modelled (defaults)", "absolute", "raw",
            args.rows),
        run(robot, "incremental + episode blocks", "incremental", "corrected", args.rows,
            options=CalibrationOptions(blocks=episodes)),
        run(robot, "absolute + episode blocks", "absolute", "corrected", args.rows,
            options=CalibrationOptions(blocks=episodes)),
        run(robot, "absolute + tape (cable 1, 0.5 mm)", "absolute", "corrected", args.rows,
            options=CalibrationOptions(length_references={0: (float(ref[0]), 5e-4)})),
        run(robot, "incremental, compliance off", "incremental", "corrected", args.rows,
            options=CalibrationOptions(compliance=False)),
        run(robot, "absolute, rows 0::8 (scatter)", "absolute", "corrected", 8 * args.rows),
        run(robot, "absolute, rows 4::8 (scatter)", "absolute", "corrected", 8 * args.rows,
            start=4 * args.rows),
    ]  # fmt: skip
    OUT.mkdir(exist_ok=True)
    payload = {"reference_l0_m": ref, "rows_step": args.rows, "runs": runs,
               "tension_information": tension_information(robot)}  # fmt: skip
    (OUT / "calibration_real.json").write_text(
        json.dumps(payload, indent=2, default=lambda o: np.asarray(o).tolist()) + "\n"
    )
    lines = ["| variant | converged | ok | l0 error [mm] | worst [mm] | reported sd [mm] | "
             "2 sd covers | CPU [s] |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in runs:
        lines.append(f"| {r['variant']} | {r['converged']} | {r['ok']} | "
                     f"{', '.join(f'{e:+.1f}' for e in r['error_mm'])} | "
                     f"{r['max_error_mm']:.1f} | "
                     f"{', '.join(f'{s:.1f}' for s in r['std_mm'])} | {r['covered_2sd']} | "
                     f"{r['cpu_s']:.0f} |")  # fmt: skip
    ti = payload["tension_information"]
    lines += ["", "Load cells against the weak direction (Vicon poses, diagnosis only): "
              f"equilibrium residual near rest ({ti['rest_rows']} rows) "
              f"{np.round(ti['rest_mean_N_Nm'], 1).tolist()} N, N m; rms over the log "
              f"{np.round(ti['rms_N_Nm'], 1).tolist()}; a 1 mm x-shift of every pose changes "
              f"it by {np.round(ti['per_mm_x_shift_N_Nm'], 3).tolist()}."]  # fmt: skip
    lines += ["", "Weakest direction and status per run:", ""]
    lines += [f"- {r['variant']}: {'; '.join(r['weakest'])}; status: {r['status'][:300]}"
              for r in runs]  # fmt: skip
    (OUT / "calibration_real.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
