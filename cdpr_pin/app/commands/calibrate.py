"""``cdpr calibrate LOG``: initial cable lengths (and swivel offsets) from a free-motion log."""

from __future__ import annotations

import sys

import numpy as np

from cdpr_pin.app.commands import add_robot_arguments, print_json, robot_from_args

NAME = "calibrate"
HELP = "self-calibration of the initial cable lengths from a free-motion log (thesis Ch. 3)"


def add_arguments(parser) -> None:
    from cdpr_pin.calibration import METHODS

    parser.add_argument("log", help="measurement log (CSV, docs/log_format.md)")
    add_robot_arguments(parser)
    parser.add_argument(
        "--method",
        choices=METHODS,
        default=None,
        help="formulation (default: the most accurate one for the log's columns)",
    )
    parser.add_argument(
        "--velocity-equations",
        choices=("on", "off"),
        default=None,
        help="use the G_k equations (default: on for thesis methods, off for improved)",
    )
    parser.add_argument("--poses", action="store_true", help="include every pose in the JSON")


def run(args) -> int:
    from cdpr_pin.calibration import calibrate
    from cdpr_pin.experiments.logs import read_log

    robot = robot_from_args(args)
    log = read_log(args.log)
    ve = None if args.velocity_equations is None else args.velocity_equations == "on"
    report = None if args.json else _progress
    result = calibrate(robot, log, args.method, velocity_equations=ve, progress=report)
    payload = {"robot": robot.name, "log": args.log, "cables": robot.pulleys.names}
    payload.update(result.to_dict())
    if args.poses:
        payload["poses"] = result.poses
    if args.json:
        print_json(payload)
    else:
        sys.stderr.write("\n")
        _print_human(robot, result, log)
    return 0 if result.converged else 1


def _progress(iteration, cost) -> None:
    sys.stderr.write(f"\rcalibrating: iteration {iteration}, cost {cost:.6g}   ")
    sys.stderr.flush()


def _print_human(robot, result, log) -> None:
    status = "converged" if result.converged else "NOT converged"
    print(
        f"method {result.method}: {status} after {result.iterations} iterations "
        f"({result.message}); {log.n_samples} samples, {len(log.segments)} segments"
    )
    print(
        f"{result.n_equations} equations, {result.n_unknowns} unknowns; global rank "
        f"{result.rank}/{result.n_globals}, condition {result.condition:.3g}"
    )
    if not result.well_posed:
        print("WARNING: the initial lengths are not observable from this log (rank deficient)")
    print(f"{'cable':>10} {'l0 [mm]':>12} {'std [mm]':>9} {'sigma0 [deg]':>13}")
    for i, name in enumerate(robot.pulleys.names):
        s0 = f"{np.degrees(result.sigma0[i]):13.3f}" if result.sigma0 is not None else " " * 13
        print(
            f"{name:>10} {result.initial_lengths[i] * 1e3:12.2f} "
            f"{result.initial_lengths_std[i] * 1e3:9.2f} {s0}"
        )
