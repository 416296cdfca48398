"""``cdpr workspace``: static workspace of a robot over a grid of controlled coordinates."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cdpr_pin.app.commands import add_robot_arguments, print_json, robot_from_args
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.reporting import progress

NAME = "workspace"
HELP = "static workspace: feasible equilibria over a grid of controlled coordinates"


def add_arguments(parser) -> None:
    add_robot_arguments(parser)
    parser.add_argument(
        "--box",
        nargs="+",
        type=float,
        metavar="LOW HIGH",
        help="2 n values [m, rad]: low high per controlled coordinate (default: default_box)",
    )
    parser.add_argument("--shape", nargs="+", type=int, help="n grid counts (default 25 20 20 1)")
    parser.add_argument("--tau-min", type=float, default=None, help="minimum tension [N]")
    parser.add_argument("--tau-max", type=float, default=None, help="maximum tension [N]")
    parser.add_argument("--out", default=None, help="write all points to a .csv or .npz file")


def _limits(robot, args):
    from cdpr_pin.statics import resolve_tension_limits

    low, high = resolve_tension_limits(robot)
    return (
        low if args.tau_min is None else args.tau_min,
        high if args.tau_max is None else args.tau_max,
    )


def run(args) -> int:
    from cdpr_pin.statics import static_workspace, workspace_grid

    robot = robot_from_args(args)
    box = None
    if args.box is not None:
        if len(args.box) != 2 * robot.n_cables:
            raise ConfigurationError(f"--box needs {2 * robot.n_cables} values (low high each)")
        box = np.reshape(args.box, (robot.n_cables, 2))
    grid = workspace_grid(robot, box, args.shape)
    ws = static_workspace(robot, grid, _limits(robot, args), progress=progress)
    summary = _summary(robot, ws)
    if args.out:
        _write(Path(args.out), robot, ws)
        summary["out"] = args.out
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


def _columns(robot, ws):
    n = robot.n_cables
    names = [f"{c}_controlled" for c in (robot.coordinate_names[i] for i in robot.controlled)]
    names += list(robot.coordinate_names) + [f"tau_{i + 1}" for i in range(n)]
    names += ["converged", "stable", "feasible", "residual"]
    data = np.column_stack([ws.controlled, ws.zeta, ws.tensions, ws.converged, ws.stable,
                            ws.feasible, ws.residual])  # fmt: skip
    return names, data


def _write(path: Path, robot, ws) -> None:
    if path.suffix == ".npz":
        np.savez(path, controlled=ws.controlled, zeta=ws.zeta, tensions=ws.tensions,
                 converged=ws.converged, stable=ws.stable, feasible=ws.feasible,
                 residual=ws.residual, tension_limits=np.array(ws.tension_limits),
                 coordinate_names=np.array(robot.coordinate_names))  # fmt: skip
    elif path.suffix == ".csv":
        names, data = _columns(robot, ws)
        header = "SI units: m, rad, N; one row per grid point\n" + ",".join(names)
        np.savetxt(path, data, delimiter=",", header=header, fmt="%.10g", comments="# ")
    else:
        raise ConfigurationError(f"--out: use a .csv or .npz file name, got {path}")
