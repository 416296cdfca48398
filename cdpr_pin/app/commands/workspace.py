"""``cdpr workspace``: static workspace of a robot over a grid of controlled coordinates."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from cdpr_pin.app.commands import (
    add_grid_arguments,
    add_output_arguments,
    add_robot_arguments,
    add_tension_arguments,
    grid_from_args,
    print_json,
    robot_from_args,
    run_metadata,
    tension_limits_from_args,
)
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.reporting import progress

NAME = "workspace"
HELP = "static workspace: feasible equilibria over a grid of controlled coordinates"


def add_arguments(parser) -> None:
    add_robot_arguments(parser)
    add_grid_arguments(parser)
    add_tension_arguments(parser)
    add_output_arguments(parser, "file", help="write all points to a .csv table (with a "
                         ".meta.json sidecar) or a .npz file")  # fmt: skip
    parser.add_argument(
        "--plot", default=None, metavar="FILE.png",
        help="draw the smallest tension on sections z = const (grid through the home pose)",
    )  # fmt: skip


def _check_out(args):
    from cdpr_pin.outputs import check_output_file

    if not args.out:
        return None
    path = check_output_file(args.out, args.force)
    if path.suffix not in (".csv", ".npz"):
        raise ConfigurationError(f"--out: use a .csv or .npz file name, got {path}")
    return path


def run(args) -> int:
    from cdpr_pin.statics import static_workspace

    t0 = time.perf_counter()
    robot = robot_from_args(args)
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
    if args.json:
        print_json(summary)
    else:
        _print_human(summary)
    return 0


def _ranges(values, names, angle_mask):
    out = {}
    for k, name in enumerate(names):
        col = values[:, k] if len(values) else np.array([np.nan])
        out[name] = {"min": float(np.min(col)), "max": float(np.max(col)),
                     "unit": "rad" if angle_mask[k] else "m"}  # fmt: skip
    return out


def _summary(robot, ws) -> dict:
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


def _print_human(s: dict) -> None:
    print(f"robot {s['robot']!r}: {s['points']} grid points, {s['converged']} converged, "
          f"{s['stable']} stable, {s['feasible']} feasible")  # fmt: skip
    low, high = s["tension_limits"]
    print(f"tension limits: {low:g} N to {high:g} N")
    if not s["feasible"]:
        print("no feasible point")
        return
    print("ranges over the feasible points:")
    for name, r in s["pose_ranges"].items():
        if r["unit"] == "m":
            print(f"  {name:>6}: {r['min'] * 1e3:9.1f} .. {r['max'] * 1e3:9.1f} mm")
        else:
            print(f"  {name:>6}: {np.degrees(r['min']):9.2f} .. {np.degrees(r['max']):9.2f} deg")
    print(f"  tension: {s['tension_range'][0]:.3f} .. {s['tension_range'][1]:.3f} N")
    if "out" in s:
        print(f"wrote {s['out']}")
    if "plot" in s:
        print(f"wrote {s['plot']}")


def coordinate_unit(index: int) -> str:
    return "m" if index < 3 else "rad"


def table_columns(robot, ws) -> tuple[dict, dict]:
    """Columns (name -> values) and units of the workspace table (docs/log_format.md)."""
    from cdpr_pin.tables import column_name

    names = robot.coordinate_names
    cols, units = {}, {}

    def add(quantity, unit, values):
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


def _write(path: Path, robot, ws, meta) -> None:
    from cdpr_pin.outputs import atomic_path, write_json
    from cdpr_pin.tables import sidecar_path, write_table

    cols, units = table_columns(robot, ws)
    if path.suffix == ".csv":
        write_table(path, cols, units, meta)
        return
    with atomic_path(path) as tmp:
        np.savez(tmp, controlled=ws.controlled, zeta=ws.zeta, tensions=ws.tensions,
                 converged=ws.converged, stable=ws.stable, feasible=ws.feasible,
                 residual=ws.residual, tension_limits=np.array(ws.tension_limits),
                 coordinate_names=np.array(robot.coordinate_names))  # fmt: skip
    units = {"controlled": "m, rad", "zeta": "m, rad", "tensions": "N", "residual": "N, N m",
             "tension_limits": "N"}  # fmt: skip
    write_json(sidecar_path(path), {"format": "cdpr_pin.arrays/1", "file": path.name,
                                    "units": units, "metadata": meta})  # fmt: skip
