"""``cdpr dk LOG``: platform poses of every sample of a measurement log (direct kinematics).

Exit status: 0 every sample ok; 1 some sample did not converge (or is near-singular);
3 all converged but some are flagged (inconsistent measurements or not locally unique).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from cdpr_pin.app.commands import add_robot_arguments, print_json, robot_from_args
from cdpr_pin.reporting import progress

NAME = "dk"
HELP = "direct kinematics of a measurement log: poses from lengths, swivel and roll/pitch"
COLUMNS = (
    "t",
    "x",
    "y",
    "z",
    "e1",
    "e2",
    "e3",
    "converged",
    "residual_norm",
    "iterations",
    "condition",
    "ok",
)
EXIT_FAILED, EXIT_FLAGGED = 1, 3


def add_arguments(parser) -> None:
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
        help="sensor standard deviations [m, rad, rad] (default: thesis noise models)",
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
    parser.add_argument("--out", help="write the poses to this CSV file")


def _weights(args):
    if args.std is None:
        return None
    return dict(zip(("lengths", "swivel", "roll_pitch"), args.std))


def run(args) -> int:
    from cdpr_pin.dk.batch import direct_kinematics_log
    from cdpr_pin.experiments.logs import read_log

    robot = robot_from_args(args)
    log = read_log(args.log)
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
    if args.out:
        Path(args.out).write_text(poses_csv(robot, res))
    summary = _summary(robot, args.log, log, res, args.out)
    if args.json:
        summary["poses"] = {name: col for name, col in zip(COLUMNS, _table(res).T)}
        print_json(summary)
    else:
        _print_human(summary)
    if not res.converged.all() or res.singular.any():
        return EXIT_FAILED
    return EXIT_FLAGGED if res.n_failed else 0


def _options(args) -> dict:
    out = {}
    if args.max_offset is not None:
        out["max_offset"] = tuple(args.max_offset)
    if args.branch_window is not None:
        out["branch_window"] = args.branch_window if args.branch_window > 0 else None
    return out


def _table(res) -> np.ndarray:
    return np.column_stack(
        [
            res.t,
            res.zeta,
            res.converged.astype(float),
            res.residual_norm,
            res.iterations,
            res.condition,
            res.ok.astype(float),
        ]
    )


def poses_csv(robot, res) -> str:
    """CSV text: one row per sample, columns :data:`COLUMNS` (SI units)."""
    out = io.StringIO()
    names = ", ".join(robot.coordinate_names[3:])
    out.write(
        f"# cdpr dk: robot {robot.name}, orientation {robot.orientation.name} "
        f"(e1, e2, e3 = {names}), sensors {', '.join(res.sensors)}; m, rad\n"
    )
    out.write(",".join(COLUMNS) + "\n")
    for row in _table(res):
        out.write(f"{row[0]:.6f}," + ",".join(f"{v:.12g}" for v in row[1:7]))
        out.write(f",{int(row[7])},{row[8]:.6g},{int(row[9])},{row[10]:.6g},{int(row[11])}\n")
    return out.getvalue()


def _summary(robot, path, log, res, out) -> dict:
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
