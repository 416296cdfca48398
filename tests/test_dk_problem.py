"""DK measurement model: the robot's scalar kernel and the vectorized reference rows vs
Pinocchio and finite differences."""

import numpy as np
import pytest
from conftest import random_poses
from fd import jacobian

import cdpr_pin
from cdpr_pin.dk.problem import DEFAULT_STD, DKProblem
from cdpr_pin.exceptions import ConfigurationError, SingularPoseError
from cdpr_pin.kinematics import closed_forms
from cdpr_pin.kinematics.orientation import get as get_orientation
from cdpr_pin.kinematics.spatial import rotation_angle, rpy_matrix, wrap_angle


def test_lean_kinematics_equals_pinocchio(robot_rpy, rng):
    lean = robot_rpy.fast_kinematics
    for zeta in random_poses(robot_rpy, rng, 20):
        l, sigma, J_l, J_s = lean.evaluate(zeta)
        ik, jac = robot_rpy.kinematics(zeta)
        np.testing.assert_allclose(l, ik.lengths, atol=1e-13)
        np.testing.assert_allclose(sigma, ik.swivel, atol=1e-13)
        np.testing.assert_allclose(J_l, jac.lengths, atol=1e-12)
        np.testing.assert_allclose(J_s, jac.swivel, atol=1e-12)


def test_lean_jacobians_match_finite_differences(robot_rpy, rng):
    lean = robot_rpy.fast_kinematics
    for zeta in random_poses(robot_rpy, rng, 5):
        _, _, J_l, J_s = lean.evaluate(zeta)
        fd_l = jacobian(lambda z: lean.evaluate(z)[0], zeta)
        fd_s = jacobian(lambda z: lean.evaluate(z)[1], zeta, wrap=True)
        np.testing.assert_allclose(J_l, fd_l, atol=1e-8)
        np.testing.assert_allclose(J_s, fd_s, atol=1e-7)


def test_rpy_matrix_and_rotation_angle():
    rpy = cdpr_pin.kinematics.orientation.get("rpy")
    eps = np.array([0.3, -0.2, 2.5])
    np.testing.assert_allclose(rpy_matrix(eps), rpy.matrix(eps), atol=1e-15)
    R = rpy_matrix(eps)
    for angle in (1e-9, 0.3, 3.0):
        axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
        import pinocchio as pin

        assert rotation_angle(R, R @ pin.exp3(angle * axis)) == pytest.approx(angle, rel=1e-9)


def test_wrap_angle_range():
    a = np.array([-np.pi, np.pi, 3 * np.pi, -3 * np.pi + 1e-3, 0.1, 7.0])
    w = wrap_angle(a)
    assert np.all((w > -np.pi) & (w <= np.pi))
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)


@pytest.mark.parametrize("mode", ["fixed", "weighted"])
def test_weighted_jacobian_matches_finite_differences(robot_rpy, rng, mode):
    zeta = random_poses(robot_rpy, rng, 1)[0]
    ik = robot_rpy.inverse_kinematics(zeta + 0.01)  # measurements of another pose: r != 0
    problem = DKProblem(robot_rpy, ik.lengths, ik.swivel, zeta[3:5] + 0.02, None, mode)
    x = problem.unknowns_of(zeta)
    J = problem.residual_jacobian(x)[2]
    fd = jacobian(lambda y: problem.residual_jacobian(y)[1], x)
    np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-4)
    assert J.shape == (8 if mode == "fixed" else 10, 4 if mode == "fixed" else 6)


def test_residual_blocks_and_weights(robot_rpy):
    zeta = robot_rpy.home_pose
    ik = robot_rpy.inverse_kinematics(zeta)
    problem = DKProblem(
        robot_rpy,
        ik.lengths + 1e-3,
        ik.swivel + 2 * np.pi,
        [0.0, 0.0],
        weights={"lengths": 1e-3, "swivel": [1e-2] * 4},
    )
    r, rw, _ = problem.residual_jacobian(problem.unknowns_of(zeta))
    blocks = problem.split(r)
    assert list(blocks) == ["lengths", "swivel"] and problem.sensors[-1] == "roll_pitch"
    np.testing.assert_allclose(blocks["lengths"], -1e-3, atol=1e-15)
    np.testing.assert_allclose(blocks["swivel"], 0.0, atol=1e-12)  # wrapped, not -2 pi
    np.testing.assert_allclose(problem.split(rw)["lengths"], -1.0, atol=1e-12)
    assert problem.std["swivel"][0] == 1e-2
    assert DEFAULT_STD["roll_pitch"] == pytest.approx(np.radians(0.2))


def test_bad_inputs_raise_configuration_errors(robot_rpy):
    ik = robot_rpy.inverse_kinematics(robot_rpy.home_pose)
    with pytest.raises(ConfigurationError, match="measurement equations"):
        DKProblem(robot_rpy, lengths=ik.lengths)  # 4 equations, 6 unknowns
    with pytest.raises(ConfigurationError, match="shape"):
        DKProblem(robot_rpy, lengths=ik.lengths[:3], roll_pitch=[0, 0])
    with pytest.raises(ConfigurationError, match="NaN"):
        DKProblem(robot_rpy, lengths=[np.nan, 1, 1, 1], roll_pitch=[0, 0])
    with pytest.raises(ConfigurationError, match="unknown sensors"):
        DKProblem(robot_rpy, lengths=ik.lengths, roll_pitch=[0, 0], weights={"length": 1})
    with pytest.raises(ConfigurationError, match="> 0"):
        DKProblem(robot_rpy, lengths=ik.lengths, roll_pitch=[0, 0], weights={"lengths": 0})
    with pytest.raises(ConfigurationError, match="roll_pitch_mode"):
        DKProblem(robot_rpy, lengths=ik.lengths, roll_pitch=[0, 0], roll_pitch_mode="soft")


def test_anchor_on_swivel_axis_is_singular(robot_rpy):
    lean = robot_rpy.fast_kinematics
    pul = robot_rpy.pulleys
    zeta = np.zeros(6)
    zeta[:3] = pul.p_WD[0] - robot_rpy.p_PA[0] + 0.3 * pul.R_WD[0][:, 2]  # A_0 on z_0
    with pytest.raises(SingularPoseError):
        lean.evaluate(zeta)


def test_weighted_residual_only_equals_full_evaluation(robot_rpy, rng):
    for zeta in random_poses(robot_rpy, rng, 3):
        ik = robot_rpy.inverse_kinematics(zeta + 0.01)
        for mode in ("fixed", "weighted"):
            problem = DKProblem(robot_rpy, ik.lengths, ik.swivel, zeta[3:5], None, mode)
            x = problem.unknowns_of(zeta)
            np.testing.assert_allclose(
                problem.weighted_residual(x), problem.residual_jacobian(x)[1], atol=1e-12
            )


def test_rpy_pose_rows_equal_the_reference_and_the_scalar_kernel(any_robot, rng):
    """The DK batch's rows, closed_forms.pose_rows in RPY angles (the vectorized reference),
    against the robot's own reference batch (its parametrization, rows times D), the scalar
    kernel (RPY rows) and finite differences: lengths, swivel angles, selected columns."""
    rpy = get_orientation("rpy")
    poses = random_poses(any_robot, rng, 12)
    Z = np.concatenate(
        [poses[:, :3], rpy.from_matrix(any_robot.orientation.matrix(poses[:, 3:]))], 1
    )
    pul = any_robot.pulleys
    pulleys = (pul.p_WD, pul.R_WD, pul.radius)
    g, *_, J = closed_forms.pose_rows(Z, any_robot.p_PA, pulleys, rpy, True, ("lengths", "swivel"))
    ik, jac = any_robot.kinematics_batch(poses)
    np.testing.assert_allclose(g.lengths, ik.lengths, atol=1e-13)
    np.testing.assert_allclose(g.swivel, ik.swivel, atol=1e-13)
    # same twist rows: J_rpy D_rpy^-1 = J_robot D_robot^-1
    lead, H = rpy.H(Z[:, 3:]), any_robot.orientation.H(poses[:, 3:])
    JL = np.moveaxis(J["lengths"], 0, -1)
    np.testing.assert_allclose(JL[..., :3], jac.lengths[..., :3], atol=1e-12)
    np.testing.assert_allclose(
        np.linalg.solve(np.swapaxes(lead, 1, 2), np.swapaxes(JL[..., 3:], 1, 2)),
        np.linalg.solve(np.swapaxes(H, 1, 2), np.swapaxes(jac.lengths[..., 3:], 1, 2)),
        atol=1e-11,
    )
    lean = any_robot.fast_kinematics
    cols = (0, 1, 2, 5)
    _, *_, Jc = closed_forms.pose_rows(Z[:1], any_robot.p_PA, pulleys, rpy, True,
                                        ("lengths", "swivel"), True, cols)  # fmt: skip
    _, _, JL0, JS0 = lean.evaluate(Z[0])
    np.testing.assert_allclose(Jc["lengths"][:, 0].T, JL0[:, cols], atol=1e-12)
    np.testing.assert_allclose(Jc["swivel"][:, 0].T, JS0[:, cols], atol=1e-12)

    def swivel(z):
        return closed_forms.pose_rows(z[None], any_robot.p_PA, pulleys, rpy, True, ())[0].swivel[0]

    fd = jacobian(swivel, Z[1], wrap=True)
    np.testing.assert_allclose(np.moveaxis(J["swivel"], 0, -1)[1], fd, atol=1e-7)


def test_singular_poses_of_the_batch_rows(robot_rpy):
    """Without checks the reference gives NaN/inf at a singular pose and cables.singular marks
    it (the batch then gives the sample an infinite cost)."""
    from cdpr_pin.kinematics import cables

    pul = robot_rpy.pulleys
    zeta = np.zeros((2, 6))
    zeta[0, :3] = pul.p_WD[0] - robot_rpy.p_PA[0] + 0.3 * pul.R_WD[0][:, 2]  # A_0 on z_0
    zeta[1] = robot_rpy.home_pose
    with np.errstate(divide="ignore", invalid="ignore"):
        g, *_ = closed_forms.pose_rows(zeta, robot_rpy.p_PA, (pul.p_WD, pul.R_WD, pul.radius),
                                       get_orientation("rpy"), False)  # fmt: skip
    mask = cables.singular(g, pul.radius)
    assert mask[0, 0] and not mask[1].any()
    with pytest.raises(SingularPoseError):
        closed_forms.pose_rows(zeta, robot_rpy.p_PA, (pul.p_WD, pul.R_WD, pul.radius),
                               get_orientation("rpy"), True)  # fmt: skip
