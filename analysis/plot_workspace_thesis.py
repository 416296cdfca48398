"""Static workspace of the thesis robot: feasible points, minimum tension and the lower
natural frequency on three horizontal sections of the default box.

Run: ``python analysis/plot_workspace_thesis.py`` (writes docs/figures/workspace_thesis.png).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import cdpr_pin
from cdpr_pin.reporting import progress
from cdpr_pin.statics import natural_frequencies, static_workspace, workspace_grid

OUT = Path(__file__).resolve().parent.parent / "docs" / "figures" / "workspace_thesis.png"


def main() -> None:
    robot = cdpr_pin.thesis_robot()
    shape = (41, 31, 3, 1)
    ws = static_workspace(robot, workspace_grid(robot, shape=shape), progress=progress)
    x = ws.controlled[:, 0].reshape(shape[:3]) * 1e3
    y = ws.controlled[:, 1].reshape(shape[:3]) * 1e3
    z = ws.controlled[:, 2].reshape(shape[:3])
    tau_min = np.where(ws.feasible, ws.tensions.min(axis=1), np.nan).reshape(shape[:3])
    freq = np.full(len(ws), np.nan)
    for k in np.flatnonzero(ws.feasible):
        freq[k] = natural_frequencies(robot, ws.zeta[k])[0]
    freq = freq.reshape(shape[:3])
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), sharex=True, sharey=True)
    for j in range(shape[2]):
        for row, (data, label, cmap) in enumerate(
            ((tau_min, "min tension [N]", "viridis"), (freq, "lowest frequency [Hz]", "plasma"))
        ):
            ax = axes[row, j]
            im = ax.pcolormesh(x[:, :, j], y[:, :, j], data[:, :, j], cmap=cmap, shading="auto")
            fig.colorbar(im, ax=ax, label=label)
            ax.set_title(f"z = {z[0, 0, j] * 1e3:.0f} mm, yaw = 0 deg")
            ax.set_xlabel("x [mm]")
            ax.set_ylabel("y [mm]")
            ax.set_aspect("equal")
    fig.suptitle("Thesis robot static workspace (white: infeasible, tension < 1 N)")
    fig.tight_layout()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT, dpi=110)
    print(f"feasible {int(ws.feasible.sum())} of {len(ws)}; wrote {OUT}")


if __name__ == "__main__":
    main()
