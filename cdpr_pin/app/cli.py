"""Command-line interface ``cdpr``: one subcommand per module in :mod:`cdpr_pin.app.commands`.

Every subcommand selects a robot the same way (``--robot NAME``, ``--robot-json FILE`` or
``--urdf PATH --pulleys PATH``), prints JSON with ``--json``, stays silent on stderr with
``--quiet`` and exits with the status of :mod:`cdpr_pin.app.exit_codes`. SIGTERM is turned
into a clean stop: outputs are left as they were before the run (:mod:`cdpr_pin.outputs`).
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any

from cdpr_pin.app import exit_codes
from cdpr_pin.exceptions import CdprError, DataInconsistentError
from cdpr_pin.reporting import set_quiet


class Terminated(BaseException):
    """Raised in the main thread on SIGTERM (unwinds like Ctrl-C, cleaning up outputs)."""


def _modules() -> list[Any]:
    """Every module of :mod:`cdpr_pin.app.commands`; each defines NAME, HELP,
    add_arguments(parser) and run(args) -> int."""
    from cdpr_pin.app import commands

    names = sorted(m.name for m in pkgutil.iter_modules(commands.__path__))
    return [importlib.import_module(f"cdpr_pin.app.commands.{name}") for name in names]


def _version() -> str:
    import pinocchio

    import cdpr_pin

    return f"cdpr {cdpr_pin.__version__} (cdpr_pin, Pinocchio {pinocchio.__version__})"


def build_parser() -> argparse.ArgumentParser:
    raw = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(
        prog="cdpr",
        description="cdpr_pin: under-actuated cable-driven parallel robots",
        epilog=exit_codes.epilog(),
        formatter_class=raw,
    )
    parser.add_argument("--version", action="version", version=_version(),
                        help="print the version and exit")  # fmt: skip
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in _modules():
        p = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP,
                           epilog=exit_codes.epilog(), formatter_class=raw)  # fmt: skip
        module.add_arguments(p)
        p.set_defaults(handler=module.run)
    return parser


def _on_sigterm(signum: int, frame: Any) -> None:
    raise Terminated()


def _install_sigterm() -> Any:
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _on_sigterm)


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    set_quiet(getattr(args, "quiet", False))
    previous = _install_sigterm()
    try:
        return int(args.handler(args) or 0)
    except DataInconsistentError as exc:
        print(f"cdpr {args.command}: data inconsistent with the model: {exc}", file=sys.stderr)
        return exit_codes.INCONSISTENT
    except CdprError as exc:
        print(f"cdpr {args.command}: error: {exc}", file=sys.stderr)
        return exit_codes.USAGE
    except KeyboardInterrupt:
        print(f"cdpr {args.command}: interrupted", file=sys.stderr)
        return exit_codes.INTERRUPTED
    except Terminated:
        print(f"cdpr {args.command}: terminated", file=sys.stderr)
        return exit_codes.TERMINATED
    except BrokenPipeError:  # e.g. `cdpr ik | head`
        return exit_codes.OK
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        set_quiet(False)


if __name__ == "__main__":
    sys.exit(main())
