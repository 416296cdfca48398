"""Analytic Jacobians of every calibration residual block against finite differences."""

import numpy as np
import pytest
from fd import directional, jacobian

import cdpr_pin
from cdpr_pin.calibration import METHODS, build, formulation_for, synthetic
from cdpr_pin.calibration.guess import initial_guess
from cdpr_pin.calibration.residuals import length_hessians
from cdpr_pin.calibration.solvers import schur_solve

ROBOTS = ("thesis", "offset")


@pytest.fixture(scope="module", params=ROBOTS)
def robot_and_log(request):
    robot = cdpr_pin.embedded_robot(request.param)
    log, _truth = synthetic.make_log(
        robot,
        [(0, 0, 0), (0.15, 0.05, -0.1)],
        seed=3,
        n_samples=24,
        swivel="absolute",
        amplitude=np.radians(3.0),
    )
    return robot, log


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("velocity", [True, False])
def test_residual_jacobian_matches_finite_differences(robot_and_log, method, velocity):
    robot, log = robot_and_log
    form = formulation_for(method, log, velocity_equations=velocity)
    data, layout, res = build(robot, log, form)
    rng = np.random.default_rng(0)
    x = initial_guess(robot, data, layout, form) + 1e-3 * rng.normal(size=layout.size)
    J = res.jacobian(x).toarray()
    J_fd = jacobian(res.evaluate, x, h=1e-7)
    assert J.shape == (res.n_rows, layout.size)
    # block by block, so that the small G_k entries are checked at their own scale
    n_ps = layout.n_samples * res.rows_per_sample
    blocks = [
        slice(0, n_ps),
        slice(n_ps, n_ps + res.n_velocity),
        slice(n_ps + res.n_velocity, None),
    ]
    for rows in blocks:
        if J[rows].size:
            scale = max(np.abs(J_fd[rows]).max(), 1e-12)
            assert np.abs(J[rows] - J_fd[rows]).max() <= 1e-6 * scale
    assert (res.n_velocity > 0) == velocity


def test_length_hessian_matches_finite_differences(robot_rpy, rng):
    poses = np.tile(robot_rpy.home_pose, (3, 1))
    poses += rng.uniform(-0.1, 0.1, poses.shape)
    ik, jac = robot_rpy.kinematics_batch(poses)
    hess = length_hessians(robot_rpy, poses, ik, jac)
    for j, e in enumerate(np.eye(6)):
        fd_j = directional(lambda z: robot_rpy.kinematics_batch(z)[1].lengths, poses, e, h=1e-6)
        np.testing.assert_allclose(hess[..., j], fd_j, atol=1e-7)


def test_velocity_residual_is_backward_difference(robot_and_log):
    robot, log = robot_and_log
    form = formulation_for("absolute_swivel", log)
    data, layout, res = build(robot, log, form)
    x = initial_guess(robot, data, layout, form)
    poses = x[: layout.n_pose_unknowns].reshape(-1, 6)
    r = res.evaluate(x)
    G = r[layout.n_samples * res.rows_per_sample :][: res.n_velocity] * res.velocity_sd
    J_l = robot.kinematics_batch(poses)[1].lengths
    seg0 = np.flatnonzero(data.segment_index == 0)
    dz = cdpr_pin.calibration.finite_differences.backward_derivative(
        poses[seg0], data.dt, form.order
    )
    expected = np.einsum("kic,kc->ki", J_l[seg0[form.order :]], dz)
    np.testing.assert_allclose(G[: expected.size].reshape(expected.shape), expected, atol=1e-9)


def test_schur_step_matches_dense_solve(robot_and_log):
    robot, log = robot_and_log
    form = formulation_for("ml_absolute", log)
    data, layout, res = build(robot, log, form)
    x = initial_guess(robot, data, layout, form)
    J = res.jacobian(x)
    g = J.T @ res.evaluate(x)
    dx, _ = schur_solve(J, -g, layout.n_pose_unknowns, damping=1e-3)
    H = (J.T @ J).toarray()
    H += 1e-3 * np.diag(np.diag(H) + 1e-12)
    np.testing.assert_allclose(dx, np.linalg.solve(H, -g), rtol=1e-6, atol=1e-10)
