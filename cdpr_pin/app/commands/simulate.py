"""``cdpr simulate``: run a free-motion experiment, write the measurement log and ground truth."""

from __future__ import annotations

import argparse
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from cdpr_pin.app.commands import (
    add_output_arguments,
    add_robot_arguments,
    add_tension_arguments,
    nonnegative_int,
    print_json,
    robot_from_args,
    run_metadata,
    tension_limits_from_args,
)
from cdpr_pin.reporting import labelled

if TYPE_CHECKING:
    from cdpr_pin.experiments.logs import MeasurementLog
    from cdpr_pin.model.robot import Robot


NAME = "simulate"
HELP = "simulate a free-motion experiment (P0, A-D or a YAML): writes log.csv and truth.json"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("config", help="shipped configuration (P0, A, B, C, D) or a YAML path")
    add_output_arguments(parser, "folder", required=True,
                         help="output folder (created if needed)")  # fmt: skip
    parser.add_argument(
        "--seed", type=nonnegative_int, default=0, help="seed of the sensor noise (>= 0)"
    )
    parser.add_argument(
        "--encoders",
        choices=("absolute", "incremental"),
        default=None,
        help="swivel encoder type (default: the configuration's)",
    )
    add_tension_arguments(parser)
    add_robot_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from cdpr_pin.experiments.logs import write_log
    from cdpr_pin.experiments.runner import load_config, run_experiment, summarize
    from cdpr_pin.experiments.truth import write_truth
    from cdpr_pin.outputs import RunFolder, write_json

    t0 = time.perf_counter()
    robot = robot_from_args(args)
    config = load_config(args.config)
    limits = tension_limits_from_args(robot, args)
    meta = run_metadata(args, robot, config=config.name, seed=args.seed, tension_limits=limits)
    run_folder = RunFolder(args.out, force=args.force, command=meta["command"], metadata=meta)
    log, truth = run_experiment(
        robot,
        config,
        seed=args.seed,
        encoders=args.encoders,
        progress=labelled(f"simulating {config.name}: swing"),
        tension_limits=limits,
    )
    summary = summarize(robot, log, truth)
    summary.update(config=config.name, robot=robot.name, seed=args.seed,
                   log=str(run_folder.path / "log.csv"),
                   truth=str(run_folder.path / "truth.json"))  # fmt: skip
    with run_folder.writing() as folder:
        write_log(folder / "log.csv", log)
        write_truth(folder / "truth.json", truth)
        summary["elapsed_s"] = time.perf_counter() - t0
        write_json(folder / "summary.json", summary)
    if args.json:
        print_json(summary)
    else:
        _print_human(robot, config, log, summary)
    return 0


def _print_human(robot: Robot, config: Any, log: MeasurementLog, summary: dict[str, Any]) -> None:
    names = [robot.coordinate_names[i] for i in robot.controlled]
    print(f"experiment {config.name!r} on robot {robot.name!r} (seed {summary['seed']})")
    print(f"  {config.description}")
    print(f"  {log.n_samples} samples at {config.sampling_rate:g} Hz, {config.n_segments} swings")
    print(f"  sensors: {config.sensors.describe()}")
    free = ", ".join(robot.coordinate_names[i] for i in robot.free)
    print(
        f"{'seg':>3} {'samples':>7}  centre ({', '.join(names)}) [mm, deg]"
        f"{'':>8}f [Hz]{'':>8}tension [N]  swing {free} [deg]"
    )
    for seg in summary["segments"]:
        c = seg["centre"][list(robot.controlled)]
        shown = [f"{v * 1e3:7.1f}" if i < 3 else f"{np.degrees(v):6.2f}"
                 for i, v in zip(robot.controlled, c)]  # fmt: skip
        freqs = " ".join(f"{f:6.3f}" for f in seg["frequencies"])
        amp = " ".join(f"{np.degrees(a):5.2f}" for a in seg["free_amplitude"])
        print(
            f"{seg['segment']:>3} {seg['samples']:>7}  {' '.join(shown)}  {freqs}"
            f"  {seg['tension_min']:6.2f}-{seg['tension_max']:6.2f}  {amp}"
        )
    print(f"wrote {summary['log']} and {summary['truth']}")
