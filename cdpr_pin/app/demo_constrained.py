"""The end-to-end demonstration for robots with n >= 6 cables (fully constrained or redundant).

Such a robot has no free motion to self-calibrate from; :func:`run_demo_fully_constrained`
runs, with no other input:

1. the wrench-feasible workspace (``cdpr_pin.statics.wrench_workspace``: the weight alone,
   the robot's tension limits) over the default pose box;
2. direct kinematics from lengths alone (``cdpr_pin.dk``), cold-started from the home pose, at
   :data:`DK_SAMPLES` feasible poses: from the exact lengths and from lengths perturbed by
   uniform errors of +-``DL_MAX``, the errors against the first-order bound
   ``S^{p,l} DL_MAX`` (Sec. 4.2.2);
3. the sensitivity map of lengths alone over the feasible poses (``cdpr_pin.sensitivity``)
   and the accuracy bounds at the home pose.

No comparison with the thesis (whose robot has 4 cables). Timings as :mod:`cdpr_pin.app.demo`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cdpr_pin import sensitivity
from cdpr_pin.app.demo import DL_MAX, finish_run, timed_step
from cdpr_pin.dk.batch import direct_kinematics_batch
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.outputs import write_json

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.outputs import RunFolder
    from cdpr_pin.sensitivity.maps import SensitivityMap
    from cdpr_pin.statics.wrench_workspace import WrenchWorkspace


#: Feasible poses whose lengths the demo perturbs.
DK_SAMPLES = 200
#: DK options of the cold starts from the home pose (the poses span the workspace).
DK_OPTIONS: dict[str, Any] = {"max_offset": None, "max_iterations": 100}


def workspace_step(
    robot: Robot, tension_limits: Sequence[float] | None = None
) -> tuple[WrenchWorkspace, dict[str, Any]]:
    from cdpr_pin.statics.wrench_workspace import wrench_feasible_workspace

    ws = wrench_feasible_workspace(robot, tension_limits=tension_limits)
    if not ws.feasible.any():
        raise ConfigurationError(
            f"robot {robot.name!r}: no wrench-feasible pose in the default pose box with "
            f"tension limits {ws.tension_limits} N"
        )
    margin = ws.margin[ws.feasible]
    summary = {
        "points": len(ws),
        "feasible": int(ws.feasible.sum()),
        "box": np.column_stack([ws.zeta.min(axis=0), ws.zeta.max(axis=0)]),
        "tension_limits": list(ws.tension_limits),
        "margin_range": [float(margin.min()), float(margin.max())],
    }
    return ws, summary


def lengths_dk_step(robot: Robot, ws: WrenchWorkspace, seed: int = 0) -> dict[str, Any]:
    """DK from exact and from perturbed lengths (uniform, +-DL_MAX) at feasible poses, batched,
    cold-started from the home pose; the position errors of the perturbed ones (those that
    converged) against the first-order bound ``S^{p,l} DL_MAX``. ``failed``: samples of the
    exact lengths that did not converge (the perturbed ones are counted apart)."""
    rng = np.random.default_rng(seed)
    poses = ws.feasible_points()
    poses = poses[rng.choice(len(poses), min(DK_SAMPLES, len(poses)), replace=False)]
    lengths = robot.inverse_kinematics_batch(poses).lengths
    noisy = lengths + rng.uniform(-DL_MAX, DL_MAX, lengths.shape)
    weights = {"lengths": DL_MAX / np.sqrt(3.0)}  # the sd of the perturbation
    exact_res = direct_kinematics_batch(robot, robot.home_pose, lengths, **DK_OPTIONS)
    noisy_res = direct_kinematics_batch(
        robot, robot.home_pose, noisy, weights=weights, **DK_OPTIONS
    )
    exact = np.linalg.norm(exact_res.zeta[:, :3] - poses[:, :3], axis=1)
    ok = noisy_res.converged
    error = np.linalg.norm(noisy_res.zeta[ok, :3] - poses[ok, :3], axis=1)
    bound = sensitivity.sensitivity_map(robot, poses[ok], "lengths").position * DL_MAX
    return {
        "samples": len(poses),
        "failed": int(np.count_nonzero(~exact_res.converged)),
        "max_position_error_exact_lengths": float(exact[exact_res.converged].max(initial=0.0)),
        "perturbed_not_converged": int(np.count_nonzero(~ok)),
        "perturbed_flagged": int(np.count_nonzero(ok & ~noisy_res.ok)),
        "median_position_error": float(np.median(error)) if ok.any() else None,
        "max_position_error": float(error.max()) if ok.any() else None,
        "max_error_over_bound": float(np.max(error / bound)) if ok.any() else None,
        "dl_max": DL_MAX,
    }


def sensitivity_step(robot: Robot, ws: WrenchWorkspace) -> tuple[SensitivityMap, dict[str, Any]]:
    smap = sensitivity.sensitivity_map(robot, ws, "lengths", DL_MAX)
    ranges = smap.ranges()
    pos, rot = sensitivity.max_errors(robot, robot.home_pose, "lengths", DL_MAX)
    summary = {
        "points": len(smap),
        "measured_angles": [],
        "position": list(ranges["position"]),
        "orientation": list(ranges["yaw"]),
        "units": {"position": "m/m", "orientation": "rad/m"},
        "home_accuracy": {"dl_max": DL_MAX, "position": pos, "orientation": rot},
    }
    return smap, summary


def run_demo_fully_constrained(
    robot: Robot,
    seed: int = 0,
    run: RunFolder | None = None,
    log_step: Callable[[str], object] | None = None,
    tension_limits: Sequence[float] | None = None,
) -> dict[str, Any]:
    """The demo for n >= 6 cables (module doc); ``run``: a
    :class:`~cdpr_pin.outputs.RunFolder` to write results.json, the sensitivity map and its
    figures into (None: nothing written)."""
    results, timings = {"robot": robot.name, "config": None, "seed": int(seed)}, {}
    (ws, results["workspace"]), timings["workspace"] = timed_step(
        "wrench-feasible workspace", log_step, workspace_step, robot, tension_limits
    )
    results["direct_kinematics"], timings["direct_kinematics"] = timed_step(
        "direct kinematics from lengths", log_step, lengths_dk_step, robot, ws, seed
    )
    (smap, results["sensitivity"]), timings["sensitivity"] = timed_step(
        "sensitivity map", log_step, sensitivity_step, robot, ws
    )
    return finish_run(results, timings, run, lambda folder: _write(folder, results, smap, robot))


def _write(out: Path, results: dict[str, Any], smap: SensitivityMap, robot: Robot) -> dict:
    from cdpr_pin.sensitivity.figures import accuracy_figure, sensitivity_figures
    from cdpr_pin.tables import sidecar_path

    csv = smap.to_csv(out / "sensitivity_map.csv", robot.coordinate_names,
                      {"robot": robot.name, "command": "cdpr demo"})  # fmt: skip
    files = {"results": "results.json", "map": csv.name, "map_metadata": sidecar_path(csv).name}
    files["sensitivity_figure"] = sensitivity_figures(smap, out)["measured"].name
    files["accuracy_figure"] = accuracy_figure(smap, out / "accuracy.png").name
    write_json(out / "results.json", {**results, "files": files})
    return files
