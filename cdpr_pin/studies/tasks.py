"""Task functions: one task's parameters in, one result row (and a map chunk's points) out.

:func:`run_task` never raises for a failure of the task itself: the row then has
``status = "error"`` and the exception in ``error`` (type and message) and ``traceback``,
and the study goes on. Every row has the task's inputs, ``status``, ``error`` and the
columns :data:`RUN_COLUMNS` (``elapsed_s`` wall and ``cpu_s`` CPU time of the task [s],
``calibrate_s`` of the solver, ``worker`` host:pid, ``traceback``), the only ones that
depend on where and when the task ran. BLAS runs on one thread inside a task
(threadpoolctl), so the results do not depend on the executor either.
"""

from __future__ import annotations

import json
import os
import socket
import time
import traceback
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from threadpoolctl import threadpool_limits

from cdpr_pin.studies import inputs

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.sensitivity.maps import SensitivityMap
    from cdpr_pin.statics.workspace import Workspace


RUN_COLUMNS = ("elapsed_s", "cpu_s", "calibrate_s", "worker", "traceback")
MAP_STATS = ("position_error", "yaw_error", "condition")


@dataclass(frozen=True)
class Failure:
    """A step that raised: ``error`` (type: message) and ``traceback`` text."""

    error: str
    traceback: str


def run_task(kind: str, params: dict, task_id: str, experiment: Any = None) -> dict:
    """Run one task; returns ``{"row": dict, "points": dict of arrays or None}``.

    ``experiment``: the result of :func:`prepare_experiment` for a calibration task when an
    executor computed it as a shared step (None: simulated here, memoized per process).
    """
    start, cpu = time.perf_counter(), time.process_time()
    row = {"task_id": task_id, **input_columns(kind, params)}
    points = None
    try:
        if isinstance(experiment, Failure):
            row.update(status="error", error=experiment.error, traceback=experiment.traceback)
        else:
            with threadpool_limits(limits=1):
                if kind == "calibration":
                    row.update(calibration_outputs(params, experiment))
                else:
                    outputs, points = map_outputs(kind, params)
                    row.update(outputs)
            row.update(status="ok", error="", traceback="")
    except Exception as exc:  # recorded in the table; the study goes on
        row.update(failure_columns(exc))
    row.update(elapsed_s=time.perf_counter() - start, cpu_s=time.process_time() - cpu)
    row.update(worker=worker_name())
    return {"row": row, "points": points}


def prepare_experiment(params: dict) -> Any:
    """The simulated log of a calibration task (shared by the tasks of equal
    :func:`~cdpr_pin.studies.inputs.experiment_key`), or a :class:`Failure`."""
    try:
        with threadpool_limits(limits=1):
            return inputs.simulated_log(params)
    except Exception as exc:
        cols = failure_columns(exc)
        return Failure(cols["error"], cols["traceback"])


def failure_columns(exc: BaseException, trace: str | None = None) -> dict:
    """``status``/``error``/``traceback`` of a task that raised ``exc``."""
    if trace is None:
        trace = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    return {
        "status": "error",
        "error": f"{type(exc).__name__}: {exc}"[:2000],
        "traceback": trace[-4000:],
    }


def worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def input_columns(kind: str, params: dict) -> dict:
    """The task's parameters as flat table columns (mappings and lists as JSON text)."""
    cols = {}
    for name, value in params.items():
        if name == "robot":
            value = inputs.robot_label(value)
        elif name == "config":
            value = inputs.config_label(value)
        elif isinstance(value, (dict, list)):
            value = json.dumps(value, sort_keys=True)
        cols[name] = "" if value is None and name in ("sensors", "encoders") else value
    return cols


def calibration_outputs(params: dict, experiment: Any = None) -> dict:
    """Simulate the experiment (unless given; memoized), calibrate, compare with the true
    l0 [m]."""
    from cdpr_pin.calibration import calibrate

    robot = inputs.robot_from_param(params["robot"])
    log, l0_true, suite = experiment or inputs.simulated_log(params)
    guess = None if params["guess_scale"] is None else params["guess_scale"] * l0_true
    res = calibrate(
        robot,
        log,
        params["method"],
        initial_lengths=guess,
        max_iterations=int(params["max_iterations"]),
        noise=inputs.noise_model(suite),
    )
    error = res.initial_lengths - l0_true
    out = {
        "encoders": suite.encoders,
        "converged": bool(res.converged),
        "iterations": int(res.iterations),
        "cost": float(res.cost),
        "rank": int(res.rank),
        "n_globals": int(res.n_globals),
        "well_posed": bool(res.well_posed),
        "smallest_sv": float(res.global_singular_values[-1]),
        "condition": float(res.condition),
        "n_equations": int(res.n_equations),
        "n_unknowns": int(res.n_unknowns),
        "message": str(res.message),
        "max_abs_error_m": float(np.max(np.abs(error))),
        "max_abs_error_pct": float(np.max(np.abs(100 * error / l0_true))),
        "max_std_m": float(np.max(res.initial_lengths_std)),
        "calibrate_s": float(res.elapsed),
    }
    for i in range(robot.n_cables):
        out[f"l0_true_m_{i + 1}"] = float(l0_true[i])
        out[f"l0_m_{i + 1}"] = float(res.initial_lengths[i])
        out[f"l0_error_m_{i + 1}"] = float(error[i])
        out[f"l0_std_m_{i + 1}"] = float(res.initial_lengths_std[i])
    return out


def map_outputs(kind: str, params: dict) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """Static workspace (and sensitivity map) of one grid chunk: summary and points."""
    from cdpr_pin.statics import static_workspace
    from cdpr_pin.studies.grids import grid_chunk

    robot = inputs.robot_from_param(params["robot"])
    grid = grid_chunk(params)
    limits = params.get("tension_limits")
    ws = static_workspace(robot, grid, None if limits is None else tuple(limits))
    summary = {
        "points": len(grid),
        "converged": int(ws.converged.sum()),
        "stable": int(ws.stable.sum()),
        "feasible": int(ws.feasible.sum()),
    }
    index = np.arange(params["start"], params["stop"])
    if kind == "workspace":
        return summary, _workspace_points(robot, ws, index)
    return _sensitivity(robot, ws, index, params, summary)


def _workspace_points(robot: Robot, ws: Workspace, index: Any) -> dict:
    cols = {"grid_index": index}
    for k, c in enumerate(robot.controlled):
        cols[f"{robot.coordinate_names[c]}_controlled"] = ws.controlled[:, k]
    cols.update({name: ws.zeta[:, k] for k, name in enumerate(robot.coordinate_names)})
    cols.update({f"tau_{i + 1}": ws.tensions[:, i] for i in range(robot.n_cables)})
    cols.update(converged=ws.converged, stable=ws.stable, feasible=ws.feasible,
                residual=ws.residual)  # fmt: skip
    return cols


def _sensitivity(
    robot: Robot, ws: Any, index: Any, params: Any, summary: dict[str, Any]
) -> tuple[Any, ...]:
    from cdpr_pin.sensitivity import sensitivity_map

    feasible = np.asarray(ws.feasible, bool)
    if not feasible.any():
        return {**summary, "singular": 0, **_stats(None)}, {"grid_index": index[:0]}
    smap = sensitivity_map(
        robot,
        ws,
        params["measured"],
        measurement_bound=params["measurement_bound"],
        tilt_bound=params["tilt_bound"],
    )
    cols = {"grid_index": index[feasible], **smap.columns()}
    return {**summary, "singular": int(smap.singular.sum()), **_stats(smap)}, cols


def _stats(smap: SensitivityMap | None) -> dict:
    """min/max over the chunk's regular points of the accuracy bounds and the condition."""
    out = {}
    for name in MAP_STATS:
        values = np.array([]) if smap is None else smap.values(name)[~smap.singular]
        out[f"{name}_min"] = float(values.min()) if values.size else float("nan")
        out[f"{name}_max"] = float(values.max()) if values.size else float("nan")
    return out
