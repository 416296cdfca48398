"""Figures of the static workspace, and the grid shapes they are drawn on.

:func:`workspace_figure` draws the minimum cable tension (and, optionally, the lowest natural
frequency) on horizontal sections z = const of a workspace grid, infeasible points blank;
the CLI (``cdpr workspace --plot``), the demo and ``analysis/plot_workspace_thesis.py`` use it.
:func:`shape_through` picks grid counts whose planes pass through a pose (the home pose by
default), so that figure sections and slices show the plane of the home pose (y = 0,
z = -1 m for the thesis robot) and not a plane 30 mm beside it. Uses matplotlib's object API
with the Agg canvas (no pyplot, no display needed).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import ConfigurationError

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.statics.workspace import Workspace


MM = 1000.0


def _on_grid(value: float, lo: float, hi: float, count: int) -> bool:
    step = (value - lo) / (hi - lo) * (count - 1)
    return abs(step - round(step)) < 1e-9 and 0 <= round(step) <= count - 1


def shape_through(
    robot: Robot,
    box: ArrayLike | None = None,
    shape: Sequence[int] | None = None,
    pose: ArrayLike | None = None,
    max_extra: int = 10,
) -> tuple:
    """Grid counts (n,) for ``workspace_grid(robot, box, counts)`` whose grid holds ``pose``.

    For every controlled coordinate with a count > 1 whose range contains the pose's value,
    the smallest count >= the requested one (at most ``max_extra`` more) whose grid plane
    passes through that value; other counts are kept. ``box``/``shape`` default to
    :func:`~cdpr_pin.statics.default_box` and the statics default counts, ``pose`` to
    ``robot.home_pose``. Thesis robot: (25, 20, 20, 1) -> (25, 21, 21, 1), planes x = 0,
    y = 0 and z = -1 m included.
    """
    from cdpr_pin.statics.workspace import default_box, default_shape

    box = default_box(robot) if box is None else np.asarray(box, dtype=float)
    shape = default_shape(robot, box) if shape is None else tuple(int(s) for s in shape)
    pose = robot.home_pose if pose is None else np.asarray(pose, dtype=float)
    out = []
    for (lo, hi), count, k in zip(box, shape, robot.controlled):
        value = float(pose[k])
        if count > 1 and lo < value < hi:
            count = next(
                (c for c in range(count, count + max_extra + 1) if _on_grid(value, lo, hi, c)),
                count,
            )
        out.append(count)
    return tuple(out)


def _nearest_level(values: Any, target: float) -> float:
    """The grid level of ``values`` nearest ``target``."""
    levels = np.unique(np.round(values, 9))
    return float(levels[np.argmin(np.abs(levels - target))])


def _default_levels(values: Any, home: float) -> np.ndarray:
    """Lowest grid level, the one nearest the home pose, highest."""
    levels = np.unique(np.round(values, 9))
    return np.unique([levels[0], _nearest_level(levels, home), levels[-1]])


def _section(points: NDArray[np.float64], values: Any, x: Any, y: Any) -> np.ndarray:
    """Values on the (x, y) grid of one section (NaN where no point or no value)."""
    grid = np.full((len(x), len(y)), np.nan)
    i = np.searchsorted(x, np.round(points[:, 0], 9))
    j = np.searchsorted(y, np.round(points[:, 1], 9))
    grid[i, j] = values
    return grid


def _lowest_frequencies(robot: Robot, ws: Workspace, mask: NDArray[np.bool_]) -> np.ndarray:
    from cdpr_pin.exceptions import CdprError
    from cdpr_pin.statics.vibrations import natural_frequencies

    out = np.full(len(ws), np.nan)
    for k in np.flatnonzero(mask & ws.feasible):
        try:
            out[k] = natural_frequencies(robot, ws.zeta[k])[0]
        except CdprError:
            pass
    return out


def workspace_figure(
    robot: Robot,
    ws: Workspace,
    path: str | Path,
    levels: Sequence[float] | None = None,
    frequency: bool = False,
    title: str | None = None,
) -> Path:
    """Minimum tension [N] (and lowest natural frequency [Hz]) on sections z = const.

    Parameters
    ----------
    robot : Robot
        The robot of ``ws``; x, y and z must be controlled coordinates.
    ws : Workspace
        From :func:`~cdpr_pin.statics.static_workspace` on a regular grid
        (:func:`~cdpr_pin.statics.workspace_grid`).
    path : path of the PNG to write.
    levels : z values [m] of the sections (grid planes nearest to them); default: lowest,
        nearest to the home pose, highest. Other controlled coordinates (e.g. yaw): the grid
        plane nearest to the home pose.
    frequency : bool
        Add a row with the lowest natural frequency (one eigenproblem per drawn point).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    controlled = list(robot.controlled)
    if not {0, 1, 2} <= set(controlled):
        raise ConfigurationError("workspace_figure needs x, y and z as controlled coordinates")
    if not np.any(ws.feasible):
        raise ConfigurationError("the workspace has no feasible point to plot")
    c = ws.controlled
    keep = np.ones(len(ws), bool)
    for col, k in enumerate(controlled):
        if k > 2:  # other controlled coordinates: the plane nearest the home pose
            keep &= np.abs(c[:, col] - _nearest_level(c[:, col], robot.home_pose[k])) < 1e-8
    xyz = c[:, [controlled.index(0), controlled.index(1), controlled.index(2)]]
    x, y = np.unique(np.round(xyz[:, 0], 9)), np.unique(np.round(xyz[:, 1], 9))
    if levels is None:
        zs = _default_levels(xyz[keep, 2], robot.home_pose[2])
    else:
        zs = np.unique([_nearest_level(xyz[keep, 2], z) for z in np.atleast_1d(levels)])
    tau_min = np.where(ws.feasible, ws.tensions.min(axis=1), np.nan)
    rows = [(tau_min, r"smallest tension $\tau_{\min}$ [N]", "viridis")]
    if frequency:
        drawn = keep & np.isin(np.round(xyz[:, 2], 9), zs)
        frequencies = _lowest_frequencies(robot, ws, drawn)
        rows.append((frequencies, "lowest frequency $f_1$ [Hz]", "plasma"))
    fig = Figure(figsize=(4.3 * len(zs) + 0.8, 3.1 * len(rows) + 0.5), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(rows), len(zs), sharex=True, sharey=True, squeeze=False)
    for r, (values, label, cmap) in enumerate(rows):
        finite = values[keep & np.isfinite(values)]
        vmin, vmax = (finite.min(), finite.max()) if finite.size else (0.0, 1.0)
        for j, z in enumerate(zs):
            on = keep & (np.abs(xyz[:, 2] - z) < 1e-8)
            grid = _section(xyz[on], values[on], x, y)
            ax = axes[r, j]
            image = ax.pcolormesh(x * MM, y * MM, grid.T, cmap=cmap, shading="auto",
                                  vmin=vmin, vmax=vmax)  # fmt: skip
            ax.set_title(f"$z$ = {z * MM:.0f} mm", fontsize=10)
            ax.set_aspect("equal")
            ax.set_xlabel("$x$ [mm]")
            if j == 0:
                ax.set_ylabel("$y$ [mm]")
        fig.colorbar(image, ax=list(axes[r]), label=label, shrink=0.9)
    lo, hi = ws.tension_limits
    high = r"$\infty$" if np.isinf(hi) else f"{hi:g}"
    fig.suptitle(
        title
        or f"Static workspace of '{robot.name}' (blank: not a stable equilibrium with every "
        f"tension in [{lo:g}, {high}] N)"
    )
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path
