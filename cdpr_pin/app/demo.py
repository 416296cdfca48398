"""The end-to-end demonstration: workspace -> experiment -> calibration -> DK -> accuracy.

:func:`run_demo` runs the whole pipeline of the package on one robot (default: the
embedded thesis robot) with no other input:

1. static workspace over the default grid (``cdpr_pin.statics``);
2. a simulated free-motion experiment (thesis Config C by default) under the thesis noise
   model (``cdpr_pin.experiments``);
3. self-calibration of the initial cable lengths (``cdpr_pin.calibration``, the most
   accurate formulation for the log's columns);
4. direct kinematics of every sample with the calibrated lengths and the measured roll and
   pitch (``cdpr_pin.dk.batch``), scored against the ground truth;
5. sensitivity indices and accuracy bounds over the workspace (``cdpr_pin.sensitivity``),
   next to the thesis's published ranges.

Each step's results go into a JSON-able dict; :mod:`cdpr_pin.app.demo_figures` draws them.
Timings: ``elapsed_s`` (total) and ``step_elapsed_s`` (per step) [s].
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from cdpr_pin import calibration, experiments, sensitivity, statics
from cdpr_pin.dk.batch import direct_kinematics_log
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.experiments.logs import write_log
from cdpr_pin.experiments.runner import check_seed
from cdpr_pin.experiments.truth import score_initial_lengths, score_poses, write_truth
from cdpr_pin.outputs import RunFolder, write_json

#: Chapter 4 ranges published in the thesis (report units), for the summary.
THESIS_RANGES = {
    "position": (1.78, 6.19, "mm/mm"),
    "yaw": (0.77, 1.51, "deg/mm"),
    "position_tilt": (0.64, 3.89, "mm/deg"),
    "yaw_tilt": (0.01, 1.81, "deg/deg"),
}
REPORT_SCALE = {
    "position": 1.0,
    "yaw": np.degrees(1e-3),
    "position_tilt": np.radians(1e3),
    "yaw_tilt": 1.0,
}  # SI -> mm/mm, deg/mm, mm/deg, deg/deg
DL_MAX = 0.010  # [m] length error bound of the accuracy map (thesis Fig. 4.5)
TILT_MAX = np.radians(0.2)  # [rad] roll/pitch error bound (thesis)


def _step(name, log_step, fn, *args, **kwargs):
    t0 = time.perf_counter()
    if log_step:
        log_step(f"{name} ...")
    out = fn(*args, **kwargs)
    elapsed = time.perf_counter() - t0
    if log_step:
        log_step(f"{name}: done in {elapsed:.1f} s")
    return out, elapsed


def workspace_step(robot, shape=None, tension_limits=None):
    """Static workspace on the default box (``statics.default_box``), on a grid through the
    home pose (``statics.figures.shape_through``) unless ``shape`` is given."""
    from cdpr_pin.statics.figures import shape_through

    grid = statics.workspace_grid(robot, shape=shape or shape_through(robot))
    ws = statics.static_workspace(robot, grid, tension_limits)
    feasible = ws.feasible
    if not feasible.any():
        raise ConfigurationError(
            f"robot {robot.name!r}: no feasible point in the default workspace box with "
            f"tension limits {ws.tension_limits} N"
        )
    summary = {
        "points": len(ws),
        "feasible": int(feasible.sum()),
        "box": statics.default_box(robot),
        "grid": list(shape) if shape is not None else None,
        "tension_limits": list(ws.tension_limits),
        "tension_range": [float(ws.tensions[feasible].min()), float(ws.tensions[feasible].max())],
    }
    return ws, summary


def calibration_step(robot, log, truth):
    """Self-calibration of l0 with the best formulation for the log, scored."""
    result = calibration.calibrate(robot, log)
    score = score_initial_lengths(truth, result.initial_lengths)
    summary = {
        "method": result.method,
        "converged": bool(result.converged),
        "well_posed": bool(result.well_posed),
        "initial_lengths": result.initial_lengths,
        "initial_lengths_std": result.initial_lengths_std,
        "true_initial_lengths": truth.initial_lengths,
        "error": score["error"],
        "max_abs_error": score["max_abs_error"],
        "max_abs_percent": score["max_abs_percent"],
        "iterations": int(result.iterations),
    }
    return result, summary


def dk_step(robot, log, truth, cal):
    """Direct kinematics of every sample from calibrated lengths + roll/pitch, scored.

    Each segment (swing) starts from the geometrico-static equilibrium of its lengths
    ``l0 + dl`` (the centre the platform swings about; never the ground truth); the other
    samples are warm-started from the previous one.
    """
    parts = []
    for rows in log.segments:
        lengths = cal.initial_lengths + log.length_changes[rows[0]]
        guess = statics.direct_geometrico_static(robot, lengths).zeta
        parts.append(
            direct_kinematics_log(
                robot,
                log.subset(rows),
                cal.initial_lengths,
                guess=guess,
                sensors=("lengths", "roll_pitch"),
            )
        )
    series = _concatenate(parts)
    ok = series.ok
    score = score_poses(truth, series.zeta[ok], rows=np.flatnonzero(ok)) if ok.any() else None
    summary = {
        "samples": len(series.zeta),
        "failed": int(series.n_failed),
        "max_position_error": None if score is None else score["max_position"],
        "median_position_error": None if score is None else float(np.median(score["position"])),
        "max_angle_error": None if score is None else score["max_angle"],
        "median_angle_error": None if score is None else float(np.median(score["angle"])),
    }
    return series, score, summary


def _concatenate(parts):
    from dataclasses import fields, replace

    merged = {}
    for f in fields(parts[0]):
        values = [getattr(p, f.name) for p in parts]
        merged[f.name] = np.concatenate(values) if isinstance(values[0], np.ndarray) else values[0]
    return replace(parts[0], **merged)


def sensitivity_step(robot, ws):
    """Indices and accuracy bounds (dl_max = 10 mm, 0.2 deg) over the feasible workspace."""
    smap = sensitivity.sensitivity_map(robot, ws, "lengths", DL_MAX, TILT_MAX)
    ranges = {}
    for name, (lo, hi, unit) in THESIS_RANGES.items():
        vmin, vmax = smap.ranges()[name]
        k = REPORT_SCALE[name]
        ranges[name] = {"ours": [vmin * k, vmax * k], "thesis": [lo, hi], "unit": unit}
    centre = statics.inverse_geometrico_static(robot, statics.default_box(robot).mean(axis=1))
    pos, yaw = sensitivity.max_errors(robot, centre.zeta, "lengths", DL_MAX, TILT_MAX)
    summary = {
        "points": len(smap),
        "ranges": ranges,
        "centre_accuracy": {"dl_max": DL_MAX, "tilt_max": TILT_MAX, "position": pos, "yaw": yaw},
    }
    return smap, summary


def run_demo(
    robot,
    config="C",
    seed=0,
    out=None,
    log_step=None,
    workspace_shape=None,
    *,
    force=False,
    tension_limits=None,
    metadata=None,
) -> dict:
    """Run the pipeline; write log.csv, truth.json, results.json and figures to ``out``.

    ``out`` (a folder) is checked before anything is computed and written at the end in one
    step (:class:`cdpr_pin.outputs.RunFolder`: another run's files are replaced only with
    ``force``; an interrupted run leaves the previous files). Returns the results dict (SI
    units). ``log_step(message)`` reports progress.
    """
    check_seed(seed)
    run = None
    if out is not None:
        run = RunFolder(out, force=force, command="cdpr demo", metadata=metadata)
    results, timings = {"robot": robot.name, "config": str(config), "seed": int(seed)}, {}
    (ws, results["workspace"]), timings["workspace"] = _step(
        "static workspace", log_step, workspace_step, robot, workspace_shape, tension_limits
    )
    (log, truth), timings["experiment"] = _step(
        f"free-motion experiment {config}",
        log_step,
        experiments.run_experiment,
        robot,
        config,
        seed,
    )
    results["experiment"] = {
        "samples": log.n_samples,
        "segments": len(log.segments),
        "sample_period": log.sample_period,
    }
    (cal, results["calibration"]), timings["calibration"] = _step(
        "self-calibration", log_step, calibration_step, robot, log, truth
    )
    (series, dk_score, results["direct_kinematics"]), timings["direct_kinematics"] = _step(
        "direct kinematics of the log", log_step, dk_step, robot, log, truth, cal
    )
    (smap, results["sensitivity"]), timings["sensitivity"] = _step(
        "sensitivity map", log_step, sensitivity_step, robot, ws
    )
    results["step_elapsed_s"] = timings
    results["elapsed_s"] = float(sum(timings.values()))
    if run is not None:
        with run.writing() as folder:
            results["files"] = _write(
                folder, results, log, truth, ws, cal, series, dk_score, smap, robot
            )
    return results


def _write(out: Path, results, log, truth, ws, cal, series, dk_score, smap, robot) -> dict:
    from cdpr_pin.app.demo_figures import draw_all

    write_log(out / "log.csv", log)
    write_truth(out / "truth.json", truth)
    files = {"log": "log.csv", "log_metadata": "log.meta.json", "truth": "truth.json",
             "results": "results.json"}  # fmt: skip
    figures = draw_all(out, truth, cal, series, dk_score, smap, robot=robot, ws=ws)
    files.update({k: str(p.relative_to(out)) for k, p in figures.items()})
    write_json(out / "results.json", {**results, "files": files})
    return files
