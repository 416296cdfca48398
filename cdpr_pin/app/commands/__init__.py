"""Subcommands of the ``cdpr`` CLI and the options they share."""

from __future__ import annotations

import json
import sys

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.reporting import to_jsonable


def add_robot_arguments(parser) -> None:
    """``--robot NAME`` or ``--urdf PATH --pulleys PATH``, ``--orientation``, ``--json``."""
    group = parser.add_argument_group("robot selection")
    group.add_argument("--robot", default=None, help="embedded robot name (default: thesis)")
    group.add_argument("--urdf", default=None, help="platform URDF (with --pulleys)")
    group.add_argument("--pulleys", default=None, help="pulley YAML file")
    group.add_argument(
        "--orientation",
        default=None,
        help="orientation parametrization (rpy, tilt_torsion, tait_bryan, ...)",
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")


def robot_from_args(args):
    """The robot selected by :func:`add_robot_arguments`."""
    from cdpr_pin.model.loader import embedded_robot, load_robot

    if args.pulleys or args.urdf:
        if args.robot:
            raise ConfigurationError("give either --robot or --urdf/--pulleys, not both")
        if not args.pulleys:
            raise ConfigurationError("--urdf needs --pulleys")
        return load_robot(args.urdf, args.pulleys, orientation=args.orientation)
    return embedded_robot(args.robot or "thesis", orientation=args.orientation)


def print_json(payload) -> None:
    json.dump(to_jsonable(payload), sys.stdout, indent=2)
    sys.stdout.write("\n")
