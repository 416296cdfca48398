"""``cdpr dk LOG``: platform poses of every sample of a measurement log (direct kinematics).

``--out FILE.csv`` writes the poses as a table of the :mod:`cdpr_pin.tables` convention
(``t_s``, ``x_m``, ``y_m``, ``z_m``, the robot's angles in rad, ``converged``,
``residual_norm``, ``iterations``, ``condition``, ``ok``) with its ``.meta.json`` sidecar
(robot, orientation, sensors, command); the file is checked before solving and replaced only
with ``--force``.

``--smooth`` runs the fixed-interval smoother instead (:mod:`cdpr_pin.app.dk_smooth`): the
better choice for a recorded log (it uses the whole log, estimates a drifting inclinometer
bias and the cable stretch, and reports an uncertainty for correlated errors); the default
(per sample, causal) suits streaming.

Exit status: 0 every sample ok; 1 some sample did not converge (or is near-singular);
3 all converged but some are flagged (inconsistent measurements or not locally unique).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cdpr_pin.app import dk_smooth
from cdpr_pin.app.commands import (
    add_output_arguments,
    add_robot_arguments,
    print_json,
    robot_from_args,
    run_metadata,
)
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.reporting import progress

if TYPE_CHECKING:
    from cdpr_pin.dk.result import DKSeriesResult
    from cdpr_pin.experiments.logs import MeasurementLog
    from cdpr_pin.model.robot import Robot


NAME = "dk"
HELP = "direct kinematics of a measurement log: poses from lengths, swivel and roll/pitch"
FLAGS = ("converged", "residual_norm", "iterations", "condition", "ok")
EXIT_FAILED, EXIT_FLAGGED = 1, 3


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log", help="measurement log (CSV, see docs/log_format.md)")
    add_robot_arguments(parser)
    parser.add_argument(
        "--initial-lengths",
        "--lengths",
        dest="initial_lengths",
        nargs="+",
        type=float,
        metavar="L",
        help="cable lengths l_0 of segment 0 [m] (lengths = l_0 + dl_i); without them the "
        "lengths are not used",
    )
    parser.add_argument(
        "--initial-swivel",
        nargs="+",
        type=float,
        metavar="SIGMA",
        help="swivel angles of row 0 [rad], for logs with dsigma_i increments",
    )
    parser.add_argument(
        "--sensors",
        nargs="+",
        choices=("lengths", "swivel", "roll_pitch"),
        help="sensors to use (default: all available)",
    )
    parser.add_argument(
        "--guess",
        nargs=6,
        type=float,
        metavar=("X", "Y", "Z", "E1", "E2", "E3"),
        help="pose guess for the first sample [m, rad] (default: the robot's home pose)",
    )
    parser.add_argument(
        "--std",
        nargs=3,
        type=float,
        metavar=("SD_L", "SD_SIGMA", "SD_TILT"),
        help="sensor standard deviations [m, rad, rad] (default: thesis noise models; with "
        "--smooth: real hardware, 0.5 mm, 0.16 deg, 0.4 deg)",
    )
    parser.add_argument(
        "--roll-pitch-mode",
        choices=("fixed", "weighted"),
        default="fixed",
        help="impose the measured roll/pitch (fixed) or weight them (weighted)",
    )
    parser.add_argument(
        "--max-offset",
        nargs=2,
        type=float,
        metavar=("POS", "ANGLE"),
        help="largest distance of a solution from its guess (the previous sample) [m, rad] "
        "(default 0.5 1.5708)",
    )
    parser.add_argument(
        "--branch-window",
        type=float,
        metavar="ANGLE",
        help="largest yaw change from a segment's first guess [rad] (default 1.5708; 0 "
        "disables the branch check)",
    )
    dk_smooth.add_arguments(parser)
    add_output_arguments(parser, "file", help="write the poses to this .csv table (with a "
                         ".meta.json sidecar)")  # fmt: skip


def _weights(args: argparse.Namespace) -> Any:
    if args.std is None:
        return None
    return dict(zip(("lengths", "swivel", "roll_pitch"), args.std))


def _check_out(args: argparse.Namespace) -> Any:
    from cdpr_pin.outputs import check_output_file

    if not args.out:
        return None
    path = check_output_file(args.out, args.force)
    if path.suffix != ".csv":
        raise ConfigurationError(f"--out: the poses are written as a .csv table, got {path}")
    return path


def run(args: argparse.Namespace) -> int:
    from cdpr_pin.dk.series import direct_kinematics_log
    from cdpr_pin.experiments.log_checks import check_log_for_robot
    from cdpr_pin.experiments.logs import read_log

    robot = robot_from_args(args)
    out = _check_out(args)
    log = read_log(args.log)
    check_log_for_robot(log, robot)
    if args.smooth:
        return _run_smooth(args, robot, log, out)
    res = direct_kinematics_log(
        robot,
        log,
        initial_lengths=args.initial_lengths,
        guess=args.guess,
        initial_swivel=args.initial_swivel,
        sensors=args.sensors,
        weights=_weights(args),
        roll_pitch_mode=args.roll_pitch_mode,
        **_options(args),
        progress=(lambda k, n, label: progress(k, n, label)) if log.n_samples > 100 else None,
    )
    columns, units = poses_table(robot, res)
    if out is not None:
        from cdpr_pin.tables import write_table

        meta = run_metadata(args, robot, log=str(args.log), sensors=list(res.sensors),
                            angles=list(robot.coordinate_names[3:]))  # fmt: skip
        write_table(out, columns, units, meta)
    summary = _summary(robot, args.log, log, res, None if out is None else str(out))
    if args.json:
        summary["poses"] = columns
        print_json(summary)
    else:
        _print_human(summary)
    if not res.converged.all() or res.singular.any():
        return EXIT_FAILED
    return EXIT_FLAGGED if res.n_failed else 0


def _run_smooth(args: argparse.Namespace, robot: Robot, log: MeasurementLog, out: Any) -> int:
    from cdpr_pin.dk.series import log_measurements, segment_guesses
    from cdpr_pin.dk.smoother import direct_kinematics_smooth

    meas = log_measurements(log, args.initial_lengths, args.initial_swivel, args.sensors)
    guesses = segment_guesses(robot, log, meas.get("lengths"), args.guess)
    res = direct_kinematics_smooth(
        robot, guesses, **meas, weights=_weights(args), **dk_smooth.smooth_options(args, log),
        **_options(args),
        progress=(lambda k, n, label: progress(k, n, label)) if log.n_samples > 100 else None,
    )  # fmt: skip
    if out is not None:
        from cdpr_pin.tables import write_table

        columns, units = dk_smooth.poses_table(robot, res)
        meta = run_metadata(args, robot, log=str(args.log), sensors=list(res.sensors),
                            angles=list(robot.coordinate_names[3:]), smoothed=True)  # fmt: skip
        write_table(out, columns, units, meta)
    summary = dk_smooth.summary(robot, args.log, res, None if out is None else str(out))
    if args.json:
        summary["poses"] = dk_smooth.poses_table(robot, res)[0]
        print_json(summary)
    else:
        dk_smooth.print_human(summary)
    if not res.converged.all():
        return EXIT_FAILED
    return EXIT_FLAGGED if res.n_failed else 0


def _options(args: argparse.Namespace) -> dict:
    out: dict[str, Any] = {}
    if args.max_offset is not None:
        out["max_offset"] = tuple(args.max_offset)
    if args.branch_window is not None:
        out["branch_window"] = args.branch_window if args.branch_window > 0 else None
    return out


def poses_table(robot: Robot, res: DKSeriesResult) -> tuple[dict, dict]:
    """Columns (name -> (N,)) and units of the poses table (module doc)."""
    from cdpr_pin.tables import column_name

    cols, units = {}, {}
    names = ("t", *robot.coordinate_names)
    values = (res.t if res.t is not None else np.full(len(res.zeta), np.nan), *res.zeta.T)
    for k, (quantity, v) in enumerate(zip(names, values)):
        unit = "s" if k == 0 else ("m" if k <= 3 else "rad")
        cols[column_name(quantity, unit)], units[column_name(quantity, unit)] = v, unit
    flags = (res.converged, res.residual_norm, res.iterations, res.condition, res.ok)
    cols.update(zip(FLAGS, flags))
    units["residual_norm"] = "sd (norm of the weighted residual)"
    return cols, units


def _summary(
    robot: Robot, path: str | Path, log: MeasurementLog, res: Any, out: str | Path | None
) -> dict:
    ok = res.ok
    return {
        "robot": robot.name,
        "orientation": robot.orientation.name,
        "log": str(path),
        "sensors": list(res.sensors),
        "n_samples": int(log.n_samples),
        "n_failed": res.n_failed,
        "iterations_mean": float(np.mean(res.iterations)) if log.n_samples else 0.0,
        "residual_norm_max": float(np.max(res.residual_norm)) if log.n_samples else 0.0,
        "condition_max": float(np.max(res.condition)) if log.n_samples else 0.0,
        "first_failed_sample": int(np.flatnonzero(~ok)[0]) if res.n_failed else None,
        "n_not_converged": int(np.count_nonzero(~res.converged)),
        "n_inconsistent": int(np.count_nonzero(~res.consistent)),
        "n_ambiguous": int(np.count_nonzero(res.ambiguous)),
        "n_restarts": len(res.restarts),
        "failures": [
            {"sample": k, "t": float(res.t[k]) if res.t is not None else None, "reason": why}
            for k, why in sorted(res.failures.items())
        ],
        "out": out,
    }


def _print_human(s: dict) -> None:
    print(
        f"robot {s['robot']!r} ({s['orientation']}), {s['n_samples']} samples, "
        f"sensors: {', '.join(s['sensors'])}"
    )
    print(
        f"failed samples: {s['n_failed']}"
        + (f" (first: {s['first_failed_sample']})" if s["n_failed"] else "")
    )
    if s["n_failed"]:
        print(
            f"  not converged {s['n_not_converged']}, inconsistent {s['n_inconsistent']}, "
            f"not locally unique {s['n_ambiguous']}"
        )
        for f in s["failures"][:10]:
            print(f"  sample {f['sample']} (t = {f['t']:.3f} s): {f['reason']}")
        if len(s["failures"]) > 10:
            print(f"  ... {len(s['failures']) - 10} more (all in --json)")
    print(
        f"mean iterations {s['iterations_mean']:.2f}, max weighted residual norm "
        f"{s['residual_norm_max']:.3g}, max condition number {s['condition_max']:.3g}"
    )
    if s["out"]:
        print(f"poses written to {s['out']}")
