"""``cdpr calibrate LOG``: initial cable lengths (and swivel offsets) from a free-motion log."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

import numpy as np

from cdpr_pin.app import exit_codes
from cdpr_pin.app.commands import (
    add_robot_arguments,
    finite_float,
    positive_int,
    print_json,
    robot_from_args,
)
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.reporting import Progress

if TYPE_CHECKING:
    from cdpr_pin.experiments.logs import MeasurementLog
    from cdpr_pin.model.robot import Robot


NAME = "calibrate"
#: Report units of the noise groups (SI value x scale): lengths in mm, angles in degrees.
_NOISE_UNITS = {
    "lengths": (1e3, "mm"),
    "length_changes": (1e3, "mm"),
    "swivel": (180.0 / np.pi, "deg"),
    "inclinometer": (180.0 / np.pi, "deg"),
    "yaw": (180.0 / np.pi, "deg"),
}
FIRST_ROWS = 10  # rows of the first segment whose median l_i is the default l0 guess
HELP = "self-calibration of the initial cable lengths from a free-motion log (thesis Ch. 3)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from cdpr_pin.calibration import available_methods

    parser.add_argument("log", help="measurement log (CSV, docs/log_format.md)")
    add_robot_arguments(parser)
    parser.add_argument(
        "--method",
        choices=available_methods(),
        default=None,
        help="formulation (default: the most accurate one for the log's columns)",
    )
    parser.add_argument(
        "--velocity-equations",
        choices=("on", "off"),
        default=None,
        help="use the G_k equations (default: on for thesis methods, off for improved)",
    )
    parser.add_argument(
        "--initial-lengths",
        nargs="+",
        type=finite_float,
        metavar="L",
        help="guess of the cable lengths l_0 of the first segment [m] (default: the median "
        "l_i of the first 10 rows if the log has l_i columns, else the lengths at the "
        "robot's home pose)",
    )
    parser.add_argument(
        "--max-iterations",
        type=positive_int,
        default=100,
        help="iteration limit of the solver (default 100)",
    )
    parser.add_argument(
        "--sensors",
        metavar="YAML",
        help="sensor model (noise start values, mount, lag, per-channel overrides; "
        "docs/calibration.md); default: real-hardware defaults, noise re-estimated",
    )
    parser.add_argument(
        "--exclude",
        nargs="+",
        default=(),
        metavar="CHANNEL",
        help="channels not used (e.g. dsigma_2, l_1, roll, swivel, inclinometer)",
    )
    parser.add_argument(
        "--holds",
        choices=("auto", "find", "segments", "off"),
        default="auto",
        help="static holds: auto (default: the segments if they are holds, else a continuous "
        "log cut into holds when it looks like a hold experiment), find (always cut into "
        "holds), segments (as given), off (free motion); docs/static_holds.md",
    )
    parser.add_argument("--poses", action="store_true", help="include every pose in the JSON")


def _initial_lengths(robot: Robot, values: Any, log: MeasurementLog) -> Any:
    if values is None:
        if log.lengths is None:
            return None
        first = log.lengths[log.segments[0][:FIRST_ROWS]]  # a continuous log: its start
        guess = np.nanmedian(first, axis=0) if np.isfinite(first).any(axis=0).all() else None
        return guess
    if len(values) != robot.n_cables or min(values) <= 0:
        raise ConfigurationError(
            f"--initial-lengths: need {robot.n_cables} positive lengths [m] (one per cable of "
            f"robot {robot.name!r}), got {values}"
        )
    return np.array(values)


def run(args: argparse.Namespace) -> int:
    from cdpr_pin.calibration import CalibrationOptions, calibrate, load_sensor_model
    from cdpr_pin.experiments.log_checks import check_log_for_robot
    from cdpr_pin.experiments.logs import read_log

    robot = robot_from_args(args)
    log = read_log(args.log)
    check_log_for_robot(log, robot)
    initial = _initial_lengths(robot, args.initial_lengths, log)
    ve = None if args.velocity_equations is None else args.velocity_equations == "on"
    sensors = None if args.sensors is None else load_sensor_model(args.sensors)
    options = None
    if args.exclude or args.holds != "auto":
        options = CalibrationOptions(exclude=tuple(args.exclude), holds=args.holds)
    bar = Progress("calibration iteration")
    try:
        result = calibrate(
            robot,
            log,
            args.method,
            initial_lengths=initial,
            velocity_equations=ve,
            sensors=sensors,
            options=options,
            max_iterations=args.max_iterations,
            progress=lambda it, cost: bar.update(it, f"cost {cost:.6g}"),
        )
    finally:
        bar.close()
    payload = {"robot": robot.name, "log": args.log, "cables": robot.pulleys.names}
    payload.update(result.to_dict())
    if args.poses:
        payload["poses"] = result.poses
    if args.json:
        print_json(payload)
    else:
        _print_human(robot, result, log)
    return exit_codes.for_result(result)


def _print_human(robot: Robot, result: Any, log: MeasurementLog) -> None:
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
    holds = getattr(result, "extra", {}).get("holds")
    if holds is not None:
        print(holds["describe"])
    if not result.ok:
        print(f"NOT OK: {result.status}")
    obs = getattr(result, "observability", None)
    if obs is not None:
        for text in obs.weakest(2):
            print(f"weak direction {text} (sd from the data, not the noise, when s < 1)")
    for ch in getattr(result, "noise", ()):
        state = "re-estimated" if ch.estimated else "held (not estimable from this log)"
        scale, unit = _NOISE_UNITS.get(ch.group, (1.0, ""))
        sd, start = scale * ch.sd, scale * ch.start_sd
        print(f"noise {ch.name}: {sd:.3g} {unit} (start {start:.3g} {unit}) {state}")
    print(f"{'cable':>10} {'l0 [mm]':>12} {'std [mm]':>9} {'sigma0 [deg]':>13}")
    for i, name in enumerate(robot.pulleys.names):
        s0 = f"{np.degrees(result.sigma0[i]):13.3f}" if result.sigma0 is not None else " " * 13
        print(
            f"{name:>10} {result.initial_lengths[i] * 1e3:12.2f} "
            f"{result.initial_lengths_std[i] * 1e3:9.2f} {s0}"
        )
