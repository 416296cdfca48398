"""``cdpr demo``: the whole pipeline on an embedded robot, with a human summary."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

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
from cdpr_pin.reporting import is_quiet

NAME = "demo"
HELP = (
    "end-to-end demo: workspace, simulated experiment, self-calibration, direct "
    "kinematics, sensitivity maps"
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_robot_arguments(parser)
    add_output_arguments(parser, "folder", default="cdpr_demo",
                         help="output folder (default: cdpr_demo)")  # fmt: skip
    parser.add_argument(
        "--config",
        default=None,
        help="experiment: P0, A, B, C, D or a YAML (default: C for the thesis robot, else "
        "swing centres chosen in the robot's static workspace; n >= 6 cables: none)",
    )
    parser.add_argument(
        "--seed", type=nonnegative_int, default=0, help="seed of the sensor noise (>= 0)"
    )
    add_tension_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from cdpr_pin.app.demo import run_demo

    robot = robot_from_args(args)
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        print(f"[{time.perf_counter() - t0:6.1f} s] {msg}", file=sys.stderr, flush=True)

    results = run_demo(
        robot,
        args.config,
        args.seed,
        args.out,
        log_step=None if args.json or is_quiet() else say,
        force=args.force,
        tension_limits=tension_limits_from_args(robot, args),
        metadata=run_metadata(args, robot, config=args.config, seed=args.seed),
    )
    constrained = "calibration" not in results
    if args.json:
        print_json(results)
    elif constrained:
        _summary_fully_constrained(results, args.out)
    else:
        _summary(results, args.out)
    failed = results["direct_kinematics"]["failed"]
    cal = results.get("calibration", {})
    calibrated = constrained or cal.get("skipped") or cal["converged"]
    return 0 if calibrated and failed == 0 else 1


def _summary_fully_constrained(r: dict, out: Path) -> None:
    ws, dk, sens = r["workspace"], r["direct_kinematics"], r["sensitivity"]
    print(f"cdpr demo: robot {r['robot']!r} (fully constrained: no free motion to calibrate)")
    low, high = ws["tension_limits"]
    print(f"wrench-feasible workspace: {ws['feasible']} of {ws['points']} poses, tension "
          f"limits {low:g}-{high:g} N")  # fmt: skip
    print(
        f"direct kinematics from lengths at {dk['samples']} poses, from the home pose: exact "
        f"lengths {dk['failed']} failed, max error "
        f"{dk['max_position_error_exact_lengths'] * 1e3:.2g} mm"
    )
    if dk["max_position_error"] is not None:
        print(
            f"  lengths +-{dk['dl_max'] * 1e3:g} mm: {dk['perturbed_not_converged']} not "
            f"converged, {dk['perturbed_flagged']} flagged; position error median "
            f"{dk['median_position_error'] * 1e3:.2f} mm, max {dk['max_position_error'] * 1e3:.2f}"
            f" mm ({dk['max_error_over_bound']:.2f} of the first-order bound)"
        )
    p, o = sens["position"], sens["orientation"]
    print(
        f"sensitivity over {sens['points']} poses: position {p[0]:.2f}-{p[1]:.2f} mm/mm, "
        f"orientation {np.degrees(o[0]) / 1e3:.3f}-{np.degrees(o[1]) / 1e3:.3f} deg/mm"
    )
    acc = sens["home_accuracy"]
    print(
        f"  home accuracy for dl_max = {acc['dl_max'] * 1e3:g} mm: "
        f"{acc['position'] * 1e3:.1f} mm, {np.degrees(acc['orientation']):.2f} deg"
    )
    print(f"wrote {out}/: " + ", ".join(r.get("files", {}).values()))
    print(f"total time {r['elapsed_s']:.1f} s")


def _summary(r: dict, out: Path) -> None:
    ws, cal, dk, sens = r["workspace"], r["calibration"], r["direct_kinematics"], r["sensitivity"]
    print(f"cdpr demo: robot {r['robot']!r}, experiment {r['config']}, seed {r['seed']}")
    print(
        f"static workspace: {ws['feasible']} of {ws['points']} grid points feasible, "
        f"tensions {ws['tension_range'][0]:.2f}-{ws['tension_range'][1]:.2f} N"
    )
    exp = r["experiment"]
    print(
        f"experiment: {exp['segments']} swings, {exp['samples']} samples at "
        f"{1 / exp['sample_period']:.0f} Hz"
    )
    thesis = r["robot"] == "thesis"
    if cal.get("skipped"):
        print(f"self-calibration: skipped ({cal['reason']})")
    else:
        _print_calibration(cal, thesis)
    if dk["max_position_error"] is not None:
        mm = {k: dk[k] * 1e3 for k in ("median_position_error", "max_position_error")}
        deg = {k: np.degrees(dk[k]) for k in ("median_angle_error", "max_angle_error")}
        sensors = " + ".join(dk["sensors"]).replace("_", "/")
        print(
            f"direct kinematics ({dk['initial_lengths']} {sensors}): {dk['samples']} samples, "
            f"{dk['failed']} failed; position error median {mm['median_position_error']:.2f} "
            f"mm, max {mm['max_position_error']:.2f} mm; rotation error median "
            f"{deg['median_angle_error']:.3f} deg, max {deg['max_angle_error']:.3f} deg"
        )
    versus = " (ours vs thesis)" if thesis else ""
    print(f"sensitivity over {sens['points']} feasible poses{versus}:")
    for name, v in sens["ranges"].items():
        ref = f" (thesis {v['thesis'][0]:.2f}-{v['thesis'][1]:.2f})" if "thesis" in v else ""
        print(f"  {name:>14}: {v['ours'][0]:.2f}-{v['ours'][1]:.2f} {v['unit']}{ref}")
    acc = sens["centre_accuracy"]
    print(
        f"  centre accuracy for dl_max = {acc['dl_max'] * 1e3:g} mm, "
        f"{np.degrees(acc['tilt_max']):g} deg: {acc['position'] * 1e3:.1f} mm, "
        f"{np.degrees(acc['yaw']):.1f} deg" + (" (thesis about 20 mm / 8 deg)" if thesis else "")
    )
    print(f"wrote {out}/: " + ", ".join(r.get("files", {}).values()))
    print(f"total time {r['elapsed_s']:.1f} s")


def _print_calibration(cal: dict, thesis: bool) -> None:
    print(f"self-calibration ({cal['method']}, converged={cal['converged']}):")
    print(
        f"{'cable':>7} {'true l0 [mm]':>13} {'estimate [mm]':>14} {'error [mm]':>11} "
        f"{'2 sd [mm]':>10}"
    )
    rows = zip(cal["true_initial_lengths"], cal["initial_lengths"], cal["error"],
               cal["initial_lengths_std"])  # fmt: skip
    for i, (lt, le, e, s) in enumerate(rows):
        print(f"{i + 1:>7} {lt * 1e3:13.2f} {le * 1e3:14.2f} {e * 1e3:11.2f} {2 * s * 1e3:10.2f}")
    print(
        f"  largest |error| {cal['max_abs_error'] * 1e3:.2f} mm ({cal['max_abs_percent']:.3f} %)"
        + ("; thesis best: about 10 mm (0.5 %)" if thesis else "")
    )
