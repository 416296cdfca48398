"""``cdpr sensitivity``: sensitivity and accuracy map over the static workspace (thesis Ch. 4);
with n >= 6 cables over the wrench-feasible poses of a pose grid, lengths (or swivel angles)
alone; ``--angles`` names the RPY angles measured besides (default: roll and pitch for 4-5
cables, roll, pitch and yaw for 3, none for 6 or more).

Writes ``DIR/sensitivity_map.csv`` (the table convention of :mod:`cdpr_pin.tables`, with
``sensitivity_map.meta.json``) and ``.npz`` (SI units), ``summary.json``, the figures (PNG)
and ``DIR/scene.html`` (standalone Meshcat page), all at once when the run finishes
(:class:`cdpr_pin.outputs.RunFolder`); ``--view`` also serves the scene on localhost and
prints its URL. Bounds are SI: ``--measurement-bound`` in m (lengths) or rad (swivel),
``--tilt-bound`` in rad.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from cdpr_pin.app.commands import (
    add_grid_arguments,
    add_output_arguments,
    add_robot_arguments,
    add_tension_arguments,
    finite_float,
    grid_from_args,
    parse_grid,
    print_json,
    robot_from_args,
    run_metadata,
    tension_limits_from_args,
)
from cdpr_pin.exceptions import ConfigurationError, SingularPoseError
from cdpr_pin.reporting import labelled, progress
from cdpr_pin.sensitivity.maps import FIELDS

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.sensitivity.maps import SensitivityMap
    from cdpr_pin.statics.workspace import Workspace
    from cdpr_pin.statics.wrench_workspace import WrenchWorkspace


__all__ = ["parse_grid"]  # kept here for callers of release 0.1

NAME = "sensitivity"
HELP = (
    "sensitivity indices and accuracy bounds over the static workspace (thesis Ch. 4; n >= 6 "
    "cables: over the wrench-feasible poses)"
)
SI_UNITS = {"position_error": "m", "yaw_error": "rad", "condition": "-"}
DEFAULT_BOUNDS = {"lengths": 0.02, "swivel": float(np.radians(0.5))}  # thesis Secs. 3.1, 4.2


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_robot_arguments(parser)
    add_grid_arguments(parser)
    add_tension_arguments(parser)
    parser.add_argument(
        "--measured",
        choices=("lengths", "swivel"),
        default="lengths",
        help="measured cable quantity of the indices: lengths (default) or swivel angles",
    )
    parser.add_argument(
        "--angles",
        nargs="*",
        choices=("roll", "pitch", "yaw"),
        default=None,
        help="RPY angles measured by attitude sensors (default: roll pitch for 4-5 cables, "
        "roll pitch yaw for 3, none for 6 or more; --angles alone: none)",
    )
    parser.add_argument(
        "--measurement-bound", type=finite_float, default=None,
        help="max measurement error [m or rad] (default 0.02 m lengths, 0.5 deg swivel)",
    )  # fmt: skip
    parser.add_argument(
        "--tilt-bound", type=finite_float, default=float(np.radians(0.2)),
        help="max roll/pitch error [rad] (default 0.2 deg)",
    )  # fmt: skip
    add_output_arguments(parser, "folder", required=True, help="output folder")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--view", action="store_true", help="serve the Meshcat scene")
    parser.add_argument(
        "--host", default="127.0.0.1",
        help="with --view: address to serve on (default 127.0.0.1; 0.0.0.0 for every interface)",
    )  # fmt: skip
    parser.add_argument(
        "--color", default="position", help="field colouring the points (default position)"
    )
    parser.add_argument(
        "--serve-seconds", type=finite_float, default=None,
        help="with --view: stop serving after this many seconds (default: until Ctrl-C)",
    )  # fmt: skip


def measured_angles(robot: Robot, args: argparse.Namespace) -> tuple[int, ...]:
    """RPY indices of the measured angles: ``--angles``, else the fewest that make the 6
    measurements of a pose (roll, pitch, yaw for 3 cables); checked before any work."""
    from cdpr_pin.sensitivity.linearization import check_robot

    angles = args.angles
    if angles is None and robot.n_cables == 3:
        angles = ("roll", "pitch", "yaw")
    return check_robot(robot, None if angles is None else tuple(angles))


def _workspace(robot: Robot, args: argparse.Namespace) -> tuple[Any, ...]:
    """The mapped poses: the static workspace (n < 6) or the wrench-feasible poses of a pose
    grid (n >= 6: the weight alone, the tension limits)."""
    box, shape, grid = grid_from_args(robot, args)
    limits = tension_limits_from_args(robot, args)
    ws: Workspace | WrenchWorkspace
    if robot.under_actuated:
        from cdpr_pin.statics import static_workspace

        ws = static_workspace(robot, grid, limits, progress=progress)
    else:
        from cdpr_pin.statics.wrench_workspace import wrench_feasible

        ws = wrench_feasible(robot, grid, None, limits,
                             progress=labelled("wrench-feasible workspace"))  # fmt: skip
    return box, shape, grid, ws


def _centre_pose(robot: Robot, grid: NDArray[np.float64], smap: SensitivityMap) -> Any:
    """Equilibrium at the centre of the grid box (nearest mapped point if it fails)."""
    from cdpr_pin.statics import inverse_geometrico_static

    centre = 0.5 * (grid.min(axis=0) + grid.max(axis=0))
    eq = inverse_geometrico_static(robot, centre)  # n >= 6: the grid is of whole poses
    if getattr(eq, "converged", False):
        return np.asarray(eq.zeta)
    k = np.argmin(np.linalg.norm(smap.zeta[:, list(robot.controlled)] - centre, axis=1))
    return smap.zeta[k]


def _angle_names(indices: Sequence[int]) -> list[str]:
    from cdpr_pin.sensitivity.linearization import ANGLE_NAMES

    return [ANGLE_NAMES[i - 3] for i in indices]


def _summary(
    robot: Robot, smap: SensitivityMap, ws: Workspace | WrenchWorkspace, centre: Any, seconds: float
) -> dict:
    from cdpr_pin.sensitivity import max_errors
    from cdpr_pin.sensitivity.units import REPORT, to_report

    ranges = smap.ranges()
    fields = {}
    for name, (lo, hi) in ranges.items():
        unit, _ = REPORT[smap.measured][name]
        fields[name] = {
            "min": lo,
            "max": hi,
            "si_unit": {**smap.units, **SI_UNITS}.get(name),
            "report_unit": unit,
            "report_min": float(to_report(smap.measured, name, lo)),
            "report_max": float(to_report(smap.measured, name, hi)),
        }
    try:
        pos, yaw = max_errors(
            robot,
            centre,
            smap.measured,
            measurement_bound=smap.measurement_bound,
            tilt_bound=smap.tilt_bound,
            measured_angles=smap.measured_angles,
        )
    except SingularPoseError:
        pos = yaw = float("nan")
    return {
        "robot": robot.name,
        "measured": smap.measured,
        "measured_angles": _angle_names(smap.measured_angles),
        "grid_points": len(ws),
        "feasible_points": len(smap),
        "singular_points": int(smap.singular.sum()),
        "measurement_bound": smap.measurement_bound,
        "tilt_bound": smap.tilt_bound,
        "ranges": fields,
        "centre": {"zeta": centre, "position_error": pos, "yaw_error": yaw},
        "elapsed_s": seconds,
    }


def _print_human(summary: dict[str, Any]) -> None:
    print(
        f"{summary['robot']}: {summary['feasible_points']} feasible of {summary['grid_points']} "
        f"grid points, measured {summary['measured']} ({summary['singular_points']} singular), "
        f"{summary['elapsed_s']:.1f} s"
    )
    for name, r in summary["ranges"].items():
        print(
            f"  {name:15s} {r['report_min']:10.4g} .. {r['report_max']:<10.4g} {r['report_unit']}"
        )
    c = summary["centre"]
    p = ", ".join(f"{v:.3f}" for v in c["zeta"][:3])
    print(
        f"  centre p = [{p}] m: max position error {c['position_error'] * 1000:.1f} mm, "
        f"max yaw error {np.degrees(c['yaw_error']):.2f} deg"
    )
    for name, path in summary["files"].items():
        print(f"  wrote {name}: {path}")


def _write(
    smap: SensitivityMap,
    out: Path,
    figures: bool,
    robot: Robot,
    centre: Any,
    color: Any,
    meta: dict[str, Any],
) -> dict:
    from cdpr_pin.sensitivity.figures import accuracy_figure, sensitivity_figures
    from cdpr_pin.sensitivity.units import label, to_report
    from cdpr_pin.tables import sidecar_path
    from cdpr_pin.viewer import export_html

    csv_path = smap.to_csv(out / "sensitivity_map.csv", robot.coordinate_names, meta)
    files = {"csv": csv_path, "csv_metadata": sidecar_path(csv_path),
             "npz": smap.to_npz(out / "sensitivity_map.npz")}  # fmt: skip
    if figures and np.any(~smap.singular):
        figs = sensitivity_figures(smap, out)
        files["figure_measured"] = figs["measured"]
        if "tilt" in figs:
            files["figure_tilt"] = figs["tilt"]
        files["figure_accuracy"] = accuracy_figure(smap, out / f"accuracy_{smap.measured}.png")
    values = to_report(smap.measured, color, smap.values(color))
    if np.isfinite(values).any():
        files["html"] = export_html(
            robot, centre, out / "scene.html", smap.points, values, label(smap.measured, color)
        )
    else:
        sys.stderr.write(f"no finite {color} value (all points singular): no scene.html\n")
    return {k: Path(v).name for k, v in files.items()}


def _start_viewer(robot: Robot, centre: Any, smap: SensitivityMap, color: Any, host: str) -> Any:
    from cdpr_pin.sensitivity.units import label, to_report
    from cdpr_pin.viewer import show

    values = to_report(smap.measured, color, smap.values(color))
    return show(robot, centre, smap.points, values, label(smap.measured, color), host=host)


def run(args: argparse.Namespace) -> int:
    from cdpr_pin.outputs import RunFolder, write_json
    from cdpr_pin.sensitivity import sensitivity_map

    if args.color not in FIELDS:
        raise ConfigurationError(f"--color must be one of {FIELDS}, got {args.color!r}")
    robot = robot_from_args(args)
    bound = args.measurement_bound
    bound = DEFAULT_BOUNDS[args.measured] if bound is None else bound
    angles = measured_angles(robot, args)
    meta = run_metadata(args, robot, measured=args.measured, measurement_bound=bound,
                        tilt_bound=args.tilt_bound,
                        measured_angles=_angle_names(angles))  # fmt: skip
    run_folder = RunFolder(args.out, force=args.force, command=meta["command"], metadata=meta)
    t0 = time.perf_counter()
    box, shape, grid, ws = _workspace(robot, args)
    meta.update(box=box, grid=list(shape), tension_limits=list(ws.tension_limits))
    smap = sensitivity_map(robot, ws, args.measured, measurement_bound=bound,
                           tilt_bound=args.tilt_bound, measured_angles=angles,
                           progress=labelled("sensitivity map"))  # fmt: skip
    centre = _centre_pose(robot, grid, smap)
    summary = _summary(robot, smap, ws, centre, time.perf_counter() - t0)
    summary.update(box=box, grid=list(shape), tension_limits=list(ws.tension_limits))
    with run_folder.writing() as folder:
        files = _write(smap, folder, not args.no_figures, robot, centre, args.color, meta)
        write_json(folder / "summary.json", {**summary, "files": files})
    summary["files"] = {k: str(run_folder.path / v) for k, v in files.items()}
    viewer = None
    if args.view:
        if "html" not in files:
            raise ConfigurationError(f"--view: no finite {args.color} value to show")
        viewer = _start_viewer(robot, centre, smap, args.color, args.host)
        summary["url"] = viewer.url
    if args.json:
        print_json(summary)
    else:
        _print_human(summary)
    if viewer is not None:  # its URL was printed once, on stderr, when it started
        viewer.wait(args.serve_seconds)  # until Ctrl-C, SIGTERM or --serve-seconds
    return 0
