"""``cdpr dk LOG --smooth``: the fixed-interval smoother over every segment of a log
(:func:`cdpr_pin.dk.smoother.direct_kinematics_smooth`), for offline pose estimation.

Defaults: the real-hardware sensor sd's (:data:`cdpr_pin.dk.smoother.HARDWARE_STD`; ``--std``
overrides; the white noise of a drifting angle sensor estimated, ``--noise fixed``: not), sd's
allowing for errors correlated in time (``--uncertainty white``: not), process noise
estimated from the log, the log's ``yaw`` column (if complete) as a drifting heading
(``--no-heading`` ignores it), ``--tilt-bias auto`` (a random-walk roll/pitch bias of the
inclinometer when swivel angles make it observable; ``on``/``off``), ``--compliance auto``
(cable stretch estimated from the log's ``tau_i`` columns when it has lengths and varying
tensions; ``estimate``, ``off`` or a compliance [m/N]). What was used and why is printed.
``--out FILE.csv`` adds the smoothed standard deviations (``sd_x_m`` ... ``sd_yaw_rad``, RPY)
to the poses table.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

import numpy as np

from cdpr_pin.exceptions import ConfigurationError

if TYPE_CHECKING:
    from cdpr_pin.dk.smooth_result import DKSmoothResult
    from cdpr_pin.experiments.logs import MeasurementLog
    from cdpr_pin.model.robot import Robot

RPY = ("x", "y", "z", "roll", "pitch", "yaw")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The smoother's options of ``cdpr dk``."""
    group = parser.add_argument_group("smoother (--smooth)")
    group.add_argument("--smooth", action="store_true",
                       help="fixed-interval smoother over every segment (constant-velocity "
                       "model): recommended for recorded logs (real FreeMotion02 log: 1.1 mm / "
                       "0.4 deg against Vicon, per sample 1.9 mm / 0.9 deg)")  # fmt: skip
    group.add_argument("--no-heading", action="store_true",
                       help="do not use the log's yaw column as a drifting heading")  # fmt: skip
    group.add_argument("--tilt-bias", nargs="?", const="on", default="auto",
                       choices=("auto", "on", "off"),
                       help="the inclinometer's roll/pitch drift: a random-walk bias each; "
                       "auto (default): on with swivel angles, which make it observable "
                       "(bare --tilt-bias: on)")  # fmt: skip
    group.add_argument("--compliance", nargs="+", metavar="C", default=["auto"],
                       help="cable stretch from the log's tau_i tensions (about their mean): "
                       "auto (default: estimated when the log has lengths and varying "
                       "tensions), estimate, off, or the compliance [m/N] (one, or one per "
                       "cable)")  # fmt: skip
    group.add_argument("--noise", choices=("auto", "fixed"), default="auto",
                       help="sensor sd's: auto (default): --std, the white noise of the "
                       "drifting angle sensors estimated; fixed: --std")  # fmt: skip
    group.add_argument("--uncertainty", choices=("correlated", "white"), default="correlated",
                       help="the reported sd's allow for errors correlated in time (default; "
                       "long-run variance of the residuals) or assume white noise")  # fmt: skip
    group.add_argument("--process-std", nargs="+", type=float, metavar="Q",
                       help="sqrt of the process intensities: 3 positions [m/s^1.5], 3 angles "
                       "[rad/s^1.5] (+ one per bias: roll, pitch with --tilt-bias, then heading, "
                       "[rad/s^0.5]); default: estimated")  # fmt: skip


def smooth_options(args: argparse.Namespace, log: MeasurementLog) -> dict:
    """Keyword arguments of the smoother from the command line and the log."""
    out: dict[str, Any] = {"t": log.t, "segment": log.segment, "tilt_bias": args.tilt_bias,
                           "noise": args.noise, "uncertainty": args.uncertainty}  # fmt: skip
    if log.yaw is not None and not args.no_heading and np.all(np.isfinite(log.yaw)):
        out["heading"] = log.yaw
    mode = args.compliance[0] if len(args.compliance) == 1 else None
    if mode in ("auto", "off"):
        out["compliance"] = mode
        if mode == "auto" and log.tensions is not None:
            out["tensions"] = log.tensions  # incomplete: skipped by the smoother, with reason
    else:
        if log.tensions is None or not np.all(np.isfinite(log.tensions)):
            raise ConfigurationError("--compliance needs complete tau_i columns in the log")
        out["tensions"] = log.tensions
        out["compliance"] = "estimate" if mode == "estimate" else _floats(args.compliance)
    if args.process_std is not None:
        out["process_std"] = args.process_std
    return out


def _floats(values: list[str]) -> list[float]:
    try:
        return [float(v) for v in values]
    except ValueError as exc:
        raise ConfigurationError(
            f"--compliance: auto, estimate, off or numbers [m/N], got {values}"
        ) from exc


def poses_table(robot: Robot, res: DKSmoothResult) -> tuple[dict, dict]:
    """Columns and units: the poses table of ``cdpr dk`` plus the smoothed sd's (RPY)."""
    from cdpr_pin.tables import column_name

    cols, units = {}, {}
    names = ("t", *robot.coordinate_names)
    for k, (quantity, v) in enumerate(zip(names, (res.t, *res.zeta.T))):
        unit = "s" if k == 0 else ("m" if k <= 3 else "rad")
        cols[column_name(quantity, unit)], units[column_name(quantity, unit)] = v, unit
    for k, name in enumerate(RPY):
        unit = "m" if k < 3 else "rad"
        cols[column_name(f"sd_{name}", unit)], units[column_name(f"sd_{name}", unit)] = (
            res.std[:, k], unit)  # fmt: skip
    cols.update(converged=res.converged, residual_norm=res.residual_norm, ok=res.ok)
    units["residual_norm"] = "sd (norm of the weighted residual)"
    return cols, units


def summary(robot: Robot, path: Any, res: DKSmoothResult, out: Any) -> dict:
    """The ``--json`` summary of a smoothed log."""
    std = res.std[np.all(np.isfinite(res.std), axis=1)]
    med = np.median(std, axis=0) if len(std) else np.full(6, np.nan)
    return {
        "robot": robot.name, "orientation": robot.orientation.name, "log": str(path),
        "smoothed": True, "sensors": list(res.sensors), "heading": res.heading_bias is not None,
        "n_samples": len(res.ok), "n_failed": res.n_failed,
        "n_not_converged": int(np.count_nonzero(~res.converged)),
        "n_inconsistent": int(np.count_nonzero(~res.consistent)),
        "segments": [{"first_sample": a, "iterations": it, "status": st}
                     for a, it, st in zip(res.restarts, res.iterations, res.segment_status)],
        "process_std": res.process_std.tolist(), "choices": dict(res.choices),
        "sensor_std": res.sensor_std.tolist(), "channels": list(res.channels),
        "compliance": None if res.compliance is None else res.compliance.tolist(),
        "median_std_mm": (1e3 * med[:3]).tolist(), "median_std_deg": np.degrees(med[3:]).tolist(),
        "per_sample_failed": res.per_sample.n_failed,
        "failures": [{"sample": k, "t": float(res.t[k]), "reason": why}
                     for k, why in sorted(res.failures.items())],
        "out": out,
    }  # fmt: skip


def print_human(s: dict) -> None:
    """The human summary of a smoothed log."""
    print(f"robot {s['robot']!r} ({s['orientation']}), {s['n_samples']} samples, sensors: "
          f"{', '.join(s['sensors'])}{' + heading' if s['heading'] else ''}, smoothed")  # fmt: skip
    for seg in s["segments"]:
        print(f"  segment from sample {seg['first_sample']}: {seg['status']} "
              f"({seg['iterations']} Gauss-Newton iterations)")  # fmt: skip
    print(f"failed samples: {s['n_failed']} (not converged {s['n_not_converged']}, "
          f"inconsistent {s['n_inconsistent']})")  # fmt: skip
    for f in s["failures"][:5]:
        print(f"  sample {f['sample']} (t = {f['t']:.3f} s): {f['reason']}")
    mm, deg = s["median_std_mm"], s["median_std_deg"]
    print("median sd: " + ", ".join(f"{n} {v:.2f} mm" for n, v in zip(RPY, mm)) + ", "
          + ", ".join(f"{n} {v:.2f} deg" for n, v in zip(RPY[3:], deg)))  # fmt: skip
    for name, why in s["choices"].items():
        print(f"{name.replace('_', ' ')}: {why}")
    q = s["process_std"]
    print(f"process sd (constant velocity): {q[0]:.3g} {q[1]:.3g} {q[2]:.3g} m/s^1.5, "
          f"{q[3]:.3g} {q[4]:.3g} {q[5]:.3g} rad/s^1.5")  # fmt: skip
    if s["compliance"] is not None:
        print("compliance [mm per 100 N]: " + " ".join(f"{1e5 * c:.2f}" for c in s["compliance"]))
    if s["out"]:
        print(f"poses written to {s['out']}")
