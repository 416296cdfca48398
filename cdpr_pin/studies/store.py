"""Checkpoints and result tables of a study in its output folder.

Layout of ``DIR``::

    spec.yaml            the spec that was run (for the record)
    tasks/<id>.json      one row per finished task (written atomically: a task is finished
                         exactly when its file exists)
    points/<id>.parquet  the points of a map chunk (written before its row)
    results.parquet      the merged table, one row per task of the spec, in grid order
                         (or results.csv)

An interrupted study keeps every finished task; rerunning it computes only the tasks
without a file in ``tasks/`` (and, with ``retry_failed``, those that failed).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cdpr_pin.exceptions import ConfigurationError

if TYPE_CHECKING:
    import pandas as pd

    from cdpr_pin.studies.spec import Task


TABLE_FORMATS = ("parquet", "csv")


def _atomic_write(path: Path, write: Any) -> None:
    """Write through a temporary file in the same folder, then rename (atomic on POSIX)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:  # e.g. the KeyboardInterrupt of SIGTERM: leave no partial file
        tmp.unlink(missing_ok=True)
        raise


class TaskStore:
    """The checkpoint folder of one study output directory."""

    def __init__(self, out: str | Path) -> None:
        self.out = Path(out)
        self.tasks_dir = self.out / "tasks"
        self.points_dir = self.out / "points"

    def prepare(self, spec_text: str | None = None) -> None:
        self.tasks_dir.mkdir(parents=True, exist_ok=True)
        if spec_text is not None:
            (self.out / "spec.yaml").write_text(spec_text)

    def finished(self) -> dict[str, dict]:
        """Rows of the finished tasks by task id (unreadable files are ignored)."""
        rows = {}
        for path in sorted(self.tasks_dir.glob("*.json")) if self.tasks_dir.is_dir() else ():
            try:
                row = json.loads(path.read_text())
            except (OSError, ValueError):
                continue
            rows[row.get("task_id", path.stem)] = row
        return rows

    def save(self, row: dict, points: dict | None = None) -> None:
        """Checkpoint one finished task (its points first, then its row)."""
        if points is not None:
            import pyarrow as pa
            import pyarrow.parquet as pq

            self.points_dir.mkdir(parents=True, exist_ok=True)
            table = pa.table({k: np.asarray(v) for k, v in points.items()})
            path = self.points_dir / f"{row['task_id']}.parquet"
            _atomic_write(path, lambda p: pq.write_table(table, p))
        text = json.dumps(row)  # keeps the column order
        _atomic_write(self.tasks_dir / f"{row['task_id']}.json", lambda p: p.write_text(text))

    def table(self, tasks: Iterable[Task]) -> pd.DataFrame:
        """DataFrame of the rows of ``tasks`` (grid order); tasks not finished are skipped."""
        import pandas as pd

        done = self.finished()
        rows = [done[t.id] for t in sorted(tasks, key=lambda t: t.index) if t.id in done]
        columns = _column_order(rows)
        return pd.DataFrame(rows, columns=columns)

    def write_table(self, table: pd.DataFrame, fmt: str = "parquet") -> Path:
        if fmt not in TABLE_FORMATS:
            raise ConfigurationError(f"table format must be one of {TABLE_FORMATS}, not {fmt!r}")
        path = self.out / f"results.{fmt}"
        if fmt == "parquet":
            _atomic_write(path, lambda p: table.to_parquet(p, index=False))
        else:
            _atomic_write(path, lambda p: table.to_csv(p, index=False))
        return path


def _column_order(rows: Any) -> list[str]:
    """Columns in order of first appearance (inputs first, as the task rows list them)."""
    seen: dict[Any, Any] = {}
    for row in rows:
        for key in row:
            seen.setdefault(key, None)
    return list(seen)


def read_table(path: str | Path) -> pd.DataFrame:
    """The result table of a study: a ``results.parquet``/``.csv`` file or its folder."""
    import pandas as pd

    path = Path(path)
    if path.is_dir():
        for fmt in TABLE_FORMATS:
            if (path / f"results.{fmt}").is_file():
                path = path / f"results.{fmt}"
                break
        else:
            raise ConfigurationError(f"{path}: no results.parquet or results.csv")
    if path.suffix == ".csv":
        return pd.read_csv(path)
    return pd.read_parquet(path)


def read_points(out: str | Path, task_ids: Iterable[str] | None = None) -> pd.DataFrame:
    """The points of a map study (all its chunks, or those of ``task_ids``), ordered by grid
    index, with a ``task_id`` column (the chunk they come from)."""
    import pandas as pd

    folder = Path(out) / "points"
    files = sorted(folder.glob("*.parquet")) if folder.is_dir() else []
    if task_ids is not None:
        wanted = set(task_ids)
        files = [f for f in files if f.stem in wanted]
    if not files:
        raise ConfigurationError(f"{folder}: no map points")
    frame = pd.concat([pd.read_parquet(f).assign(task_id=f.stem) for f in files], ignore_index=True)
    return frame.sort_values(["grid_index", "task_id"], kind="stable", ignore_index=True)
