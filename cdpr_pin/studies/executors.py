"""Executors: where the tasks run. Serial in-process, or Dask's distributed engine.

Every executor is a context manager whose ``run(tasks)`` yields ``(task, result)`` pairs as
tasks finish (any order); ``result`` is the dict of :func:`cdpr_pin.studies.tasks.run_task`.
The results do not depend on the executor: a task is a pure function of its parameters.

- :class:`SerialExecutor`: one task after the other in this process.
- :class:`DaskExecutor`: a ``dask.distributed`` cluster, either a ``LocalCluster`` of
  ``workers`` processes with one thread each (BLAS pinned to one thread) started and closed
  here, or an existing cluster at ``scheduler`` (``tcp://host:8786``, a dask-jobqueue or
  Kubernetes deployment). At most ``window`` tasks are submitted at a time, so results do
  not pile up in worker memory; the parent writes every checkpoint, so the workers need no
  shared file system (but they need cdpr_pin, and the robot and config files a spec names).
"""

from __future__ import annotations

import hashlib
import logging
from collections import Counter
from collections.abc import Iterable, Iterator, Sequence
from typing import TYPE_CHECKING, Any, Literal

from cdpr_pin.exceptions import CdprError, ConfigurationError
from cdpr_pin.studies.inputs import experiment_key
from cdpr_pin.studies.tasks import (
    failure_columns,
    input_columns,
    prepare_experiment,
    run_task,
    worker_name,
)

if TYPE_CHECKING:
    from cdpr_pin.studies.spec import Task


#: Environment of local workers: one BLAS/OpenMP thread per process.
SINGLE_THREAD_ENV = {
    name: "1"
    for name in (
        "OMP_NUM_THREADS",
        "OPENBLAS_NUM_THREADS",
        "MKL_NUM_THREADS",
        "VECLIB_MAXIMUM_THREADS",
        "NUMEXPR_NUM_THREADS",
    )
}


class SerialExecutor:
    """Run the tasks one after the other in this process."""

    workers = 1
    description = "serial (in-process)"

    def __enter__(self) -> Any:
        return self

    def __exit__(self, *exc: object) -> Literal[False]:
        return False

    def run(self, tasks: Iterable[Task]) -> Iterator[tuple[Task, dict[str, Any]]]:
        for task in tasks:
            yield task, run_task(task.kind, task.params, task.id)


class DaskExecutor:
    """Run the tasks on a Dask distributed cluster (local, or an existing one).

    ``workers``: start a LocalCluster of that many processes; or ``scheduler``: address of
    an existing one (``timeout`` [s] to connect). ``window``: tasks in flight (default twice
    the cluster's threads).
    """

    def __init__(
        self,
        workers: int | None = None,
        scheduler: str | None = None,
        window: int | None = None,
        timeout: float = 20.0,
    ) -> None:
        if (workers is None) == (scheduler is None):
            raise ConfigurationError("give either a number of workers or a scheduler address")
        if workers is not None and int(workers) < 1:
            raise ConfigurationError(f"workers must be >= 1, got {workers}")
        self.n_workers = None if workers is None else int(workers)
        self.scheduler = scheduler
        self.window = window
        self.timeout = timeout  # [s] to connect to an existing scheduler
        self.cluster: Any = None
        self.client: Any = None

    @property
    def description(self) -> str:
        if self.scheduler:
            return f"Dask cluster at {self.scheduler}"
        return f"Dask LocalCluster, {self.n_workers} worker processes x 1 thread"

    @property
    def workers(self) -> int:
        """Threads of the cluster (all workers) when connected."""
        if self.client is None:
            return self.n_workers or 1
        return max(1, sum(self.client.nthreads().values()))

    def __enter__(self) -> Any:
        import dask
        from distributed import Client, LocalCluster

        if self.scheduler is None:
            try:
                # one task per worker at a time: no short task waits behind a long one
                with dask.config.set({"distributed.scheduler.worker-saturation": 1.0}):
                    self.cluster = LocalCluster(
                        n_workers=self.n_workers,
                        threads_per_worker=1,
                        processes=True,
                        env=SINGLE_THREAD_ENV,
                        dashboard_address=":0",
                        silence_logs=logging.ERROR,
                    )
            except RuntimeError as exc:  # the worker processes did not start
                raise CdprError(
                    f"could not start a local Dask cluster of {self.n_workers} workers: {exc} "
                    "(a script that starts one needs `if __name__ == '__main__':`)"
                ) from exc
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(self.scheduler, timeout=f"{self.timeout}s")
            except (OSError, TimeoutError) as exc:
                raise ConfigurationError(
                    f"cannot connect to the Dask scheduler at {self.scheduler!r}: {exc}"
                ) from exc
        return self

    def __exit__(self, *exc: object) -> Literal[False]:
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        self.client = self.cluster = None
        return False

    def run(self, tasks: Iterable[Task]) -> Iterator[tuple[Task, dict[str, Any]]]:
        """Keep at most ``window`` tasks in flight; yield them as they finish.

        The default window, twice the cluster's threads, is re-read after every task, so
        workers that join later (dask-jobqueue) get work. Calibration tasks that share an
        experiment depend on one shared simulation task (its log moves to the workers that
        need it), released after its last user.
        """
        from distributed import as_completed

        tasks = list(tasks)
        pending = iter(tasks)
        futures: dict[Any, Any] = {}
        shared = SharedExperiments(self.client, tasks)
        queue = as_completed()

        def top_up() -> None:
            window = self.window or 2 * self.workers
            while len(futures) < window:
                task = next(pending, None)
                if task is None:
                    return
                future = self.client.submit(
                    run_task, task.kind, task.params, task.id, key=f"cdpr-study-{task.id}",
                    pure=False, **shared.acquire(task),
                )  # fmt: skip
                futures[future] = task
                queue.add(future)

        top_up()
        for future in queue:
            task = futures.pop(future)
            result = _result_of(future, task)
            future.release()
            shared.release(task)
            yield task, result
            top_up()


class SharedExperiments:
    """One Dask task per distinct simulated experiment of the calibration tasks."""

    def __init__(self, client: Any, tasks: Sequence[Task]) -> None:
        self.client = client
        self.users = Counter(experiment_key(t.params) for t in tasks if t.kind == "calibration")
        self.futures: dict[Any, Any] = {}

    def acquire(self, task: Task) -> dict:
        """``{"experiment": future}`` for a calibration task, else ``{}``."""
        if task.kind != "calibration":
            return {}
        key = experiment_key(task.params)
        if key not in self.futures:
            digest = hashlib.sha1(key.encode()).hexdigest()[:16]
            self.futures[key] = self.client.submit(
                prepare_experiment, task.params, key=f"cdpr-experiment-{digest}", pure=False
            )
        return {"experiment": self.futures[key]}

    def release(self, task: Task) -> None:
        if task.kind != "calibration":
            return
        key = experiment_key(task.params)
        self.users[key] -= 1
        if self.users[key] == 0 and key in self.futures:
            self.futures.pop(key).release()


def _result_of(future: Any, task: Task) -> dict:
    """The future's result, or a failure row when the task could not run (worker lost)."""
    try:
        return future.result()
    except Exception as exc:  # e.g. KilledWorker: recorded like a failing task
        row = {"task_id": task.id, **input_columns(task.kind, task.params)}
        row.update(failure_columns(exc, trace=""))
        row.update(elapsed_s=float("nan"), cpu_s=float("nan"), worker=worker_name())
        return {"row": row, "points": None}
