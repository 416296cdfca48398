"""Figures of sensitivity maps (thesis Figs. 4.1-4.5): 3-D scatter and a vertical slice.

Each figure has one row per plotted field: left a 3-D scatter of every mapped point, right
the x-z slice through the grid plane nearest to y = y_centre, both on one colour scale with a
colour bar in report units (mm/mm, deg/mm, mm/deg, deg/deg, mm, deg). Uses matplotlib's
object API with the Agg canvas (no pyplot, no display needed).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.sensitivity.maps import SensitivityMap
from cdpr_pin.sensitivity.units import MM, label, to_report

THESIS_LENGTH_BOUNDS = (0.020, 0.015, 0.010)  # d l_max of Figs. 4.3, 4.4, 4.5 [m]
THESIS_TILT_BOUND = np.radians(0.2)  # d zeta_f,max [rad]
AXIS_LABELS = ("$x$ [m]", "$y$ [m]", "$z$ [m]")


def slice_mask(
    points: NDArray[np.float64], axis: int = 1, value: float | None = None
) -> np.ndarray:
    """Points on the grid plane ``points[:, axis] = v`` with v the grid value nearest ``value``
    (default: the middle of the range)."""
    coords = points[:, axis]
    levels = np.unique(np.round(coords, 9))
    target = 0.5 * (levels.min() + levels.max()) if value is None else value
    level = levels[np.argmin(np.abs(levels - target))]
    return np.abs(coords - level) < 1e-8


def scatter3d(
    ax3: Any,
    points: NDArray[np.float64],
    values: NDArray[np.float64],
    norm: Any,
    cmap: str = "viridis",
    size: float = 3,
) -> Any:
    """3-D scatter of points (N, 3) [m] with readable axes: 4 ticks per axis, the tick labels
    pushed off the axis and the axis labels beyond them (no overlap)."""
    from matplotlib.ticker import MaxNLocator

    art = ax3.scatter(*points.T, c=values, norm=norm, s=size, cmap=cmap, depthshade=False)
    for axis, text, pad in zip((ax3.xaxis, ax3.yaxis, ax3.zaxis), AXIS_LABELS, (6, 6, 14)):
        axis.set_major_locator(MaxNLocator(4))
        axis.set_rotate_label(False)  # horizontal labels: their box is their text
        axis.set_label_text(text)
        axis.labelpad = pad
    ax3.tick_params(axis="both", labelsize=8, pad=0)
    ax3.tick_params(axis="z", pad=4)
    ax3.set_box_aspect(None, zoom=0.78)
    return art


def _row(fig: Any, gs_row: Any, smap: SensitivityMap, field: str, title: str) -> None:
    from matplotlib.colors import Normalize

    ok = ~smap.singular
    pts = smap.points[ok]
    vals = to_report(smap.measured, field, smap.values(field)[ok])
    norm = Normalize(float(np.min(vals)), float(np.max(vals)))
    ax3 = fig.add_subplot(gs_row[0], projection="3d")
    art = scatter3d(ax3, pts, vals, norm)
    ax3.set_title(title, fontsize=10)
    ax2 = fig.add_subplot(gs_row[1])
    on = slice_mask(pts)
    y_level = pts[on, 1][0]
    if np.unique(pts[on, 0]).size > 1 and np.unique(pts[on, 2]).size > 1 and on.sum() >= 3:
        ax2.tricontourf(pts[on, 0], pts[on, 2], vals[on], levels=16, norm=norm, cmap="viridis")
    ax2.scatter(
        pts[on, 0], pts[on, 2], c=vals[on], norm=norm, s=6, cmap="viridis", edgecolors="none"
    )
    ax2.set_xlabel(AXIS_LABELS[0])
    ax2.set_ylabel(AXIS_LABELS[2])
    ax2.set_aspect("equal", adjustable="box")
    ax2.set_title(f"slice $y$ = {y_level * MM:.0f} mm", fontsize=10)
    fig.colorbar(art, ax=[ax3, ax2], label=label(smap.measured, field), shrink=0.9)


def plot_fields(
    smap: SensitivityMap,
    fields: Sequence[str],
    titles: Sequence[str],
    path: str | Path,
    suptitle: str = "",
) -> Path:
    """One row per field (3-D scatter + slice), written as PNG to ``path``."""
    path = Path(path)
    fields_figure(smap, fields, titles, suptitle).savefig(path, dpi=110)
    return path


def fields_figure(
    smap: SensitivityMap, fields: Sequence[str], titles: Sequence[str], suptitle: str = ""
) -> Any:
    """The matplotlib Figure of :func:`plot_fields` (Agg canvas attached)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if not np.any(~smap.singular):
        raise ConfigurationError("the map has no regular point to plot")
    fig = Figure(figsize=(12.0, 4.4 * len(fields)), layout="constrained")
    FigureCanvasAgg(fig)
    fig.get_layout_engine().set(wspace=0.08)  # type: ignore[call-arg, union-attr]
    grid = fig.add_gridspec(len(fields), 2, width_ratios=(1.15, 1.0))
    for k, (field, title) in enumerate(zip(fields, titles)):
        _row(fig, grid[k, :].subgridspec(1, 2), smap, field, title)
    if suptitle:
        fig.suptitle(suptitle)
    return fig


def sensitivity_figures(
    smap: SensitivityMap, out_dir: str | Path, names: Sequence[str] | None = None
) -> dict[str, Path]:
    """Indices to the measured variables and to the measured angles (Figs. 4.1, 4.2 for
    lengths); no angle figure (no ``"tilt"`` entry) when no angle is measured (n >= 6).

    ``names``: file names ``(measured, tilt)``; default ``sensitivity_<measured>[_roll_pitch]``.
    """
    out = Path(out_dir)
    m = smap.measured
    names = names or (f"sensitivity_{m}.png", f"sensitivity_{m}_roll_pitch.png")
    what = "cable-length" if smap.measured == "lengths" else "swivel-angle"
    rotation = "yaw sensitivity" if 5 not in smap.measured_angles else "(yaw measured)"
    if not smap.measured_angles:
        rotation = "orientation sensitivity"
    figures = {
        "measured": plot_fields(
            smap,
            ("position", "yaw"),
            ("point-displacement sensitivity", rotation),
            out / names[0],
            f"Sensitivities to errors in {what} measurements",
        )
    }
    if smap.measured_angles:
        angles = "-and-".join(("roll", "pitch", "yaw")[i - 3] for i in smap.measured_angles)
        figures["tilt"] = plot_fields(
            smap,
            ("position_tilt", "yaw_tilt"),
            ("point-displacement sensitivity", rotation),
            out / names[1],
            f"Sensitivities to errors in {angles} measurements ({smap.measured} measured)",
        )
    return figures


def accuracy_title(smap: SensitivityMap) -> str:
    """Figure title naming the error bounds in mathtext, e.g. "... $dl_{max}$ = 20 mm ..."."""
    lengths = smap.measured == "lengths"
    bound = smap.measurement_bound * (MM if lengths else 180 / np.pi)
    symbol = "l" if lengths else r"\sigma"
    return (
        rf"Accuracies for $\mathrm{{d}}{symbol}_{{\max}}$ = {bound:g} {'mm' if lengths else 'deg'}"
        rf" and $\mathrm{{d}}\zeta_{{f,\max}}$ = {np.degrees(smap.tilt_bound):g} deg"
    )


def accuracy_figure(smap: SensitivityMap, path: str | Path) -> Path:
    """Position and yaw accuracy bounds of the map (Eqs. 4.46-4.47; Figs. 4.3-4.5)."""
    return plot_fields(
        smap,
        ("position_error", "yaw_error"),
        ("point-displacement accuracy", "yaw accuracy"),
        path,
        accuracy_title(smap),
    )


def thesis_figures(
    smap: SensitivityMap,
    out_dir: str | Path,
    length_bounds: Sequence[float] = THESIS_LENGTH_BOUNDS,
    tilt_bound: float = THESIS_TILT_BOUND,
) -> dict[str, Path]:
    """Figures 4.1-4.5 of the thesis from a lengths map: ``{"4.1": path, ...}``."""
    if smap.measured != "lengths":
        raise ConfigurationError("Figures 4.1-4.5 are for measured cable lengths")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = sensitivity_figures(
        smap, out, ("fig4_1_sensitivity_lengths.png", "fig4_2_sensitivity_roll_pitch.png")
    )
    paths = {"4.1": figs["measured"], "4.2": figs["tilt"]}
    for number, bound in zip(("4.3", "4.4", "4.5"), length_bounds):
        name = f"fig{number.replace('.', '_')}_accuracy_{bound * MM:g}mm.png"
        paths[number] = accuracy_figure(smap.with_bounds(bound, tilt_bound), out / name)
    return paths
