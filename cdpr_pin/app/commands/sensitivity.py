"""``cdpr sensitivity``: sensitivity and accuracy map over the static workspace (thesis Ch. 4).

Writes ``DIR/sensitivity_map.csv`` and ``.npz`` (SI units), the figures (PNG) and
``DIR/scene.html`` (standalone Meshcat page); ``--view`` also serves the scene on localhost and
prints its URL. Bounds are SI: ``--measurement-bound`` in m (lengths) or rad (swivel),
``--tilt-bound`` in rad.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from cdpr_pin.app.commands import add_robot_arguments, print_json, robot_from_args
from cdpr_pin.exceptions import ConfigurationError, SingularPoseError
from cdpr_pin.reporting import progress

NAME = "sensitivity"
HELP = "sensitivity indices and accuracy bounds over the static workspace (thesis Ch. 4)"
SI_UNITS = {"position_error": "m", "yaw_error": "rad", "condition": "-"}
DEFAULT_BOUNDS = {"lengths": 0.02, "swivel": float(np.radians(0.5))}  # thesis Secs. 3.1, 4.2


def add_arguments(parser) -> None:
    add_robot_arguments(parser)
    parser.add_argument(
        "--grid",
        nargs="+",
        default=None,
        help="grid counts per controlled coordinate, e.g. 25 20 20 1 or 25x20x20x1 "
        "(default: the statics default, 10,000 points for the thesis robot)",
    )
    parser.add_argument(
        "--box", nargs="+", type=float, metavar="LOW HIGH",
        help="2 n values [m, rad]: low high per controlled coordinate (default: default_box)",
    )  # fmt: skip
    parser.add_argument("--measured", choices=("lengths", "swivel"), default="lengths")
    parser.add_argument(
        "--measurement-bound", type=float, default=None,
        help="max measurement error [m or rad] (default 0.02 m lengths, 0.5 deg swivel)",
    )  # fmt: skip
    parser.add_argument(
        "--tilt-bound", type=float, default=float(np.radians(0.2)),
        help="max roll/pitch error [rad] (default 0.2 deg)",
    )  # fmt: skip
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--view", action="store_true", help="serve the Meshcat scene")
    parser.add_argument(
        "--color", default="position", help="field colouring the points (default position)"
    )
    parser.add_argument(
        "--serve-seconds", type=float, default=None,
        help="with --view: stop serving after this many seconds (default: until Ctrl-C)",
    )  # fmt: skip


def parse_grid(tokens, n: int):
    """``["25", "20", "20", "1"]`` or ``["25x20x20x1"]`` -> tuple of n positive ints."""
    if tokens is None:
        return None
    parts = [p for t in tokens for p in str(t).lower().split("x") if p]
    try:
        shape = tuple(int(p) for p in parts)
    except ValueError as exc:
        raise ConfigurationError(f"--grid: expected integers, got {tokens}") from exc
    if len(shape) != n or min(shape) < 1:
        raise ConfigurationError(f"--grid: need {n} positive counts, got {tokens}")
    return shape


def _workspace(robot, args):
    from cdpr_pin.statics import static_workspace, workspace_grid

    box = None
    if args.box is not None:
        if len(args.box) != 2 * robot.n_cables:
            raise ConfigurationError(f"--box needs {2 * robot.n_cables} values (low high each)")
        box = np.reshape(args.box, (robot.n_cables, 2))
    grid = workspace_grid(robot, box, parse_grid(args.grid, robot.n_cables))
    return grid, static_workspace(robot, grid, progress=progress)


def _centre_pose(robot, grid, smap):
    """Equilibrium at the centre of the grid box (nearest mapped point if it fails)."""
    from cdpr_pin.statics import inverse_geometrico_static

    centre = 0.5 * (grid.min(axis=0) + grid.max(axis=0))
    eq = inverse_geometrico_static(robot, centre)
    if getattr(eq, "converged", False):
        return np.asarray(eq.zeta)
    k = np.argmin(np.linalg.norm(smap.zeta[:, list(robot.controlled)] - centre, axis=1))
    return smap.zeta[k]


def _summary(robot, smap, ws, centre, seconds) -> dict:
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
        )
    except SingularPoseError:
        pos = yaw = float("nan")
    return {
        "robot": robot.name,
        "measured": smap.measured,
        "grid_points": len(ws),
        "feasible_points": len(smap),
        "singular_points": int(smap.singular.sum()),
        "measurement_bound": smap.measurement_bound,
        "tilt_bound": smap.tilt_bound,
        "ranges": fields,
        "centre": {"zeta": centre, "position_error": pos, "yaw_error": yaw},
        "seconds": seconds,
    }


def _print_human(summary) -> None:
    print(
        f"{summary['robot']}: {summary['feasible_points']} feasible of {summary['grid_points']} "
        f"grid points, measured {summary['measured']} ({summary['singular_points']} singular), "
        f"{summary['seconds']:.1f} s"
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


def _write(smap, out: Path, figures: bool, robot, centre, color) -> dict:
    from cdpr_pin.sensitivity.figures import accuracy_figure, sensitivity_figures
    from cdpr_pin.sensitivity.units import label, to_report
    from cdpr_pin.viewer import export_html

    files = {
        "csv": smap.to_csv(out / "sensitivity_map.csv"),
        "npz": smap.to_npz(out / "sensitivity_map.npz"),
    }
    if figures and np.any(~smap.singular):
        figs = sensitivity_figures(smap, out)
        files.update(figure_measured=figs["measured"], figure_tilt=figs["tilt"])
        files["figure_accuracy"] = accuracy_figure(smap, out / f"accuracy_{smap.measured}.png")
    values = to_report(smap.measured, color, smap.values(color))
    if np.isfinite(values).any():
        files["html"] = export_html(
            robot, centre, out / "scene.html", smap.points, values, label(smap.measured, color)
        )
    else:
        sys.stderr.write(f"no finite {color} value (all points singular): no scene.html\n")
    return {k: str(v) for k, v in files.items()}


def _start_viewer(robot, centre, smap, color):
    from cdpr_pin.sensitivity.units import label, to_report
    from cdpr_pin.viewer import show

    values = to_report(smap.measured, color, smap.values(color))
    return show(robot, centre, smap.points, values, label(smap.measured, color))


def _serve(viewer, seconds) -> None:
    """Keep the server up until Ctrl-C (or ``seconds``), then kill it."""
    sys.stderr.write(f"serving the Meshcat scene at {viewer.url} (Ctrl-C to stop)\n")
    deadline = None if seconds is None else time.monotonic() + seconds
    try:
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.05)
    except KeyboardInterrupt:
        pass
    finally:
        viewer.close()


def run(args) -> int:
    from cdpr_pin.sensitivity import sensitivity_map
    from cdpr_pin.sensitivity.maps import FIELDS

    if args.color not in FIELDS:
        raise ConfigurationError(f"--color must be one of {FIELDS}, got {args.color!r}")
    robot = robot_from_args(args)
    bound = args.measurement_bound
    bound = DEFAULT_BOUNDS[args.measured] if bound is None else bound
    t0 = time.perf_counter()
    grid, ws = _workspace(robot, args)
    smap = sensitivity_map(
        robot,
        ws,
        args.measured,
        measurement_bound=bound,
        tilt_bound=args.tilt_bound,
        progress=lambda s, t: progress(s, t, "sensitivity map"),
    )
    centre = _centre_pose(robot, grid, smap)
    summary = _summary(robot, smap, ws, centre, time.perf_counter() - t0)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    summary["files"] = _write(smap, out, not args.no_figures, robot, centre, args.color)
    viewer = None
    if args.view:
        if "html" not in summary["files"]:
            raise ConfigurationError(f"--view: no finite {args.color} value to show")
        viewer = _start_viewer(robot, centre, smap, args.color)
    if viewer is not None:
        summary["url"] = viewer.url
    if args.json:
        print_json(summary)
    else:
        _print_human(summary)
        if viewer is not None:
            print(f"Meshcat scene: {viewer.url}", flush=True)
    if viewer is not None:
        _serve(viewer, args.serve_seconds)
    return 0
