"""``cdpr workspace``: static workspace of a robot over a grid of controlled coordinates, or
(n >= 6 cables) its wrench-feasible workspace over a grid of poses (``--wrench``)."""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cdpr_pin.app.commands import (
    add_grid_arguments,
    add_output_arguments,
    add_robot_arguments,
    add_tension_arguments,
    finite_float,
    grid_from_args,
    print_json,
    robot_from_args,
    run_metadata,
    tension_limits_from_args,
)
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.reporting import labelled, progress

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.statics.workspace import Workspace
    from cdpr_pin.statics.wrench_workspace import WrenchWorkspace


NAME = "workspace"
HELP = (
    "static workspace: feasible equilibria over a grid of controlled coordinates "
    "(n >= 6 cables: the wrench-feasible poses, --wrench)"
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_robot_arguments(parser)
    add_grid_arguments(parser)
    add_tension_arguments(parser)
    parser.add_argument(
        "--wrench",
        nargs=6,
        type=finite_float,
        metavar=("FX", "FY", "FZ", "MX", "MY", "MZ"),
        default=None,
        help="n >= 6 cables: half-widths [N, N m] of the box of external wrenches (world "
        "axes, about P) the tensions must balance with the weight (default: none)",
    )
    parser.add_argument(
        "--length-scale",
        type=finite_float,
        default=1.0,
        metavar="M",
        help="n >= 6 cables: reference length [m] dividing moments in the margin (default 1)",
    )
    add_output_arguments(parser, "file", help="write all points to a .csv table (with a "
                         ".meta.json sidecar) or a .npz file")  # fmt: skip
    parser.add_argument(
        "--plot", default=None, metavar="FILE.png",
        help="draw the smallest tension on sections z = const (grid through the home pose)",
    )  # fmt: skip


def _check_out(args: argparse.Namespace) -> Any:
    from cdpr_pin.outputs import check_output_file

    if not args.out:
        return None
    path = check_output_file(args.out, args.force)
    if path.suffix not in (".csv", ".npz"):
        raise ConfigurationError(f"--out: use a .csv or .npz file name, got {path}")
    return path


def run(args: argparse.Namespace) -> int:
    from cdpr_pin.statics import static_workspace

    t0 = time.perf_counter()
    robot = robot_from_args(args)
    if not robot.under_actuated:
        return _run_wrench(robot, args, t0)
    if args.wrench is not None:
        raise ConfigurationError(
            f"--wrench: a robot with {robot.n_cables} < 6 cables balances only the "
            "equilibrium wrench of each pose (its static workspace); --wrench needs n >= 6"
        )
    out = _check_out(args)
    limits = tension_limits_from_args(robot, args)
    box, shape, grid = grid_from_args(robot, args)
    ws = static_workspace(robot, grid, limits, progress=progress)
    summary = _summary(robot, ws)
    summary.update(box=box, grid=list(shape), elapsed_s=time.perf_counter() - t0)
    if out is not None:
        meta = run_metadata(args, robot, box=box, grid=list(shape), tension_limits=limits)
        _write(out, robot, ws, meta)
        summary["out"] = str(out)
    if args.plot:
        from cdpr_pin.statics.figures import workspace_figure

        summary["plot"] = str(workspace_figure(robot, ws, args.plot))
    return _finish(args, summary, _print_human)


def _finish(
    args: argparse.Namespace, summary: dict, show: Callable[[dict[str, Any]], object]
) -> int:
    if args.json:
        print_json(summary)
    else:
        show(summary)
    return 0


def _run_wrench(robot: Robot, args: argparse.Namespace, t0: float) -> int:
    """n >= 6 cables: the wrench-feasible workspace over a grid of poses."""
    from cdpr_pin.statics.wrench_workspace import box_wrenches, wrench_feasible

    if args.plot:
        raise ConfigurationError(
            "--plot draws the tensions of a static workspace (n < 6 cables); for the "
            f"{robot.n_cables}-cable robot {robot.name!r} write the poses with --out"
        )
    out = _check_out(args)
    limits = tension_limits_from_args(robot, args)
    box, shape, grid = grid_from_args(robot, args)
    half = [0.0] * 6 if args.wrench is None else list(args.wrench)
    ws = wrench_feasible(robot, grid, box_wrenches(half[:3], half[3:]), limits,
                         length_scale=args.length_scale,
                         progress=labelled("wrench-feasible workspace"))  # fmt: skip
    f = ws.feasible
    summary = {
        "robot": robot.name,
        "points": len(ws),
        "feasible": int(f.sum()),
        "tension_limits": list(ws.tension_limits),
        "wrench_half_widths": half,
        "length_scale": ws.length_scale,
        "pose_ranges": _ranges(ws.zeta[f], robot.coordinate_names, [i >= 3 for i in range(6)]),
        "margin_range": [float(ws.margin[f].min()), float(ws.margin[f].max())] if f.any() else None,
        "box": box,
        "grid": list(shape),
        "elapsed_s": time.perf_counter() - t0,
    }
    if out is not None:
        meta = run_metadata(args, robot, box=box, grid=list(shape), tension_limits=limits,
                            wrench_half_widths=half, length_scale=ws.length_scale)  # fmt: skip
        _write_wrench(out, robot, ws, meta)
        summary["out"] = str(out)
    return _finish(args, summary, _print_wrench)


def _ranges(values: Any, names: Sequence[str], angle_mask: Any) -> Any:
    out = {}
    for k, name in enumerate(names):
        col = values[:, k] if len(values) else np.array([np.nan])
        out[name] = {"min": float(np.min(col)), "max": float(np.max(col)),
                     "unit": "rad" if angle_mask[k] else "m"}  # fmt: skip
    return out


def _summary(robot: Robot, ws: Workspace) -> dict:
    names = robot.coordinate_names
    f = ws.feasible
    return {
        "robot": robot.name,
        "points": len(ws),
        "converged": int(ws.converged.sum()),
        "stable": int(ws.stable.sum()),
        "feasible": int(f.sum()),
        "tension_limits": list(ws.tension_limits),
        "pose_ranges": _ranges(ws.zeta[f], names, [i >= 3 for i in range(6)]),
        "tension_range": [float(ws.tensions[f].min()), float(ws.tensions[f].max())]
        if f.any()
        else None,
    }


def _print_ranges(pose_ranges: dict) -> None:
    for name, r in pose_ranges.items():
        if r["unit"] == "m":
            print(f"  {name:>6}: {r['min'] * 1e3:9.1f} .. {r['max'] * 1e3:9.1f} mm")
        else:
            print(f"  {name:>6}: {np.degrees(r['min']):9.2f} .. {np.degrees(r['max']):9.2f} deg")


def _print_human(s: dict) -> None:
    print(f"robot {s['robot']!r}: {s['points']} grid points, {s['converged']} converged, "
          f"{s['stable']} stable, {s['feasible']} feasible")  # fmt: skip
    low, high = s["tension_limits"]
    print(f"tension limits: {low:g} N to {high:g} N")
    if not s["feasible"]:
        print("no feasible point")
        return
    print("ranges over the feasible points:")
    _print_ranges(s["pose_ranges"])
    print(f"  tension: {s['tension_range'][0]:.3f} .. {s['tension_range'][1]:.3f} N")
    for key in ("out", "plot"):
        if key in s:
            print(f"wrote {s[key]}")


def _print_wrench(s: dict) -> None:
    low, high = s["tension_limits"]
    print(
        f"robot {s['robot']!r}: {s['points']} poses, {s['feasible']} wrench-feasible "
        f"(external wrench half-widths {s['wrench_half_widths']} N, N m; tension limits "
        f"{low:g} N to {high:g} N)"
    )
    if not s["feasible"]:
        print("no feasible pose")
    else:
        print("ranges over the feasible poses:")
        _print_ranges(s["pose_ranges"])
        lo, hi = s["margin_range"]
        print(f"  margin: {lo:.3f} .. {hi:.3f} N (moments / {s['length_scale']:g} m)")
    if "out" in s:
        print(f"wrote {s['out']}")


def coordinate_unit(index: int) -> str:
    return "m" if index < 3 else "rad"


def table_columns(robot: Robot, ws: Workspace) -> tuple[dict, dict]:
    """Columns (name -> values) and units of the workspace table (docs/log_format.md)."""
    from cdpr_pin.tables import column_name

    names = robot.coordinate_names
    cols, units = {}, {}

    def add(quantity: str, unit: str | None, values: Any) -> None:
        name = column_name(quantity, unit)
        cols[name], units[name] = values, unit

    for k, i in enumerate(robot.controlled):
        add(f"grid_{names[i]}", coordinate_unit(i), ws.controlled[:, k])
    for i in range(6):
        add(names[i], coordinate_unit(i), ws.zeta[:, i])
    for j in range(robot.n_cables):
        add(f"tau_{j + 1}", "N", ws.tensions[:, j])
    for flag in ("converged", "stable", "feasible"):
        add(flag, None, getattr(ws, flag))
    add("residual_norm", None, ws.residual)
    units["residual_norm"] = "N, N m (norm of the six equilibrium equations)"
    add("iterations", None, ws.iterations)
    return cols, units


def wrench_table_columns(robot: Robot, ws: WrenchWorkspace) -> tuple[dict, dict]:
    """Columns and units of the wrench-feasible workspace table (docs/log_format.md)."""
    from cdpr_pin.tables import column_name

    names = robot.coordinate_names
    cols, units = {}, {}
    for i in range(6):
        name = column_name(names[i], coordinate_unit(i))
        cols[name], units[name] = ws.zeta[:, i], coordinate_unit(i)
    cols["feasible"], cols["margin_N"], cols["rank"] = ws.feasible, ws.margin, ws.rank
    units.update(margin_N="N (moments divided by length_scale)")
    return cols, units


def _write(path: Path, robot: Robot, ws: Workspace, meta: dict[str, Any]) -> None:
    cols, units = table_columns(robot, ws)
    arrays = dict(controlled=ws.controlled, zeta=ws.zeta, tensions=ws.tensions,
                  converged=ws.converged, stable=ws.stable, feasible=ws.feasible,
                  residual=ws.residual)  # fmt: skip
    array_units = {"controlled": "m, rad", "zeta": "m, rad", "tensions": "N",
                   "residual": "N, N m"}  # fmt: skip
    _write_arrays(path, robot, ws, meta, (cols, units), (arrays, array_units))


def _write_wrench(path: Path, robot: Robot, ws: WrenchWorkspace, meta: dict[str, Any]) -> None:
    arrays = dict(zeta=ws.zeta, feasible=ws.feasible, margin=ws.margin, rank=ws.rank,
                  wrenches=ws.wrenches)  # fmt: skip
    array_units = {"zeta": "m, rad", "margin": "N", "wrenches": "N, N m"}
    _write_arrays(path, robot, ws, meta, wrench_table_columns(robot, ws), (arrays, array_units))


def _write_arrays(
    path: Path,
    robot: Robot,
    ws: Workspace | WrenchWorkspace,
    meta: dict[str, Any],
    table: Any,
    arrays: Any,
) -> None:
    """``path`` as a .csv table (columns, units) with its sidecar, or as an .npz of
    ``arrays`` (name -> array, name -> unit) with a JSON sidecar of the units."""
    from cdpr_pin.outputs import atomic_path, write_json
    from cdpr_pin.tables import sidecar_path, write_table

    if path.suffix == ".csv":
        write_table(path, *table, meta)  # type: ignore[call-arg]
        return
    values, units = arrays
    with atomic_path(path) as tmp:
        np.savez(tmp, **values, tension_limits=np.array(ws.tension_limits),
                 coordinate_names=np.array(robot.coordinate_names))  # fmt: skip
    units = {**units, "tension_limits": "N"}
    write_json(sidecar_path(path), {"format": "cdpr_pin.arrays/1", "file": path.name,
                                    "units": units, "metadata": meta})  # fmt: skip
