"""Headless-Chromium screenshots of the Meshcat scene for the docs (docs/figures/meshcat_*.png).

- ``meshcat_sensitivity.png``: thesis robot at the workspace centre, the feasible equilibria
  of the default grid coloured by S^{p,l} (the scene ``cdpr sensitivity`` writes);
- ``meshcat_go1.png``: Unitree Go1 (example-robot-data) hung from four cables
  (``urdf/go1/pulleys.yaml``), points coloured by the smallest tension;
- ``meshcat_three_cable.png``: a 3-cable robot on the thesis platform
  (``tests/data/three_cable_pulleys.yaml``), smallest tension;
- ``meshcat_solo12.png``: the embedded Solo-12, legs folded, smallest tension.

Needs Chromium (``apt-get install chromium``). Run: ``python analysis/meshcat_scenes.py``
(about 1 min).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import cdpr_pin
from cdpr_pin import sensitivity, statics, viewer
from cdpr_pin.model.loader import embedded_paths
from cdpr_pin.resources import robots_dir
from cdpr_pin.sensitivity.units import label, to_report
from cdpr_pin.statics.figures import shape_through
from cdpr_pin.viewer.screenshot import screenshot

ROOT = Path(__file__).resolve().parent.parent
FIGURES = ROOT / "docs" / "figures"
TENSION = r"smallest tension $\tau_{\min}$ [N]"


def robots():
    yield "solo12", cdpr_pin.embedded_robot("solo12")
    yield "go1", cdpr_pin.load_robot(None, robots_dir() / "go1" / "pulleys.yaml")
    three = ROOT / "tests" / "data" / "three_cable_pulleys.yaml"
    yield "three_cable", cdpr_pin.load_robot(embedded_paths("thesis")[0], three)


def centre_pose(robot):
    return statics.inverse_geometrico_static(robot, statics.default_box(robot).mean(axis=1)).zeta


def tension_scene(robot, path, shape):
    ws = statics.static_workspace(robot, statics.workspace_grid(robot, shape=shape))
    feasible = ws.feasible
    points, values = ws.zeta[feasible, :3], ws.tensions[feasible].min(axis=1)
    return viewer.export_html(robot, centre_pose(robot), path, points, values, TENSION)


def sensitivity_scene(path):
    robot = cdpr_pin.thesis_robot()
    grid = statics.workspace_grid(robot, shape=shape_through(robot))
    smap = sensitivity.sensitivity_map(robot, statics.static_workspace(robot, grid))
    values = to_report("lengths", "position", smap.position)
    return viewer.export_html(
        robot, centre_pose(robot), path, smap.points, values, label("lengths", "position")
    )


def main() -> int:
    FIGURES.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        pages = {"sensitivity": sensitivity_scene(tmp / "sensitivity.html")}
        for name, robot in robots():
            shape = (13, 9, 9, 1)[: robot.n_cables]
            pages[name] = tension_scene(robot, tmp / f"{name}.html", shape)
        for name, page in pages.items():
            print(f"wrote {screenshot(page, FIGURES / f'meshcat_{name}.png')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
