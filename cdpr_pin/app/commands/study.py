"""``cdpr study SPEC --out DIR``: run a study (a grid of calibrations or map chunks).

Serial in-process by default; ``--workers N`` starts a local Dask cluster of N processes,
``--scheduler ADDRESS`` uses an existing Dask cluster. Writes ``DIR/results.parquet`` (or
``.csv``), ``DIR/summary.md`` and, for calibration studies, ``DIR/figures/*.png``. Finished
tasks are checkpointed in ``DIR/tasks/``: rerunning an interrupted study completes it.
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cdpr_pin.app.commands import print_json
from cdpr_pin.exceptions import ConfigurationError

if TYPE_CHECKING:
    from cdpr_pin.studies.runner import StudyResult


NAME = "study"
HELP = "run a study spec (calibration grid or chunked map), serially or on a Dask cluster"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("spec", help="study spec YAML, or a shipped spec (calibration_study)")
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="output directory (checkpoints, table)")  # fmt: skip
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="start a local Dask cluster of N processes",
    )
    where.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="address of an existing Dask scheduler (tcp://...)",
    )
    parser.add_argument("--format", choices=("parquet", "csv"), default="parquet",
                        help="result table format (default parquet)")  # fmt: skip
    parser.add_argument("--retry-failed", action="store_true", help="rerun failed tasks")
    parser.add_argument("--no-figures", action="store_true", help="skip the summary figures")
    parser.add_argument("--dry-run", action="store_true",
                        help="list the task counts (total, checkpointed) and exit")  # fmt: skip
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument(
        "--quiet", action="store_true", help="no progress or step messages on stderr"
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")


def _executor(args: argparse.Namespace) -> Any:
    from cdpr_pin.studies import DaskExecutor, SerialExecutor

    if args.workers is None and args.scheduler is None:
        return SerialExecutor()
    return DaskExecutor(workers=args.workers, scheduler=args.scheduler)


@contextmanager
def _sigterm_interrupts() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt, so a terminated study closes its cluster cleanly."""

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def write_summary(result: StudyResult, figures: bool = True) -> dict:
    """``summary.md`` (and figures) of a finished study; returns what it wrote."""
    from cdpr_pin.studies import summary

    out = Path(result.out)
    files: dict[str, Any] = {}
    extra: Any = {}
    table = result.table
    if result.kind == "calibration":
        ok = table[table["status"] == "ok"] if len(table) else table
        text = summary.calibration_summary(table) if len(table) else "no task finished\n"
        if figures and len(ok):
            paths = summary.calibration_figures(table, out / "figures")
            files["figures"] = [str(p) for p in paths]
    else:
        extra = summary.map_summary(table)
        text = summary.map_markdown(extra)
    path = out / "summary.md"
    path.write_text(f"# Study {result.name} ({result.kind})\n\n{text}")
    files["summary"] = str(path)
    return {"files": files, "map": extra} if extra else {"files": files}


def _failures(table: Any, limit: int = 5) -> list[dict]:
    bad = table[table["status"] != "ok"] if len(table) else table
    return [{"task_id": r.task_id, "error": r.error} for r in bad.head(limit).itertuples()]


def _dry_run(args: argparse.Namespace) -> int:
    from cdpr_pin.studies import load_spec, pending_tasks

    spec = load_spec(args.spec)
    todo, reused = pending_tasks(spec, args.out, args.retry_failed)
    payload = {"name": spec.name, "kind": spec.kind, "tasks": len(todo) + len(reused),
               "checkpointed": len(reused), "to_run": len(todo)}  # fmt: skip
    if args.json:
        print_json(payload)
    else:
        print(f"study {spec.name} ({spec.kind}): {payload['tasks']} tasks, "
              f"{len(reused)} checkpointed in {args.out}, {len(todo)} to run")  # fmt: skip
    return 0


def run(args: argparse.Namespace) -> int:
    from cdpr_pin.studies import load_spec, run_study

    if args.workers is not None and args.workers < 1:
        raise ConfigurationError(f"--workers must be >= 1, got {args.workers}")
    if args.dry_run:
        return _dry_run(args)
    spec = load_spec(args.spec)
    try:
        with _sigterm_interrupts():
            result = run_study(
                spec,
                args.out,
                executor=_executor(args),
                table_format=args.format,
                retry_failed=args.retry_failed,
                progress=not (args.no_progress or args.quiet),
            )
    except KeyboardInterrupt:
        done = len(list((Path(args.out) / "tasks").glob("*.json")))
        print(f"cdpr study: interrupted; {done} tasks checkpointed in {args.out}/tasks; "
              "rerun the same command to finish", file=sys.stderr)  # fmt: skip
        return 130
    payload = {**result.to_dict(), **write_summary(result, not args.no_figures)}
    payload["failures"] = _failures(result.table)
    if args.json:
        print_json(payload)
    else:
        _print_human(payload)
    return 0 if result.ok else 1


def _print_human(p: dict) -> None:
    print(f"study {p['name']} ({p['kind']}): {p['tasks']} tasks, {p['run']} run now, "
          f"{p['reused']} from checkpoints, {p['failed']} failed; {p['elapsed_s']:.1f} s on "
          f"{p['executor']}")  # fmt: skip
    for f in p["failures"]:
        print(f"  failed {f['task_id']}: {f['error']}")
    from cdpr_pin.studies.summary import format_cell

    for group in p.get("map", []):
        print("  " + ", ".join(f"{k} {format_cell(v)}" for k, v in group.items()))
    print(f"  table: {p['table']}")
    print(f"  summary: {p['files']['summary']}")
    if p["files"].get("figures"):
        print(f"  figures: {len(p['files']['figures'])} in {Path(p['files']['figures'][0]).parent}")
