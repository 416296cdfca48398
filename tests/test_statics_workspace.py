"""Static workspace: batch equals the per-point solver, grid/box helpers, the CLI."""

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.statics import (
    DEFAULT_TENSION_LIMITS,
    default_box,
    inverse_geometrico_static,
    resolve_tension_limits,
    static_workspace,
    workspace_grid,
)

BOXES = {
    "thesis": [[-1.0, 1.0], [-0.6, 0.6], [-1.5, -0.5], [0.0, 0.0]],
    "offset": [[-0.6, 0.6], [-0.4, 0.4], [-1.2, -0.6], [0.02, 0.05]],
}


@pytest.fixture(scope="module", params=["thesis", "offset"])
def robot(request):
    return cdpr_pin.embedded_robot(request.param)


def test_default_box_and_grid_of_the_thesis_robot():
    robot = cdpr_pin.thesis_robot()
    assert np.allclose(default_box(robot), BOXES["thesis"])
    grid = workspace_grid(robot)
    assert grid.shape == (10_000, 4)
    assert np.allclose(grid.min(axis=0), [-1, -0.6, -1.5, 0]) and np.allclose(
        grid.max(axis=0), [1, 0.6, -0.5, 0]
    )
    assert resolve_tension_limits(robot) == DEFAULT_TENSION_LIMITS


def test_default_box_uses_natural_yaw_when_yaw_0_is_infeasible():
    robot = cdpr_pin.embedded_robot("offset")
    box = default_box(robot)
    assert box[3, 0] == box[3, 1] and 0.02 <= box[3, 0] <= 0.045
    assert not inverse_geometrico_static(robot, [*box[:3].mean(axis=1), 0.0]).feasible
    assert inverse_geometrico_static(robot, box.mean(axis=1)).feasible


def test_grid_validation(robot):
    with pytest.raises(ConfigurationError):
        workspace_grid(robot, box=[[0, 1]] * 3)
    with pytest.raises(ConfigurationError):
        workspace_grid(robot, box=[[1, 0]] * 4)
    with pytest.raises(ConfigurationError):
        workspace_grid(robot, shape=(2, 2, 0, 1))
    grid = workspace_grid(robot, shape=(2, 2, 2, 1))
    grid[3, 1] = np.nan
    with pytest.raises(ConfigurationError):
        static_workspace(robot, grid)


def test_batch_equals_per_point_solver(robot):
    grid = workspace_grid(robot, BOXES[robot.name], (3, 3, 3, 2))
    ws = static_workspace(robot, grid)
    assert len(ws) == len(grid) and ws.zeta.shape == (len(grid), 6)
    assert ws.feasible.any()
    single = [inverse_geometrico_static(robot, g) for g in grid]
    for k, eq in enumerate(single):
        if not (eq.converged and ws.converged[k]):
            continue  # a point solved only by continuation from a neighbour
        assert np.allclose(ws.zeta[k], eq.zeta, atol=1e-8)
        assert np.allclose(ws.tensions[k], eq.tensions, atol=1e-6)
        assert ws.stable[k] == eq.stable and ws.feasible[k] == eq.feasible
    assert ws.converged.sum() >= sum(eq.converged for eq in single)
    assert np.all(ws.residual[ws.converged] < 1e-8)
    pts = ws.feasible_points()
    assert pts.shape == (ws.feasible.sum(), 6)
    sub = ws.subset(ws.feasible)
    assert sub.feasible.all() and np.all(sub.tensions >= ws.tension_limits[0])


def test_feasibility_follows_tension_limits():
    robot = cdpr_pin.thesis_robot()
    grid = workspace_grid(robot, shape=(5, 4, 4, 1))
    loose = static_workspace(robot, grid, tension_limits=(0.0, np.inf))
    strict = static_workspace(robot, grid, tension_limits=(2.0, 12.0))
    assert strict.feasible.sum() < loose.feasible.sum()
    expected = (
        loose.converged
        & loose.stable
        & np.all((loose.tensions >= 2.0) & (loose.tensions <= 12.0), axis=1)
    )
    assert np.array_equal(strict.feasible, expected)


def test_far_points_are_infeasible():
    robot = cdpr_pin.thesis_robot()
    ws = static_workspace(robot, [[3.0, 0.0, -0.5, 0.0], [0.0, 0.0, -1.0, 0.0]])
    assert list(ws.feasible) == [False, True]


def test_progress_is_reported():
    robot = cdpr_pin.thesis_robot()
    calls = []
    static_workspace(robot, workspace_grid(robot, shape=(4, 3, 3, 1)), chunk=10,
                     progress=lambda done, total, label: calls.append((done, total)))  # fmt: skip
    assert calls[-1] == (36, 36) and len(calls) == 4


def test_random_equilibria_are_taut_equilibria_inside_the_box():
    from cdpr_pin import statics

    robot = cdpr_pin.thesis_robot()
    poses = statics.random_equilibria(robot, 5, np.random.default_rng(0), yaw_spread=0.2)
    box = statics.default_box(robot)
    ctrl = poses[:, list(robot.controlled)]
    assert np.all(ctrl[:, :3] >= box[:3, 0]) and np.all(ctrl[:, :3] <= box[:3, 1])  # x, y, z
    assert np.all(np.abs(ctrl[:, 3] - box[3].mean()) <= 0.2)  # yaw within the spread
    for zeta in poses:
        eq = statics.inverse_geometrico_static(robot, zeta[list(robot.controlled)])
        np.testing.assert_allclose(eq.zeta, zeta, atol=1e-9)
        assert np.all(eq.tensions > 0)
    with pytest.raises(ConfigurationError):
        statics.random_equilibria(robot, 2, np.random.default_rng(0), max_tries=1)
