"""Regenerate the embedded robots urdf/ipanema8 and urdf/robocrane6 from the CASPR files in
tests/data/caspr, and (with --grab-json) check urdf/grab3 against the Bologna source file.

    python analysis/build_embedded_robots.py [--grab-json PATH/Grab_prototype_33.json]

The CASPR robots are what :func:`cdpr_pin.importers.caspr.convert` writes
(tests/test_embedded_any.py checks that the committed files are exactly that).
GRAB's source, IRMA-LAB/cdpr_matlab
``config/Grab_prototype_33.json`` at commit 140c33b5b9572cd4d0fcfd893ec3c11f332b974e, carries no
license, so it is not shipped: only its numbers are in urdf/grab3, with this citation. Given the
file, ``--grab-json`` prints the largest difference between it and urdf/grab3.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np

from cdpr_pin.importers import caspr

ROOT = Path(__file__).resolve().parent.parent
CASPR_DATA = ROOT / "tests" / "data" / "caspr"
CASPR_SOURCE = (
    "Source: darwinlau/CASPR, data/model_config/models/SCDM/spatial_manipulators/{folder}/\n"
    "{bodies} and {cables}\n(commits: tests/data/caspr/SOURCES.md in the cdpr_pin repository).\n"
    "CASPR is Copyright (c) 2017, Darwin Lau, BSD 3-Clause License: see LICENSE.CASPR here.\n"
    "{description}"
)
ROBOTS = {
    "ipanema8": (
        "IPAnema 1",
        "IPAnema_1",
        "Fully constrained, cable set 'original': pulleys at (+-2, +-1.5, 2) and\n"
        "(+-2, +-1.5, 0) m (a 4 x 3 x 2 m cube frame), platform anchors on a 0.12 m square.",
    ),
    "robocrane6": (
        "NIST RoboCrane",
        "NIST_ROBOCRANE",
        "Suspended: 3 base points at z = 3 m on a 3.46 m radius, 2 cables each, to a platform\n"
        "triangle of radius 0.866 m.",
    ),
}


def build_caspr(name: str, out_root: Path = ROOT / "urdf") -> caspr.CasprImport:
    """Write ``out_root/name`` from the CASPR files (and the CASPR license next to them)."""
    model_name, folder, description = ROBOTS[name]
    bodies, cables = caspr.find_model(CASPR_DATA / "models_list.csv", model_name)
    source = CASPR_SOURCE.format(
        folder=folder, bodies=bodies.name, cables=cables.name, description=description
    )
    out = out_root / name
    report = caspr.convert(caspr.read_model(bodies, cables), out, name=name, source=source)
    shutil.copyfile(CASPR_DATA / "LICENSE", out / "LICENSE.CASPR")
    return report


def compare_grab(path: Path) -> float:
    """Largest difference between the active actuators of the Bologna file and urdf/grab3."""
    from cdpr_pin.model.loader import load_robot

    raw = json.loads(path.read_text())
    robot = load_robot(None, ROOT / "urdf" / "grab3" / "pulleys.yaml")
    active = [a for a in raw["actuator"] if a["active"]]
    diffs = []
    for i, a in enumerate(active):
        p = a["pulley"]
        diffs.append(np.abs(robot.pulleys.p_WD[i] - np.ravel(p["pos_OD_glob"])).max())
        diffs.append(abs(robot.pulleys.radius[i] - p["radius"]))
        diffs.append(np.abs(robot.p_PA[i] - np.ravel(a["winch"]["pos_PA_loc"])).max())
        diffs.append(np.abs(robot.pulleys.R_WD[i][:, 0] - np.ravel(p["vers_i"])).max())
    plat = raw["platform"]
    diffs.append(abs(robot.platform.mass - plat["mass"]))
    diffs.append(np.abs(robot.platform.p_PG - np.ravel(plat["pos_PG_loc"])).max())
    diffs.append(np.abs(robot.platform.I_G - np.asarray(plat["inertia_mat_G_loc"])).max())
    axis = np.ravel(plat["gravity_axis"])
    diffs.append(np.abs(robot.platform.gravity + 9.80665 * axis / np.linalg.norm(axis)).max())
    return float(max(diffs))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grab-json", type=Path, help="cdpr_matlab Grab_prototype_33.json")
    args = parser.parse_args()
    for name in ROBOTS:
        report = build_caspr(name)
        print(f"{name}: wrote {report.urdf} and {report.yaml}")
    if args.grab_json is not None:
        print(f"grab3 vs {args.grab_json}: largest difference {compare_grab(args.grab_json):.3g}")


if __name__ == "__main__":
    main()
