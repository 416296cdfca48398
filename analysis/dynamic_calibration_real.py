"""ml_dynamic on the real IRMA4U free-swing log FreeMotion02 (platform swung by hand).

1. Is it free motion? The external wrench from the Vicon poses and the load cells (Newton-
   Euler with the JSON mass properties, Savitzky-Golay derivatives; *data selection only*,
   the calibration uses encoders and inclinometer) with its bias at rest removed; free
   stretches = contact force < 5 N and every tension > 5 N for >= 2 s.
2. A MeasurementLog of the free stretches (one segment each): raw swivel increments,
   inclinometer roll/pitch, lengths locked for the whole log (dl = 0, ``length_changes=
   "exact"``), noise from the README (swivel 0.16 deg, inclinometer 0.4 deg sd), the JSON
   mass properties as the prior (COG 1 cm, second moments 20 %).
3. Starts (``--starts``): ``full-log`` (default): the package's default kinematic
   calibration of the WHOLE log (``calibrate`` with defaults, load cells, as
   analysis/calibration_real.py: absolute swivel 1.4 mm, incremental ~20 mm off Vicon), its
   l0, sigma0 and poses at the free-stretch rows as the start of ``ml_dynamic`` on the free
   stretches, with the same swivel sensor; ``stretches``: the older starts, the kinematic
   ``ml_inclinometer`` on the free stretches alone from (a) the data-only guess (round pose
   below the frame), (b) the Vicon-fitted lengths + (5, -5, 5, -5) mm (and ``ml_dynamic``
   from poses at the guess, ``start="guess"``). Errors against the Vicon-fitted lengths
   ``L_offset + dl_raw`` (a few mm of limit, README). A start the method refuses
   (ConvergenceError) is recorded with its message.

Writes docs/dynamic_calibration_real.json and docs/figures/dynamic_calibration_real_*.png.
Usage: python analysis/dynamic_calibration_real.py --data <FreeMotion02 folder>
[--starts full-log stretches] (each ml_dynamic fit: up to ~10 min on a shared core)
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from scipy.signal import savgol_filter

import cdpr_pin
from cdpr_pin.calibration import NoiseModel, calibrate
from cdpr_pin.calibration.dynamic import DynamicOptions, calibrate_dynamic
from cdpr_pin.calibration.dynamic.body import MassProperties, bias_forces
from cdpr_pin.calibration.dynamic.dynamics import cable_model
from cdpr_pin.exceptions import ConvergenceError
from cdpr_pin.experiments.logs import MeasurementLog
from cdpr_pin.kinematics.spatial import wrap_angle

ROOT = Path(__file__).resolve().parents[1]
SWIVEL_SD, INCL_SD = np.radians(0.16), np.radians(0.4)  # README: measured noise
NOMINAL_POSE = (0.0, 0.0, 0.6, 0.0, 0.0, 0.0)  # [m, rad] round pose below the frame
REST = (52.0, 53.7)  # [s] the platform at rest (bias of the external force)


def load(folder: Path):
    robot = cdpr_pin.load_grab_json(folder / "robot.json", far_side_wrap=True)
    lines = [ln for ln in (folder / "freemotion02.csv").read_text().splitlines() if ln[:1] != "#"]
    names = lines[0].split(",")
    arr = np.loadtxt(lines[1:], delimiter=",")
    csv = {n: arr[:, i] for i, n in enumerate(names)}
    npz = dict(np.load(folder / "freemotion02_vicon.npz", allow_pickle=False))
    return robot, csv, npz


def external_wrench(robot, zeta, tau, dt, window=11, order=3):
    """External wrench (N, 6) in platform axes about P from Vicon poses (N, 6) and tensions."""
    z = np.unwrap(zeta, axis=0)
    zd, zdd, zs = (savgol_filter(z, window, order, deriv=d, delta=dt, axis=0) for d in (1, 2, 0))
    R = robot.orientation.matrix(zs[:, 3:])
    H = robot.orientation.H(zs[:, 3:])
    Hd = np.array([robot.orientation.H_dot(e, ed) for e, ed in zip(zs[:, 3:], zd[:, 3:])])
    omega = np.einsum("Nij,Nj->Ni", H, zd[:, 3:])
    alpha = np.einsum("Nij,Nj->Ni", H, zdd[:, 3:]) + np.einsum("Nij,Nj->Ni", Hd, zd[:, 3:])
    Rt = np.swapaxes(R, 1, 2)
    v, w = np.einsum("Nij,Nj->Ni", Rt, zd[:, :3]), np.einsum("Nij,Nj->Ni", Rt, omega)
    v_b = np.concatenate([v, w], axis=1)
    v_dot = np.concatenate(
        [
            np.einsum("Nij,Nj->Ni", Rt, zdd[:, :3]) - np.cross(w, v),
            np.einsum("Nij,Nj->Ni", Rt, alpha),
        ],
        axis=1,
    )
    mp = MassProperties.of_robot(robot)
    M = mp.mass_matrix
    g_P = np.einsum("Nji,j->Ni", R, robot.platform.gravity)
    h = bias_forces(mp.mass, mp.p_PG, M, v_b, g_P)
    q = np.array([robot.configuration(p) for p in zs])
    J = cable_model(robot).cables_batch(q).J
    return v_dot @ M.T + h + np.einsum("Nni,Nn->Ni", J, tau)


def free_stretches(force, tau, dt, max_force=5.0, min_tension=5.0, min_duration=2.0,
                   margin=0.1, smooth=0.2):  # fmt: skip
    """(start, stop) rows where the smoothed contact ``force`` < ``max_force`` [N] and every
    tension > ``min_tension`` [N] for >= ``min_duration`` [s] (``margin`` [s] cut at both
    ends), and the smoothed force."""
    n = max(1, round(smooth / dt))
    mag = np.convolve(force, np.ones(n) / n, mode="same")
    ok = (mag < max_force) & (tau.min(axis=1) > min_tension)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(int), [0]])))
    out, cut = [], round(margin / dt)
    for a, b in zip(edges[::2], edges[1::2]):
        if (b - a - 2 * cut) * dt >= min_duration:
            out.append((int(a + cut), int(b - cut)))
    return out, mag


def _swivel(npz, rows, swivel):
    """Swivel columns of ``rows``: raw increments from the first row, or the absolute angles
    (Vicon-fitted offsets + raw increments, as analysis/calibration_real.py)."""
    if swivel == "absolute":
        return {"swivel": npz["sigma_offset"] + npz["dsigma_raw"][rows]}
    return {"swivel_increments": npz["dsigma_raw"][rows] - npz["dsigma_raw"][rows[0]]}


def build_log(csv, npz, stretches, swivel="incremental"):
    rows = np.concatenate([np.arange(a, b) for a, b in stretches])
    segment = np.concatenate([np.full(b - a, k) for k, (a, b) in enumerate(stretches)])
    log = MeasurementLog(
        t=npz["t"][rows],
        segment=segment,
        length_changes=np.zeros((len(rows), 4)),
        roll_pitch=np.column_stack([csv["roll"], csv["pitch"]])[rows],
        comments=("FreeMotion02 free stretches",),
        **_swivel(npz, rows, swivel),
    )
    return log, rows


def full_log_start(robot, csv, npz, rows, swivel, stretches):
    """The default kinematic calibration of the whole log (load cells, ``calibrate``
    defaults) and two starts of ml_dynamic on the stretch ``rows`` from it: its poses there,
    sigma0 referred to the stretch log's first row, and (a) its l0, (b) the rigid lengths at
    each stretch's first pose (l0 = stretch 0's, length changes = the others' differences:
    the cable stretch of the compliance model, 1.8-3.1e-5 m/N x 3-130 N, is not in the
    locked-rigid-cable model)."""
    rows_all = np.arange(len(npz["t"]))
    log = MeasurementLog(t=npz["t"], segment=np.zeros(len(rows_all), dtype=int),
                         roll_pitch=np.column_stack([csv["roll"], csv["pitch"]]),
                         tensions=npz["tau"], source=f"freemotion02/{swivel}",
                         **_swivel(npz, rows_all, swivel))  # fmt: skip
    t0 = time.process_time()
    res = calibrate(robot, log)
    sigma0 = None
    if res.sigma0 is not None:  # sigma = sigma0 + raw(t) - raw(first stretch row)
        sigma0 = wrap_angle(res.sigma0 + npz["dsigma_raw"][rows[0]] - npz["dsigma_raw"][0])
    shift = npz["dl_raw"][rows[0]] - npz["dl_raw"][0]  # l0 of the stretch log's first row
    start = SimpleNamespace(initial_lengths=res.initial_lengths + shift, sigma0=sigma0,
                            segment_length_changes=np.zeros((len(stretches), 4)),
                            poses=res.poses[rows], method="default calibration (full log)",
                            elapsed=time.process_time() - t0,
                            converged=res.converged,
                            initial_lengths_std=res.initial_lengths_std)  # fmt: skip
    first = np.array([robot.inverse_kinematics(res.poses[a]).lengths for a, _ in stretches])
    per_stretch = replace_ns(start, initial_lengths=first[0],
                             segment_length_changes=first - first[0])  # fmt: skip
    return res, start, per_stretch


def replace_ns(ns, **changes):
    return SimpleNamespace(**{**vars(ns), **changes})


NOISE = NoiseModel(swivel_amplitude=SWIVEL_SD * np.sqrt(3), inclinometer_sd=INCL_SD,
                   length_change_amplitude=1e-5, length_model_sd=1e-5)  # fmt: skip
STRETCH_NOISE = replace(NOISE, length_change_amplitude=2e-3)  # lengths per stretch +-2 mm
OPTIONS = DynamicOptions(swivel="incremental", inclinometer="ideal", length_changes="exact",
                         cog_prior_sd=0.01, inertia_prior_sd=0.2,
                         windows=(0.5, 1.0, 2.0, None))  # fmt: skip


def dynamic_row(res, l_true) -> dict:
    return {
        "error_mm": ((res.dynamic_lengths - l_true) * 1e3).tolist(),
        "reported_error_mm": ((res.initial_lengths - l_true) * 1e3).tolist(),
        "std_mm": (res.dynamic_lengths_std * 1e3).tolist(),
        "ok": res.ok, "converged": res.converged, "fallback": res.fallback,
        "status": res.status, "iterations": res.iterations,
        "adequacy": res.adequacy.to_dict(), "p_PG": res.p_PG.tolist(),
        "I_G_diag": np.diag(res.I_G).tolist(), "damping": res.damping, "time_s": res.elapsed,
    }  # fmt: skip


def prediction(res, log):
    """Predicted swivel increments and roll/pitch (K, S, c) from the fit's residuals."""
    sd = np.array([NOISE.swivel_sd] * 4 + [NOISE.inclinometer_sd] * 2)
    meas = np.zeros_like(res.residuals)
    for k, rows in enumerate(log.segments):
        swivel = log.swivel if log.swivel is not None else log.swivel_increments
        meas[k, : len(rows)] = np.column_stack([swivel[rows], log.roll_pitch[rows]])
    pred = meas + res.residuals * sd
    sigma0 = 0.0 if res.sigma0 is None else res.sigma0  # absolute angles: no offset
    pred[..., :4] = wrap_angle(pred[..., :4] + sigma0)
    meas[..., :4] = wrap_angle(meas[..., :4] + sigma0)
    return meas, pred


def fit_one(robot, log, initial, opt, key, l_true, out, fits, noise=None):
    """One ml_dynamic fit into ``out["runs"][key]`` (a refused start: its message)."""
    try:
        res = calibrate_dynamic(robot, log, initial, noise=noise or NOISE, options=opt)
    except ConvergenceError as exc:  # the method refuses loudly: record why
        out["runs"][key] = {"refused": str(exc)}
        print(key, "refused:", exc, file=sys.stderr)
        return
    out["runs"][key], fits[key] = dynamic_row(res, l_true), (res, opt.swivel)
    print(key, np.round(out["runs"][key]["error_mm"], 2), res.status, file=sys.stderr)


def stretch_starts(robot, log, l_true, out, fits):
    """The older starts: the kinematic method on the free stretches alone (docstring 3)."""
    guesses = {
        "data-only guess": robot.inverse_kinematics(np.array(NOMINAL_POSE)).lengths,
        "Vicon + (5, -5, 5, -5) mm": l_true + np.array([5e-3, -5e-3, 5e-3, -5e-3]),
    }
    for label, guess in guesses.items():
        t0 = time.perf_counter()
        kin = calibrate(robot, log, "ml_inclinometer", initial_lengths=guess, noise=NOISE)
        out["runs"][f"{label}: ml_inclinometer"] = {
            "error_mm": ((kin.initial_lengths - l_true) * 1e3).tolist(),
            "converged": kin.converged, "time_s": time.perf_counter() - t0,
        }  # fmt: skip
        fit_one(robot, log, kin, OPTIONS, f"{label}: ml_dynamic, kinematic start", l_true,
                out, fits)  # fmt: skip
        if label != "data-only guess":
            fit_one(robot, log, guess, replace(OPTIONS, start="guess"),
                    f"{label}: ml_dynamic, DK start at the guess", l_true, out, fits)  # fmt: skip


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--data",
        default=os.environ.get("CDPR_FREEMOTION02"),
        help="the FreeMotion02 folder (robot.json, freemotion02.csv, freemotion02_vicon.npz); "
        "default: $CDPR_FREEMOTION02",
    )
    ap.add_argument("--out", default=str(ROOT / "docs" / "dynamic_calibration_real.json"))
    ap.add_argument("--starts", nargs="+", default=["full-log"], choices=["full-log", "stretches"],
                    help="full-log: from the default calibration of the whole log (default); "
                    "stretches: the kinematic method on the free stretches alone")  # fmt: skip
    ap.add_argument(
        "--swivels",
        nargs="+",
        default=["absolute", "incremental"],
        choices=["absolute", "incremental"],
        help="full-log starts to run",
    )
    ap.add_argument("--no-figures", action="store_true", help="JSON only")
    args = ap.parse_args(argv)
    if not args.data:
        ap.error("give --data (or set CDPR_FREEMOTION02) to the FreeMotion02 folder")
    robot, csv, npz = load(Path(args.data))
    t, zeta, tau = npz["t"], npz["zeta"], npz["tau"]
    f_ext = external_wrench(robot, zeta, tau, 0.01)
    R = robot.orientation.matrix(zeta[:, 3:])
    f_world = np.einsum("Nij,Nj->Ni", R, f_ext[:, :3])
    rest = (t > REST[0]) & (t < REST[1])
    force = np.linalg.norm(f_world - f_world[rest].mean(axis=0), axis=1)
    stretches, smooth = free_stretches(force, tau, 0.01)
    log, rows = build_log(csv, npz, stretches)
    l_true = npz["L_offset"] + npz["dl_raw"][rows[0]]
    out = {
        "stretches_s": [[float(t[a]), float(t[b - 1])] for a, b in stretches],
        "rest_bias_N": f_world[rest].mean(axis=0).tolist(),
        "free_fraction": float(sum(b - a for a, b in stretches) / len(t)),
        "pushed_fraction": float(np.mean(smooth > 5.0)),
        "l_vicon_m": l_true.tolist(),
        "runs": {},
    }
    print("free stretches [s]:", out["stretches_s"], file=sys.stderr)
    fits = {}
    if "full-log" in args.starts:
        for swivel in args.swivels:
            slog, _ = build_log(csv, npz, stretches, swivel)
            full, start, per_stretch = full_log_start(robot, csv, npz, rows, swivel, stretches)
            label = f"default calibration of the full log, {swivel} swivel"
            out["runs"][f"{label}: calibrate (defaults)"] = {
                "error_mm": ((start.initial_lengths - l_true) * 1e3).tolist(),
                "std_mm": (full.std * 1e3).tolist(), "ok": full.ok,
                "converged": full.converged, "time_s": start.elapsed,
            }  # fmt: skip
            opt = replace(OPTIONS, swivel=swivel)
            fit_one(robot, slog, start, opt, f"{label}: ml_dynamic, its poses and l0", l_true,
                    out, fits)  # fmt: skip
            opt = replace(opt, length_changes="prior")  # the stretches' lengths free (+-2 mm)
            fit_one(robot, slog, per_stretch, opt, f"{label}: ml_dynamic, its poses, lengths "
                    "per stretch", l_true, out, fits, STRETCH_NOISE)  # fmt: skip
            Path(args.out).write_text(json.dumps(out, indent=1))
    if "stretches" in args.starts:
        stretch_starts(robot, log, l_true, out, fits)
    Path(args.out).write_text(json.dumps(out, indent=1))
    if fits and not args.no_figures:
        key = next(iter(fits))
        res, swivel = fits[key]
        out["figure_fit"] = key
        Path(args.out).write_text(json.dumps(out, indent=1))
        figures(t, smooth, zeta, stretches, build_log(csv, npz, stretches, swivel)[0], res)
    print(json.dumps(out, indent=1))
    return 0


def figures(t, smooth, zeta, stretches, log, fit):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = ROOT / "docs" / "figures"
    fig, ax = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    ax[0].plot(t, smooth, lw=0.7)
    ax[0].axhline(5.0, color="r", lw=0.7)
    ax[0].set(ylabel="contact force [N]", yscale="log")
    ax[1].plot(t, np.degrees(zeta[:, 3:]), lw=0.7)
    ax[1].legend(["roll", "pitch", "yaw"], fontsize=7)
    ax[1].set(xlabel="t [s]", ylabel="Vicon angles [deg]")
    for a, b in stretches:
        for x in ax:
            x.axvspan(t[a], t[b - 1], color="g", alpha=0.2)
    ax[0].set_title("FreeMotion02: external force (Vicon + load cells, bias at rest removed); "
                    "green: free stretches", fontsize=9)  # fmt: skip
    fig.tight_layout()
    fig.savefig(folder / "dynamic_calibration_real_contact.png", dpi=110)
    plt.close(fig)
    meas, pred = prediction(fit, log)
    K = len(log.segments)
    fig, axes = plt.subplots(2, K, figsize=(3 * K, 5), squeeze=False)
    for k, rows in enumerate(log.segments):
        n, tk = len(rows), log.t[rows] - log.t[rows[0]]
        axes[0, k].plot(tk, np.degrees(meas[k, :n, 4:]), ".", ms=1)
        axes[0, k].plot(tk, np.degrees(pred[k, :n, 4:]), lw=0.8)
        axes[1, k].plot(tk, np.degrees(meas[k, :n, :2]), ".", ms=1)
        axes[1, k].plot(tk, np.degrees(pred[k, :n, :2]), lw=0.8)
        axes[0, k].set_title(f"stretch {k} (t0 = {log.t[rows[0]]:.1f} s)", fontsize=8)
        axes[1, k].set_xlabel("t [s]")
    axes[0, 0].set_ylabel("roll, pitch [deg]")
    axes[1, 0].set_ylabel("swivel 1, 2 [deg]")
    fig.suptitle("FreeMotion02: measured (dots) and ml_dynamic prediction (lines)", fontsize=9)
    fig.tight_layout()
    fig.savefig(folder / "dynamic_calibration_real_fit.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
