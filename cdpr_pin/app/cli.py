"""Command-line interface ``cdpr``: one subcommand per module in :mod:`cdpr_pin.app.commands`.

Every subcommand selects a robot the same way: ``--robot NAME`` (embedded, default
``thesis``) or ``--urdf PATH --pulleys PATH``; ``--json`` prints machine-readable output.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from cdpr_pin.exceptions import CdprError


def _modules():
    """Every module of :mod:`cdpr_pin.app.commands`; each defines NAME, HELP,
    add_arguments(parser) and run(args) -> int."""
    from cdpr_pin.app import commands

    names = sorted(m.name for m in pkgutil.iter_modules(commands.__path__))
    return [importlib.import_module(f"cdpr_pin.app.commands.{name}") for name in names]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cdpr", description="cdpr_pin: under-actuated cable-driven parallel robots"
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for module in _modules():
        p = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(handler=module.run)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except CdprError as exc:
        print(f"cdpr {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `cdpr ik | head`
        return 0


if __name__ == "__main__":
    sys.exit(main())
