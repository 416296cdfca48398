"""Workspace figure (cdpr workspace --plot, the demo) and grids through the home pose."""

from __future__ import annotations

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin import statics
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.statics.figures import shape_through, workspace_figure


def test_thesis_default_grid_gets_the_home_planes():
    robot = cdpr_pin.thesis_robot()
    shape = shape_through(robot)
    assert shape == (25, 21, 21, 1)
    grid = statics.workspace_grid(robot, shape=shape)
    home = robot.home_pose[list(robot.controlled)]
    for k in range(3):
        assert np.min(np.abs(grid[:, k] - home[k])) < 1e-12, k
    assert np.any(np.all(np.abs(grid - home) < 1e-12, axis=1))  # the home point itself


def test_shape_through_keeps_counts_that_already_work_and_any_pose():
    robot = cdpr_pin.thesis_robot()
    box = np.array([[-1.0, 1.0], [-0.6, 0.6], [-1.5, -0.5], [0.0, 0.0]])
    assert shape_through(robot, box, (5, 7, 3, 1)) == (5, 7, 3, 1)
    pose = np.array([0.25, 0.0, -1.25, 0, 0, 0])  # x at 5/8 of the range: count 9, 17, ...
    shape = shape_through(robot, box, (6, 4, 4, 1), pose)
    assert shape == (9, 5, 5, 1)
    grid = statics.workspace_grid(robot, box, shape)
    for k in range(3):
        assert np.min(np.abs(grid[:, k] - pose[k])) < 1e-12
    outside = np.array([3.0, 0.0, -1.0, 0, 0, 0])  # not in the box: count unchanged
    assert shape_through(robot, box, (6, 5, 5, 1), outside)[0] == 6


@pytest.fixture(scope="module")
def small_workspace():
    robot = cdpr_pin.thesis_robot()
    ws = statics.static_workspace(robot, statics.workspace_grid(robot, shape=(9, 7, 5, 1)))
    return robot, ws


def test_workspace_figure_is_written(small_workspace, tmp_path):
    robot, ws = small_workspace
    path = workspace_figure(robot, ws, tmp_path / "ws.png", frequency=True)
    assert path.read_bytes().startswith(b"\x89PNG")
    levels = workspace_figure(robot, ws, tmp_path / "one.png", levels=[-1.0])
    assert levels.read_bytes().startswith(b"\x89PNG")


def test_workspace_figure_sections_show_the_feasible_points(small_workspace, tmp_path):
    from matplotlib.image import imread

    robot, ws = small_workspace
    path = workspace_figure(robot, ws, tmp_path / "ws.png", levels=[-1.0])
    image = imread(str(path))
    assert image.shape[1] > image.shape[0] > 100
    coloured = (np.ptp(image[..., :3], axis=-1) > 0.2).mean()  # viridis pixels, not grey
    assert coloured > 0.1


def test_workspace_figure_refuses_unsuitable_input(small_workspace, tmp_path):
    robot, ws = small_workspace
    with pytest.raises(ConfigurationError, match="no feasible point"):
        workspace_figure(robot, ws.subset(~ws.feasible), tmp_path / "x.png")
    two = cdpr_pin.load_robot(None, cdpr_pin.resources.robots_dir() / "thesis" / "pulleys.yaml",
                              controlled=["x", "y", "yaw", "roll"])  # fmt: skip
    with pytest.raises(ConfigurationError, match="x, y and z"):
        workspace_figure(two, ws, tmp_path / "x.png")
