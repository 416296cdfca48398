"""Studies: declarative grids of calibration runs or map chunks, run serially or on Dask.

A study spec (YAML, docs/studies.md) is expanded into independent tasks with stable ids
(:func:`load_spec`, :class:`StudySpec`, :class:`Task`); :func:`run_study` runs the tasks
not yet checkpointed in the output folder on an executor (:class:`SerialExecutor` by
default, :class:`DaskExecutor` for a local or an existing Dask cluster) and merges one row
per task into a table (Parquet or CSV, :func:`read_table`); :mod:`.summary` turns a
calibration table into the summary table and figures of docs/calibration_results.md.
"""

from cdpr_pin.studies.executors import DaskExecutor, SerialExecutor
from cdpr_pin.studies.runner import StudyResult, pending_tasks, run_study
from cdpr_pin.studies.spec import KINDS, StudySpec, Task, expand, load_spec, spec_from_dict
from cdpr_pin.studies.store import read_points, read_table
from cdpr_pin.studies.tasks import RUN_COLUMNS, run_task

__all__ = [
    "KINDS",
    "RUN_COLUMNS",
    "DaskExecutor",
    "SerialExecutor",
    "StudyResult",
    "StudySpec",
    "Task",
    "expand",
    "load_spec",
    "pending_tasks",
    "read_points",
    "read_table",
    "run_study",
    "run_task",
    "spec_from_dict",
]
