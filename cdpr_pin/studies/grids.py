"""Pose grids of map studies, generated chunk by chunk (memory bounded by the chunk size).

The grid is that of :func:`cdpr_pin.statics.workspace_grid` (same axes, 'ij' order); a chunk
is the index range ``[start, stop)`` of its flattened points, built from the per-axis values
without forming the whole grid.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NoReturn

import numpy as np
from numpy.typing import NDArray

from cdpr_pin.studies.inputs import robot_from_param


def grid_box_shape(params: dict) -> tuple[NDArray[np.float64], tuple[int, ...]]:
    """(box (n, 2), shape) of a map task: its own, or the statics defaults for the robot."""
    from cdpr_pin.statics.workspace import default_box, default_shape

    robot = robot_from_param(params["robot"])
    box = default_box(robot) if params.get("box") is None else np.asarray(params["box"], float)
    if box.shape != (robot.n_cables, 2):
        raise_shape("box", f"shape ({robot.n_cables}, 2)", box.shape)
    if not np.isfinite(box).all() or (box[:, 1] < box[:, 0]).any():
        raise_shape("box", "finite [low, high] pairs with low <= high", box.tolist())
    shape = default_shape(robot, box) if params.get("shape") is None else params["shape"]
    shape = tuple(int(s) for s in shape)
    if len(shape) != robot.n_cables or min(shape) < 1:
        raise_shape("shape", f"{robot.n_cables} positive counts", shape)
    return box, shape


def raise_shape(name: str, expected: object, got: object) -> NoReturn:
    from cdpr_pin.exceptions import ConfigurationError

    raise ConfigurationError(f"{name}: expected {expected}, got {got}")


def grid_size(params: dict) -> int:
    return int(np.prod(grid_box_shape(params)[1]))


def grid_axes(box: NDArray[np.float64], shape: Sequence[int]) -> list[np.ndarray]:
    """Values of each controlled coordinate on the grid (as in ``workspace_grid``)."""
    return [np.linspace(lo, hi, s) if s > 1 else np.array([0.5 * (lo + hi)])
            for (lo, hi), s in zip(box, shape)]  # fmt: skip


def grid_chunk(params: dict) -> np.ndarray:
    """Controlled coordinates (stop - start, n) of the chunk's grid points."""
    box, shape = grid_box_shape(params)
    axes = grid_axes(box, shape)
    index = np.unravel_index(np.arange(params["start"], params["stop"]), shape)
    return np.stack([axis[i] for axis, i in zip(axes, index)], axis=1)
