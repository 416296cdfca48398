"""Subcommands of the ``cdpr`` CLI and the options they share.

Every option that means the same thing has the same name in every command:

- robot selection (:func:`add_robot_arguments`, :func:`robot_from_args`): ``--robot NAME``,
  ``--robot-json FILE`` (Bologna cdpr_matlab JSON) or ``--urdf PATH --pulleys PATH``;
  ``--orientation``; plus ``--json`` and ``--quiet``;
- outputs (:func:`add_output_arguments`): ``--out`` and ``--force``, validated before any
  computation (:mod:`cdpr_pin.outputs`);
- workspace grids (:func:`add_grid_arguments`): ``--box``, ``--grid`` (``--shape`` is a
  hidden alias), ``--max-points``, and tensions (:func:`add_tension_arguments`):
  ``--tau-min``, ``--tau-max``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.reporting import to_jsonable

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


#: Cost model of a workspace + sensitivity grid point (thesis robot, measured with
#: ``benchmarks/bench_statics.py`` on a shared 2-core machine; used for the size check).
SECONDS_PER_POINT = 2.5e-4  # [s] static workspace (~2e-4) + sensitivity map (~3e-5)
BYTES_PER_POINT = 1000  # [B] result arrays, CSV text and solver temporaries
DEFAULT_MAX_POINTS = 1_000_000


def _int_at_least(minimum: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum:
            shown = repr(text) if value is None else value
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {shown}")
        return value

    return parse


#: argparse types: an integer >= 0 (e.g. ``--seed``), >= 1 (e.g. ``--max-iterations``).
nonnegative_int = _int_at_least(0)
positive_int = _int_at_least(1)


def finite_float(text: str) -> float:
    """argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not np.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def add_robot_arguments(parser: argparse.ArgumentParser) -> None:
    """Robot selection, ``--orientation``, ``--json`` and ``--quiet``."""
    from cdpr_pin.model.loader import embedded_names

    group = parser.add_argument_group("robot selection (one of --robot, --robot-json, --urdf)")
    group.add_argument(
        "--robot",
        default=None,
        help=f"embedded robot: {', '.join(embedded_names())} (default thesis)",
    )
    group.add_argument(
        "--robot-json",
        default=None,
        metavar="FILE",
        help="robot in the Bologna cdpr_matlab JSON format (docs/bologna_json.md)",
    )
    group.add_argument("--urdf", default=None, help="platform URDF (with --pulleys)")
    group.add_argument("--pulleys", default=None, help="pulley YAML file (docs/yaml_schema.md)")
    group.add_argument(
        "--orientation",
        default=None,
        help="orientation parametrization (rpy, tilt_torsion, tait_bryan, euler_zyz)",
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")
    parser.add_argument(
        "--quiet", action="store_true", help="no progress or step messages on stderr"
    )


def robot_from_args(args: argparse.Namespace) -> Robot:
    """The robot selected by :func:`add_robot_arguments`."""
    from cdpr_pin.importers.grab_json import load_grab_json
    from cdpr_pin.model.loader import embedded_robot, load_robot

    chosen = [
        name
        for name, value in (
            ("--robot", args.robot),
            ("--robot-json", args.robot_json),
            ("--urdf/--pulleys", args.urdf or args.pulleys),
        )
        if value
    ]
    if len(chosen) > 1:
        raise ConfigurationError(f"give one robot selection, not {' and '.join(chosen)}")
    if args.robot_json:
        return load_grab_json(args.robot_json, orientation=args.orientation)
    if args.pulleys or args.urdf:
        if not args.pulleys:
            raise ConfigurationError("--urdf needs --pulleys (the pulley YAML)")
        return load_robot(args.urdf, args.pulleys, orientation=args.orientation)
    return embedded_robot(args.robot or "thesis", orientation=args.orientation)


def add_output_arguments(
    parser: argparse.ArgumentParser,
    kind: str,
    required: bool = False,
    default: str | None = None,
    help: str = "",
) -> None:
    """``--out`` (a ``kind`` = "folder" or "file") and ``--force``."""
    parser.add_argument("--out", required=required, default=default, help=help)
    replaced = "another run's files in the folder" if kind == "folder" else "an existing file"
    parser.add_argument(
        "--force", action="store_true", help=f"replace {replaced} (default: refuse)"
    )


def add_tension_arguments(parser: argparse.ArgumentParser) -> None:
    """``--tau-min``, ``--tau-max`` [N]."""
    parser.add_argument(
        "--tau-min",
        type=finite_float,
        default=None,
        metavar="N",
        help="minimum cable tension [N] of a feasible equilibrium (default: the robot's)",
    )
    parser.add_argument(
        "--tau-max",
        type=float,
        default=None,
        metavar="N",
        help="maximum cable tension [N] (default: the robot's, inf if none)",
    )


def tension_limits_from_args(robot: Robot, args: argparse.Namespace) -> tuple[float, float]:
    """(tau_min, tau_max) [N] from ``--tau-min/--tau-max`` and the robot's defaults."""
    from cdpr_pin.statics import resolve_tension_limits

    low, high = resolve_tension_limits(robot)
    low = low if args.tau_min is None else args.tau_min
    high = high if args.tau_max is None else args.tau_max
    if not (0 <= low < high):
        raise ConfigurationError(f"--tau-min/--tau-max: need 0 <= min < max, got {low}, {high}")
    return float(low), float(high)


def add_grid_arguments(parser: argparse.ArgumentParser) -> None:
    """``--box``, ``--grid`` (hidden alias ``--shape``) and ``--max-points``."""
    parser.add_argument(
        "--box",
        nargs="+",
        type=finite_float,
        metavar="LOW HIGH",
        help="2 n values [m, rad]: low high per controlled coordinate (default: default_box); "
        "n >= 6 cables: 12 values, low high per pose coordinate (default: default_pose_box)",
    )
    grid_help = (
        "grid counts per controlled coordinate, e.g. 25 20 20 1 or 25x20x20x1 "
        "(default: the statics default, 10,000 points for the thesis robot); n >= 6 cables: "
        "6 counts per pose coordinate (default 9 per open interval)"
    )
    parser.add_argument("--grid", nargs="+", default=None, metavar="COUNT", help=grid_help)
    parser.add_argument("--shape", nargs="+", dest="grid", help=argparse.SUPPRESS)
    parser.add_argument(
        "--max-points",
        type=positive_int,
        default=DEFAULT_MAX_POINTS,
        help=f"refuse larger grids (default {DEFAULT_MAX_POINTS:,}; the estimate of time "
        "and memory is printed)",
    )


def parse_grid(tokens: Sequence[str] | None, n: int) -> tuple[int, ...] | None:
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


def grid_from_args(
    robot: Robot, args: argparse.Namespace
) -> tuple[NDArray[np.float64], tuple[int, ...], NDArray[np.float64]]:
    """(box (k, 2), shape, grid (M, k)) from ``--box``/``--grid``, size-checked first.

    Under-actuated robots: a grid of the k = n controlled coordinates (the static workspace).
    n >= 6 cables: a grid of whole poses, k = 6 (the wrench-feasible workspace; default box
    :func:`~cdpr_pin.statics.wrench_workspace.default_pose_box`, 9 counts per open interval).
    """
    k = min(robot.n_cables, 6)
    box = None
    if args.box is not None:
        if len(args.box) != 2 * k:
            raise ConfigurationError(f"--box needs {2 * k} values (low high each), got "
                                     f"{len(args.box)}")  # fmt: skip
        box = np.reshape(args.box, (k, 2))
        if np.any(box[:, 0] > box[:, 1]):
            raise ConfigurationError(f"--box: need low <= high per coordinate, got {box.tolist()}")
    shape = parse_grid(args.grid, k)
    if not robot.under_actuated:
        from cdpr_pin.statics import wrench_workspace as W

        box = W.default_pose_box(robot) if box is None else box
        if shape is None:  # odd counts about the home pose: the grid holds it
            shape = tuple(1 if lo == hi else W.DEFAULT_COUNT for lo, hi in box)
        check_grid_size(shape, args.max_points)
        return box, shape, W.pose_grid(box, shape)
    from cdpr_pin.statics import default_box, workspace_grid

    box = default_box(robot) if box is None else box
    if shape is None:  # the default counts, nudged so that the grid holds the home pose
        from cdpr_pin.statics.figures import shape_through

        shape = shape_through(robot, box)
    check_grid_size(shape, args.max_points)
    grid = workspace_grid(robot, box, shape)
    return box, shape, grid


def check_grid_size(shape: Sequence[int], max_points: int = DEFAULT_MAX_POINTS) -> None:
    """Refuse a grid of more than ``max_points`` points, with an estimate of its cost."""
    points = int(np.prod(np.asarray(shape, dtype=float)))
    if points <= max_points:
        return
    seconds, gib = points * SECONDS_PER_POINT, points * BYTES_PER_POINT / 2**30
    raise ConfigurationError(
        f"--grid {' '.join(map(str, shape))}: {points:,} points, about {seconds / 3600:.1f} h "
        f"of CPU and {gib:.1f} GiB of memory; the limit is {max_points:,} points "
        "(raise it with --max-points, or use a coarser grid)"
    )


def run_metadata(args: argparse.Namespace, robot: Robot | None = None, **extra: Any) -> dict:
    """What a run records beside its outputs: command, arguments, version, robot."""
    import cdpr_pin

    meta = {
        "command": f"cdpr {args.command}",
        "argv": list(getattr(args, "argv", []) or []),
        "cdpr_pin_version": cdpr_pin.__version__,
    }
    if robot is not None:
        meta.update(robot=robot.name, orientation=robot.orientation.name,
                    cables=list(robot.pulleys.names))  # fmt: skip
    meta.update(extra)
    return meta


def print_json(payload: Any) -> None:
    json.dump(to_jsonable(payload), sys.stdout, indent=2)
    sys.stdout.write("\n")
