"""Wrench-feasible workspace: the vectorized hyperplane test against one LP per pose and
wrench vertex (brute force) on coarse grids that cross the workspace boundary."""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest
from any_robots import load

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.statics import tensions as T
from cdpr_pin.statics import wrench_workspace as W


def grid_around_home(robot, span, angle, shape=(5, 5, 4, 2, 1, 2)):
    h = robot.home_pose
    half = np.r_[span, angle, angle, angle]
    box = np.column_stack([h - half, h + half])
    return W.pose_grid(box, shape)


CASES = [
    ("ipanema8", (1.8, 1.3, 0.9), 0.1, W.box_wrenches((20, 20, 20), (0, 0, 2)), (1.0, 720.0)),
    ("ipanema8", (1.8, 1.3, 0.9), 0.05, None, (1.0, np.inf)),
    ("robocrane6", (2.0, 2.0, 1.4), 0.3, W.box_wrenches((1, 1, 1), (0.2, 0, 0)), None),
]


@pytest.mark.parametrize(("name", "span", "angle", "wrenches", "limits"), CASES)
def test_hyperplane_test_equals_brute_force(name, span, angle, wrenches, limits):
    robot = load(name)
    grid = grid_around_home(robot, span, angle)  # 400 poses
    ws = W.wrench_feasible(robot, grid, wrenches, limits)
    brute = W.wrench_feasible_bruteforce(robot, grid, wrenches, limits)
    assert 0 < brute.sum() < len(grid)  # the grid crosses the boundary
    np.testing.assert_array_equal(ws.feasible, brute)
    assert np.all(ws.margin[ws.feasible] >= -1e-6) and np.all(ws.margin[~ws.feasible] < 1e-6)
    assert len(ws) == len(grid) and ws.feasible_points().shape == (brute.sum(), 6)


def test_without_the_weight_and_with_a_length_scale():
    robot = load("ipanema8")
    grid = grid_around_home(robot, (1.8, 1.3, 0.9), 0.1)
    V = W.box_wrenches((50, 50, 50), (5, 5, 5))
    ws = W.wrench_feasible(robot, grid, V, (1.0, 720.0), include_weight=False, length_scale=0.1)
    brute = W.wrench_feasible_bruteforce(robot, grid, V, (1.0, 720.0), include_weight=False)
    np.testing.assert_array_equal(ws.feasible, brute)


def test_facet_normals_are_orthogonal_to_their_columns(rng):
    robot = load("ipanema8")
    zetas = robot.home_pose + rng.uniform(-0.3, 0.3, (3, 6))
    A = T.structure_matrix(robot, zetas)
    c = W.facet_normals(A)
    for k, S in enumerate(combinations(range(8), 5)):
        dots = np.einsum("Ni,Nij->Nj", c[:, k], A[:, :, list(S)])
        np.testing.assert_allclose(dots, 0.0, atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(c[:, k], axis=-1), 1.0)


def test_margin_shrinks_with_the_wrench_set():
    robot = load("ipanema8")
    small = W.wrench_feasible(robot, robot.home_pose, W.box_wrenches((5, 5, 5)), (1.0, 720.0))
    big = W.wrench_feasible(robot, robot.home_pose, W.box_wrenches((50, 50, 50)), (1.0, 720.0))
    assert small.feasible[0] and big.feasible[0]
    assert 0 < big.margin[0] < small.margin[0]


def test_chunks_and_progress(monkeypatch):
    robot = load("robocrane6")
    grid = grid_around_home(robot, (2.0, 2.0, 1.4), 0.3)
    whole = W.wrench_feasible(robot, grid)
    monkeypatch.setattr(W, "CHUNK", 64)
    calls = []
    chunked = W.wrench_feasible(robot, grid, progress=lambda done, total: calls.append(done))
    np.testing.assert_array_equal(whole.feasible, chunked.feasible)
    np.testing.assert_allclose(whole.margin, chunked.margin)
    assert calls[-1] == len(grid) and len(calls) == -(-len(grid) // 64)


def test_default_box_and_grid():
    robot = load("ipanema8")
    box = W.default_pose_box(robot)
    assert np.all(box[:, 0] <= robot.home_pose) and np.all(robot.home_pose <= box[:, 1])
    np.testing.assert_allclose(box[3:], 0.0)  # orientation fixed at home
    ws = W.wrench_feasible_workspace(robot, tension_limits=(1.0, 720.0))
    assert len(ws) == 9**3 and ws.feasible.any()
    np.testing.assert_array_equal(ws.zeta, W.pose_grid(box, (9, 9, 9, 1, 1, 1)))
    same = W.wrench_feasible(robot, ws.zeta, None, (1.0, 720.0))
    np.testing.assert_array_equal(ws.feasible, same.feasible)


def test_bad_input():
    with pytest.raises(ConfigurationError, match="static workspace"):
        robot = load("grab3")
        W.wrench_feasible(robot, robot.home_pose)
    robot = load("robocrane6")
    with pytest.raises(ConfigurationError):
        W.wrench_feasible(robot, robot.home_pose, np.zeros((2, 5)))
    with pytest.raises(ConfigurationError):
        W.wrench_feasible(robot, robot.home_pose, length_scale=0.0)
    with pytest.raises(ConfigurationError):
        W.box_wrenches((1, 1, -1))
    with pytest.raises(ConfigurationError):
        W.pose_grid(np.zeros((6, 2)), (1, 1, 1))
    assert W.box_wrenches().shape == (1, 6)
    assert W.box_wrenches((1, 0, 2), (0, 0, 3)).shape == (8, 6)
    assert W.box_wrenches((1, 1, 1), (1, 1, 1)).shape == (64, 6)
