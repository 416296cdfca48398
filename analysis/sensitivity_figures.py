"""Reproduce thesis Figures 4.1-4.5 and the published Chapter 4 ranges (docs/sensitivity.md).

Thesis robot (Tables 3.1, 3.2; m = 1 kg, P = COG), measured cable lengths with roll and pitch,
indices at the equilibrium poses of the static workspace (``cdpr_pin.statics``).

Writes, in ``docs/figures/``:
- ``fig4_1_sensitivity_lengths.png`` ... ``fig4_5_accuracy_10mm.png`` (Figs. 4.1-4.5),
- ``sensitivity_ranges.json`` and ``sensitivity_ranges.md`` (ranges per workspace region,
  next to the thesis; norm variants; centre accuracies).

The default region's grid passes through the home pose (``statics.figures.shape_through``:
planes x = 0, y = 0 and z = -1 m), so the slices of the figures are at y = 0. The Meshcat
screenshots are ``analysis/meshcat_scenes.py``.

Run: ``python analysis/sensitivity_figures.py`` (about 30 s).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

import cdpr_pin
from cdpr_pin import sensitivity, statics
from cdpr_pin.reporting import progress
from cdpr_pin.sensitivity.figures import THESIS_LENGTH_BOUNDS, THESIS_TILT_BOUND, thesis_figures
from cdpr_pin.sensitivity.units import to_report
from cdpr_pin.statics.figures import shape_through

FIGURES = Path(__file__).resolve().parent.parent / "docs" / "figures"
FIELDS = ("position", "yaw", "position_tilt", "yaw_tilt")
THESIS = {"position": (1.78, 6.19), "yaw": (0.77, 1.51), "position_tilt": (0.64, 3.89),
          "yaw_tilt": (0.01, 1.81)}  # fmt: skip
THESIS_CENTRE = {0.020: (40.0, 15.0), 0.015: (30.0, 12.0), 0.010: (20.0, 8.0)}  # mm, deg
# Workspace regions (controlled x, y, z, yaw; [m, rad]) and grid shapes.
REGIONS = {
    "default": (None, None),  # statics.default_box: x +-1, y +-0.6, z -1.5..-0.5, 25x21x21x1
    "large": (np.array([[-1.25, 1.25], [-0.85, 0.85], [-2.0, -0.4], [0.0, 0.0]]), (26, 18, 17, 1)),
}


def workspace(robot, box, shape):
    grid = statics.workspace_grid(robot, box, shape or shape_through(robot, box))
    return grid, statics.static_workspace(robot, grid, progress=progress)


def report_ranges(smap, values=None):
    out = {}
    for name in FIELDS:
        v = smap.values(name) if values is None else values[name]
        v = to_report("lengths", name, v[~smap.singular])
        out[name] = (float(v.min()), float(v.max()))
    return out


def spectral_ranges(robot, smap):
    """The same ranges with the spectral norm ||.||_2 instead of ||.||_{inf,2} (a check)."""
    lin = sensitivity.linearization_batch(robot, smap.zeta)

    def spec(A):
        return np.linalg.norm(A, ord=2, axis=(-2, -1))

    values = {"position": spec(lin.M[:, :3]), "yaw": spec(lin.M[:, 3:]),
              "position_tilt": spec(lin.N[:, :3]), "yaw_tilt": spec(lin.N[:, 3:])}  # fmt: skip
    return report_ranges(smap, values)


def centre_accuracies(robot):
    eq = statics.inverse_geometrico_static(robot, [0.0, 0.0, -1.0, 0.0])
    if not eq.converged:
        raise RuntimeError("centre equilibrium did not converge")
    rows = []
    for bound in THESIS_LENGTH_BOUNDS:
        kw = {"measurement_bound": bound, "tilt_bound": THESIS_TILT_BOUND}
        pos, yaw = sensitivity.max_errors(robot, eq.zeta, **kw)
        pos_x, yaw_x = sensitivity.max_errors(robot, eq.zeta, combined="exact", **kw)
        rows.append({"dl_max_mm": bound * 1e3, "position_mm": pos * 1e3, "yaw_deg": np.degrees(yaw),
                     "position_exact_mm": pos_x * 1e3, "yaw_exact_deg": np.degrees(yaw_x),
                     "thesis_position_mm": THESIS_CENTRE[bound][0],
                     "thesis_yaw_deg": THESIS_CENTRE[bound][1]})  # fmt: skip
    return eq.zeta, rows


def markdown(results, centre_rows) -> str:
    units = {"position": "mm/mm", "yaw": "deg/mm", "position_tilt": "mm/deg", "yaw_tilt": "deg/deg"}
    head = "| index | unit | thesis | " + " | ".join(results) + " |"
    lines = [head, "|" + "---|" * (3 + len(results))]
    for name in FIELDS:
        fmt = ".3f" if name == "yaw_tilt" else ".2f"
        cells = [f"{r[name][0]:{fmt}} - {r[name][1]:{fmt}}" for r in results.values()]
        t = THESIS[name]
        lines.append(
            f"| {name} | {units[name]} | {t[0]:.2f} - {t[1]:.2f} | " + " | ".join(cells) + " |"
        )
    lines += ["", "| dl_max [mm] | position [mm] (Eq. 4.46) | exact joint max [mm] | yaw [deg] "
              "(Eq. 4.47 = exact) | thesis |", "|---|---|---|---|---|"]  # fmt: skip
    for r in centre_rows:
        lines.append(
            f"| {r['dl_max_mm']:.0f} | {r['position_mm']:.1f} | {r['position_exact_mm']:.1f} | "
            f"{r['yaw_deg']:.1f} | ~{r['thesis_position_mm']:.0f} mm / "
            f"~{r['thesis_yaw_deg']:.0f} deg |"
        )
    return "\n".join(lines) + "\n"


def main() -> int:
    FIGURES.mkdir(parents=True, exist_ok=True)
    robot = cdpr_pin.thesis_robot()
    results, meta, maps = {}, {}, {}
    for name, (box, shape) in REGIONS.items():
        grid, ws = workspace(robot, box, shape)
        smap = sensitivity.sensitivity_map(robot, ws)
        maps[name] = smap
        lo, hi = grid.min(axis=0), grid.max(axis=0)
        counts = [len(np.unique(c)) for c in grid.T]
        meta[name] = {"box_low": lo, "box_high": hi, "shape": counts,
                      "feasible": int(ws.feasible.sum()), "grid_points": len(grid)}  # fmt: skip
        results[f"{name} (feasible)"] = report_ranges(smap)
        if name == "large":
            slack_ok = statics.static_workspace(robot, grid, tension_limits=(0.0, np.inf))
            results["large, tau > 0"] = report_ranges(sensitivity.sensitivity_map(robot, slack_ok))
            everything = sensitivity.sensitivity_map(robot, ws.zeta[ws.converged])
            results["large (all converged equilibria)"] = report_ranges(everything)
        if name == "default":
            results["default, spectral norm"] = spectral_ranges(robot, smap)
            zeta0 = ws.zeta[ws.feasible].copy()
            zeta0[:, 3:5] = 0.0
            results["default, roll = pitch = 0"] = report_ranges(
                sensitivity.sensitivity_map(robot, zeta0)
            )
    centre, centre_rows = centre_accuracies(robot)
    paths = thesis_figures(maps["default"], FIGURES)
    table = markdown(results, centre_rows)
    (FIGURES / "sensitivity_ranges.md").write_text(table)
    payload = {"regions": meta, "ranges": results, "centre_pose": centre, "centre": centre_rows,
               "figures": {k: str(p.name) for k, p in paths.items()}}  # fmt: skip
    from cdpr_pin.reporting import to_jsonable

    (FIGURES / "sensitivity_ranges.json").write_text(json.dumps(to_jsonable(payload), indent=2))
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
