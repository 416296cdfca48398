"""The end-to-end demonstration: workspace -> experiment -> calibration -> DK -> accuracy.

:func:`run_demo` runs the whole pipeline of the package on one robot (default: the
embedded thesis robot) with no other input:

1. static workspace over the default grid (``cdpr_pin.statics``);
2. a simulated free-motion experiment under the thesis noise model
   (``cdpr_pin.experiments``): thesis Config C on the thesis robot, else swing centres chosen
   in the robot's static workspace (:func:`cdpr_pin.experiments.runner.workspace_config`);
3. self-calibration of the initial cable lengths (``cdpr_pin.calibration``, the most
   accurate formulation for the log's columns, in RPY angles where the robot uses another
   parametrization); a calibration the package refuses for the robot is reported as skipped,
   with the reason, and the DK then uses the nominal initial lengths;
4. direct kinematics of every sample with the calibrated lengths and swivel angles and the
   measured roll and pitch (``cdpr_pin.dk``; 3 cables: a simulated IMU attitude, roll, pitch
   and yaw, instead), scored against the ground truth;
5. sensitivity indices and accuracy bounds over the workspace (``cdpr_pin.sensitivity``),
   next to the thesis's published ranges for the thesis robot.

A robot with n >= 6 cables has no free motion to self-calibrate from: :func:`run_demo` runs
:func:`cdpr_pin.app.demo_constrained.run_demo_fully_constrained` instead.

Each step's results go into a JSON-able dict; :mod:`cdpr_pin.app.demo_figures` draws them.
Timings: ``elapsed_s`` (total) and ``step_elapsed_s`` (per step) [s].
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cdpr_pin import calibration, experiments, sensitivity, statics
from cdpr_pin.dk.problem import DEFAULT_STD
from cdpr_pin.dk.series import direct_kinematics_log
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.experiments.logs import write_log
from cdpr_pin.experiments.runner import check_seed, workspace_config
from cdpr_pin.experiments.sensors import imu_attitude
from cdpr_pin.experiments.truth import score_initial_lengths, score_poses, write_truth
from cdpr_pin.outputs import RunFolder, write_json

if TYPE_CHECKING:
    from cdpr_pin.dk.result import DKSeriesResult
    from cdpr_pin.experiments.logs import MeasurementLog
    from cdpr_pin.experiments.truth import GroundTruth
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.sensitivity.maps import SensitivityMap
    from cdpr_pin.statics.workspace import Workspace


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


def timed_step(
    name: str,
    log_step: Callable[[str], object] | None,
    fn: Callable[..., Any],
    *args: Any,
    **kwargs: Any,
) -> tuple[Any, float]:
    """``(fn(*args, **kwargs), elapsed [s])``, the start and end reported to ``log_step``."""
    t0 = time.perf_counter()
    if log_step:
        log_step(f"{name} ...")
    out = fn(*args, **kwargs)
    elapsed = time.perf_counter() - t0
    if log_step:
        log_step(f"{name}: done in {elapsed:.1f} s")
    return out, elapsed


def workspace_step(
    robot: Robot,
    shape: Sequence[int] | None = None,
    tension_limits: Sequence[float] | None = None,
) -> tuple[Workspace, dict[str, Any]]:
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


def calibration_step(
    robot: Robot, log: MeasurementLog, truth: GroundTruth
) -> tuple[Any, dict[str, Any]]:
    """Self-calibration of l0 with the best formulation for the log, scored; ``(None,
    {"skipped": True, "reason": ...})`` when the package refuses it for this robot.

    The inclinometer formulations are written in RPY angles: a robot of another
    parametrization is calibrated as its RPY twin (:meth:`Robot.with_orientation`; l0 does
    not depend on the parametrization).
    """
    try:
        result = calibration.calibrate(robot.with_orientation("rpy"), log)
    except ConfigurationError as exc:
        return None, {"skipped": True, "reason": str(exc), "converged": False}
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


def dk_sensors(robot: Robot, swivel: bool = True) -> tuple[str, ...]:
    """The demo's DK sensors: lengths and the fewest angles that make 6 measurements with
    them: the inclinometers' roll and pitch for 4-5 cables, plus the swivel angles when
    available (``swivel``: absolute in the log or from a calibrated sigma0; they fix the yaw
    that lengths and roll/pitch leave ill-determined on some robots, e.g. "offset"); an IMU
    attitude for 3 cables."""
    if robot.n_cables >= 4:
        return ("lengths", "swivel", "roll_pitch") if swivel else ("lengths", "roll_pitch")
    if robot.n_cables == 3:
        return ("lengths", "attitude")
    raise ConfigurationError(
        f"robot {robot.name!r}: {robot.n_cables} cable lengths and an IMU make "
        f"{robot.n_cables + 3} < 6 measurements; the direct kinematics needs 3 cables or more"
    )


def dk_step(
    robot: Robot, log: MeasurementLog, truth: GroundTruth, cal: Any, seed: int = 0
) -> tuple[DKSeriesResult, dict[str, Any] | None, dict[str, Any]]:
    """Direct kinematics of every sample from the calibrated lengths and swivel angles (the
    calibrated sigma0 plus the increments) and roll/pitch (3 cables: an IMU attitude,
    simulated from the truth with sd 0.5 deg), scored.

    Each segment (swing) starts from the geometrico-static equilibrium of its lengths
    ``l0 + dl`` (the centre the platform swings about; never the ground truth); the other
    samples are warm-started from the previous one. Without a calibration (skipped) the
    nominal initial lengths of the simulation are used, and no incremental swivel angles.
    """
    sigma0 = None if cal is None else cal.sigma0
    sensors = dk_sensors(robot, log.swivel is not None or sigma0 is not None)
    l0 = truth.initial_lengths if cal is None else cal.initial_lengths
    extra = {}
    if "attitude" in sensors:
        rng = np.random.default_rng([int(seed), 1])  # independent of the experiment's noise
        R = robot.orientation.matrix(truth.zeta[:, 3:])
        extra["attitude"] = imu_attitude(R, DEFAULT_STD["attitude"], rng)
    log_sensors = tuple(name for name in sensors if name != "attitude")
    series = direct_kinematics_log(robot, log, l0, sensors=log_sensors, initial_swivel=sigma0,
                                   **extra)  # fmt: skip
    ok = series.ok
    score = score_poses(truth, series.zeta[ok], rows=np.flatnonzero(ok)) if ok.any() else None
    summary = {
        "sensors": list(sensors),
        "initial_lengths": "calibrated" if cal is not None else "nominal (calibration skipped)",
        "samples": len(series.zeta),
        "failed": int(series.n_failed),
        "max_position_error": None if score is None else score["max_position"],
        "median_position_error": None if score is None else float(np.median(score["position"])),
        "max_angle_error": None if score is None else score["max_angle"],
        "median_angle_error": None if score is None else float(np.median(score["angle"])),
    }
    return series, score, summary


def sensitivity_step(robot: Robot, ws: Workspace) -> tuple[SensitivityMap, dict[str, Any]]:
    """Indices and accuracy bounds (dl_max = 10 mm, 0.2 deg) over the feasible workspace
    (3 cables: roll, pitch and yaw measured); the thesis's ranges for the thesis robot only."""
    angles = ("roll", "pitch", "yaw") if robot.n_cables == 3 else None
    smap = sensitivity.sensitivity_map(
        robot, ws, "lengths", DL_MAX, TILT_MAX, measured_angles=angles
    )
    ranges = {}
    for name, (lo, hi, unit) in THESIS_RANGES.items():
        vmin, vmax = smap.ranges()[name]
        k = REPORT_SCALE[name]
        ranges[name] = {"ours": [vmin * k, vmax * k], "unit": unit}
        if robot.name == "thesis":
            ranges[name]["thesis"] = [lo, hi]
    centre = statics.inverse_geometrico_static(robot, statics.default_box(robot).mean(axis=1))
    pos, yaw = sensitivity.max_errors(
        robot, centre.zeta, "lengths", DL_MAX, TILT_MAX, measured_angles=angles
    )
    summary = {
        "points": len(smap),
        "measured_angles": list(angles or ("roll", "pitch")),
        "ranges": ranges,
        "centre_accuracy": {"dl_max": DL_MAX, "tilt_max": TILT_MAX, "position": pos, "yaw": yaw},
    }
    return smap, summary


def run_demo(
    robot: Robot,
    config: Any = None,
    seed: int = 0,
    out: str | Path | None = None,
    log_step: Callable[[str], object] | None = None,
    workspace_shape: Sequence[int] | None = None,
    *,
    force: bool = False,
    tension_limits: Sequence[float] | None = None,
    metadata: dict[str, Any] | None = None,
) -> dict:
    """Run the pipeline; write log.csv, truth.json, results.json and figures to ``out``.

    ``config``: an experiment (shipped name, YAML path or
    :class:`~cdpr_pin.experiments.runner.ExperimentConfig`); default Config C for the thesis
    robot, else :func:`~cdpr_pin.experiments.runner.workspace_config` of the robot's static
    workspace. A robot with n >= 6 cables runs
    :func:`~cdpr_pin.app.demo_constrained.run_demo_fully_constrained` (no experiment).

    ``out`` (a folder) is checked before anything is computed and written at the end in one
    step (:class:`cdpr_pin.outputs.RunFolder`: another run's files are replaced only with
    ``force``; an interrupted run leaves the previous files). Returns the results dict (SI
    units). ``log_step(message)`` reports progress.
    """
    check_seed(seed)
    run = None
    if out is not None:
        run = RunFolder(out, force=force, command="cdpr demo", metadata=metadata)
    if not robot.under_actuated:
        from cdpr_pin.app.demo_constrained import run_demo_fully_constrained

        return run_demo_fully_constrained(robot, seed, run, log_step, tension_limits)
    results, timings = {"robot": robot.name, "seed": int(seed)}, {}
    (ws, results["workspace"]), timings["workspace"] = timed_step(
        "static workspace", log_step, workspace_step, robot, workspace_shape, tension_limits
    )
    if config is None:
        config = "C" if robot.name == "thesis" else workspace_config(robot, ws)
    name = config.name if isinstance(config, experiments.ExperimentConfig) else str(config)
    results["config"] = name
    (log, truth), timings["experiment"] = timed_step(
        f"free-motion experiment {name}",
        log_step,
        experiments.run_experiment,
        robot,
        config,
        seed,
        tension_limits=tension_limits,
    )
    results["experiment"] = {
        "samples": log.n_samples,
        "segments": len(log.segments),
        "sample_period": log.sample_period,
        "centres": truth.centres,
    }
    (cal, results["calibration"]), timings["calibration"] = timed_step(
        "self-calibration", log_step, calibration_step, robot, log, truth
    )
    (series, dk_score, results["direct_kinematics"]), timings["direct_kinematics"] = timed_step(
        "direct kinematics of the log", log_step, dk_step, robot, log, truth, cal, seed
    )
    (smap, results["sensitivity"]), timings["sensitivity"] = timed_step(
        "sensitivity map", log_step, sensitivity_step, robot, ws
    )
    return finish_run(results, timings, run, lambda folder: _write(
        folder, results, log, truth, ws, cal, series, dk_score, smap, robot))  # fmt: skip


def finish_run(
    results: dict, timings: dict, run: RunFolder | None, write: Callable[[Path], dict[str, Path]]
) -> dict:
    """``results`` with the step timings and, given a :class:`~cdpr_pin.outputs.RunFolder`
    ``run``, the files ``write(folder)`` puts into it (``results["files"]``)."""
    results["step_elapsed_s"] = timings
    results["elapsed_s"] = float(sum(timings.values()))
    if run is not None:
        with run.writing() as folder:
            results["files"] = write(folder)
    return results


def _write(
    out: Path,
    results: dict[str, Any],
    log: MeasurementLog,
    truth: GroundTruth,
    ws: Any,
    cal: Any,
    series: Any,
    dk_score: Any,
    smap: SensitivityMap,
    robot: Robot,
) -> dict:
    from cdpr_pin.app.demo_figures import draw_all

    write_log(out / "log.csv", log)
    write_truth(out / "truth.json", truth)
    files = {"log": "log.csv", "log_metadata": "log.meta.json", "truth": "truth.json",
             "results": "results.json"}  # fmt: skip
    figures = draw_all(out, truth, cal, series, dk_score, smap, robot=robot, ws=ws)
    files.update({k: str(p.relative_to(out)) for k, p in figures.items()})
    write_json(out / "results.json", {**results, "files": files})
    return files
