"""Run a study: expand the spec, skip the checkpointed tasks, run the rest, merge the table."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from cdpr_pin.studies.executors import SerialExecutor
from cdpr_pin.studies.spec import StudySpec, load_spec
from cdpr_pin.studies.store import TaskStore

if TYPE_CHECKING:
    import pandas as pd

    from cdpr_pin.studies.executors import DaskExecutor
    from cdpr_pin.studies.spec import Task


@dataclass(frozen=True)
class StudyResult:
    """Outcome of :func:`run_study`: the merged table and the task counts.

    ``n_run`` tasks ran now, ``n_reused`` came from checkpoints of an earlier run;
    ``n_failed`` rows of the table have ``status == "error"``.
    """

    name: str
    kind: str
    out: Path
    table_path: Path
    table: pd.DataFrame
    n_tasks: int
    n_run: int
    n_reused: int
    n_failed: int
    elapsed_s: float
    executor: str

    @property
    def ok(self) -> bool:
        return self.n_failed == 0

    @property
    def status(self) -> str:
        return "ok" if self.ok else f"{self.n_failed} of {self.n_tasks} tasks failed"

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "kind": self.kind,
            "out": str(self.out),
            "table": str(self.table_path),
            "tasks": self.n_tasks,
            "run": self.n_run,
            "reused": self.n_reused,
            "failed": self.n_failed,
            "ok": self.ok,
            "status": self.status,
            "elapsed_s": self.elapsed_s,
            "executor": self.executor,
        }


def pending_tasks(
    spec: StudySpec, out: str | Path, retry_failed: bool = False
) -> tuple[list[Task], list[str]]:
    """(tasks to run, ids of the tasks reused from checkpoints) of ``spec`` in ``out``."""
    tasks = spec.tasks()
    done = TaskStore(out).finished()
    if retry_failed:
        done = {k: r for k, r in done.items() if r.get("status") == "ok"}
    todo = [t for t in tasks if t.id not in done]
    return todo, [t.id for t in tasks if t.id in done]


def run_study(
    spec: StudySpec | str | Path,
    out: str | Path,
    executor: SerialExecutor | DaskExecutor | None = None,
    table_format: str = "parquet",
    retry_failed: bool = False,
    progress: bool = True,
) -> StudyResult:
    """Run every task of ``spec`` (a :class:`StudySpec`, a file or a shipped name) not yet
    checkpointed in ``out``; write ``out/results.<table_format>``.

    ``executor``: a :class:`~cdpr_pin.studies.executors.SerialExecutor` (default) or
    :class:`~cdpr_pin.studies.executors.DaskExecutor`. A failing task is recorded
    (``status``, ``error``) and the others go on; ``retry_failed`` reruns the failed ones.
    ``progress`` shows counts and an ETA on stderr. An interrupted study (Ctrl-C, SIGTERM,
    a lost machine) keeps its finished tasks: rerun the same call to complete it.
    """
    if not isinstance(spec, StudySpec):
        spec = load_spec(spec)
    executor = executor or SerialExecutor()
    store = TaskStore(out)
    store.prepare(yaml.safe_dump(spec.to_dict(), sort_keys=False))
    tasks = spec.tasks()
    todo, reused = pending_tasks(spec, out, retry_failed)
    start = time.perf_counter()
    bar = _progress_bar(spec.name, len(tasks), len(reused), progress)
    failed = 0
    try:
        if todo:
            with executor:
                bar.set_description(f"{spec.name} [{executor.description}]", refresh=False)
                for _task, result in executor.run(todo):
                    store.save(result["row"], result["points"])
                    failed += result["row"]["status"] != "ok"
                    bar.update(1)
                    if failed:
                        bar.set_postfix(failed=failed, refresh=False)
    finally:
        bar.close()
    table = store.table(tasks)
    path = store.write_table(table, table_format)
    n_failed = int((table["status"] != "ok").sum()) if len(table) else 0
    return StudyResult(
        name=spec.name,
        kind=spec.kind,
        out=Path(out),
        table_path=path,
        table=table,
        n_tasks=len(tasks),
        n_run=len(todo),
        n_reused=len(reused),
        n_failed=n_failed,
        elapsed_s=time.perf_counter() - start,
        executor=executor.description if todo else "none (all tasks checkpointed)",
    )


def _progress_bar(name: str, total: int, done: int, enabled: bool) -> Any:
    """tqdm bar on stderr: counts, rate and ETA (refreshed every 30 s when not a terminal)."""
    from tqdm import tqdm

    interactive = sys.stderr.isatty()
    return tqdm(
        total=total,
        initial=done,
        desc=name,
        unit="task",
        file=sys.stderr,
        disable=not enabled,
        mininterval=0.5 if interactive else 30.0,
        dynamic_ncols=interactive,
    )
