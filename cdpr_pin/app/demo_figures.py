"""Figures of the end-to-end demo (:mod:`cdpr_pin.app.demo`): the static workspace,
calibration errors, direct kinematics errors along the log, the trajectory, sensitivity and
accuracy maps."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cdpr_pin.sensitivity.figures import accuracy_figure, sensitivity_figures
from cdpr_pin.statics.figures import workspace_figure

if TYPE_CHECKING:
    from cdpr_pin.dk.result import DKSeriesResult
    from cdpr_pin.experiments.truth import GroundTruth
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.sensitivity.maps import SensitivityMap
    from cdpr_pin.statics.workspace import Workspace


MM = 1e3


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def calibration_figure(truth: GroundTruth, cal: Any, path: str | Path) -> Path:
    """Error of the estimated initial lengths per cable [mm], with 2-sigma bars."""
    plt = _pyplot()
    error = (cal.initial_lengths - truth.initial_lengths) * MM
    std = cal.initial_lengths_std * MM
    fig, ax = plt.subplots(figsize=(6, 3.5))
    cables = np.arange(1, len(error) + 1)
    ax.bar(cables, error, yerr=2 * std, capsize=4, color="tab:blue")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xticks(cables)
    ax.set_xlabel("cable $i$")
    ax.set_ylabel(r"$\hat l^0_i - l^0_i$ [mm]")
    ax.set_title(rf"Self-calibration ({cal.method}): error of $l^0$ and $2\sigma$ bars")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def dk_error_figure(
    truth: GroundTruth, series: DKSeriesResult, score: dict[str, Any], path: str | Path
) -> Path:
    """Position [mm] and rotation [deg] errors of the direct kinematics along the log."""
    plt = _pyplot()
    ok = np.flatnonzero(series.ok)
    fig, axes = plt.subplots(2, 1, figsize=(7, 4.5), sharex=True)
    t = truth.t[ok]
    axes[0].plot(t, score["position"] * MM, ".", ms=2)
    axes[0].set_ylabel("position error [mm]")
    axes[1].plot(t, np.degrees(score["angle"]), ".", ms=2, color="tab:orange")
    axes[1].set_ylabel("rotation error [deg]")
    axes[1].set_xlabel("$t$ [s]")
    for k in range(1, int(truth.segment.max()) + 1):
        start = truth.t[np.argmax(truth.segment == k)]
        for ax in axes:
            ax.axvline(start, color="0.7", lw=0.8)
    sensors = " + ".join(series.sensors).replace("_", "/")
    axes[0].set_title(f"Direct kinematics from {sensors} (segments: lines)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def trajectory_figure(
    truth: GroundTruth, series: DKSeriesResult, path: str | Path, segment: int = 0
) -> Path:
    """x, y, z of P along one swing: true and estimated by the direct kinematics [m]."""
    plt = _pyplot()
    rows = np.flatnonzero(truth.segment == segment)
    ok = rows[series.ok[rows]]
    fig, axes = plt.subplots(3, 1, figsize=(7, 5.5), sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(truth.t[rows], truth.zeta[rows, i], "-", lw=1.5, label="true")
        ax.plot(truth.t[ok], series.zeta[ok, i], ".", ms=2, label="DK estimate")
        ax.set_ylabel(f"${'xyz'[i]}$ [m]")
    axes[0].legend(loc="upper right", markerscale=4)
    axes[-1].set_xlabel("$t$ [s]")
    axes[0].set_title(f"Swing {segment}: position of P, true and from direct kinematics")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def draw_all(
    out: Path,
    truth: GroundTruth,
    cal: Any,
    series: DKSeriesResult,
    dk_score: dict[str, Any],
    smap: SensitivityMap,
    robot: Robot | None = None,
    ws: Workspace | None = None,
) -> dict[str, Path]:
    """All demo figures into ``out``; returns {name: path}. With ``robot`` and its static
    workspace ``ws`` also ``workspace.png`` (:func:`~cdpr_pin.statics.figures.workspace_figure`)."""
    figures = {}
    if robot is not None and ws is not None:
        figures["workspace_figure"] = workspace_figure(robot, ws, out / "workspace.png")
    if cal is not None:  # None: the calibration was skipped
        figures["calibration_figure"] = calibration_figure(truth, cal, out / "calibration.png")
    if dk_score is not None:
        figures["dk_figure"] = dk_error_figure(truth, series, dk_score, out / "dk_errors.png")
        figures["trajectory_figure"] = trajectory_figure(truth, series, out / "trajectory.png")
    sens = sensitivity_figures(smap, out)
    figures["sensitivity_figure"] = sens["measured"]
    if "tilt" in sens:
        figures["sensitivity_tilt_figure"] = sens["tilt"]
    figures["accuracy_figure"] = accuracy_figure(smap, out / "accuracy.png")
    return figures
