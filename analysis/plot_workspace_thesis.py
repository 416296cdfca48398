"""Static workspace of the thesis robot: minimum tension and the lowest natural frequency on
three horizontal sections (z = -1.5, -1.0, -0.5 m) of the default box, yaw 0.

Run: ``python analysis/plot_workspace_thesis.py`` (about 10 s; writes
docs/figures/workspace_thesis.png). The figure is
:func:`cdpr_pin.statics.figures.workspace_figure`, as ``cdpr workspace --plot`` draws it.
"""

from __future__ import annotations

from pathlib import Path

import cdpr_pin
from cdpr_pin.reporting import progress
from cdpr_pin.statics import static_workspace, workspace_grid
from cdpr_pin.statics.figures import workspace_figure

OUT = Path(__file__).resolve().parent.parent / "docs" / "figures" / "workspace_thesis.png"
SHAPE = (41, 31, 3, 1)  # x, y through 0 (odd counts), z = -1.5, -1.0, -0.5 m, yaw 0


def main() -> None:
    robot = cdpr_pin.thesis_robot()
    ws = static_workspace(robot, workspace_grid(robot, shape=SHAPE), progress=progress)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    workspace_figure(robot, ws, OUT, frequency=True)
    print(f"feasible {int(ws.feasible.sum())} of {len(ws)}; wrote {OUT}")


if __name__ == "__main__":
    main()
