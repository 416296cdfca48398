"""DK measurement model: lean closed forms vs Pinocchio and finite differences."""

import numpy as np
import pytest
from conftest import random_poses

import cdpr_pin
from cdpr_pin.dk.problem import DEFAULT_STD, DKProblem
from cdpr_pin.exceptions import ConfigurationError, SingularPoseError
from cdpr_pin.kinematics.fast import LeanKinematics
from cdpr_pin.kinematics.spatial import rotation_angle, rpy_matrix, wrap_angle


def test_lean_kinematics_equals_pinocchio(robot_rpy, rng):
    lean = LeanKinematics(robot_rpy)
    for zeta in random_poses(robot_rpy, rng, 20):
        l, sigma, J_l, J_s = lean.evaluate(zeta)
        ik, jac = robot_rpy.kinematics(zeta)
        np.testing.assert_allclose(l, ik.lengths, atol=1e-13)
        np.testing.assert_allclose(sigma, ik.swivel, atol=1e-13)
        np.testing.assert_allclose(J_l, jac.lengths, atol=1e-12)
        np.testing.assert_allclose(J_s, jac.swivel, atol=1e-12)


def test_lean_jacobians_match_finite_differences(robot_rpy, rng):
    lean, h = LeanKinematics(robot_rpy), 1e-6
    for zeta in random_poses(robot_rpy, rng, 5):
        _, _, J_l, J_s = lean.evaluate(zeta)
        for k in range(6):
            e = np.zeros(6)
            e[k] = h
            lp, sp, _, _ = lean.evaluate(zeta + e)
            lm, sm, _, _ = lean.evaluate(zeta - e)
            np.testing.assert_allclose(J_l[:, k], (lp - lm) / (2 * h), atol=1e-8)
            np.testing.assert_allclose(J_s[:, k], wrap_angle(sp - sm) / (2 * h), atol=1e-7)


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
    h = 1e-6
    for k in range(len(x)):
        e = np.zeros(len(x))
        e[k] = h
        fd = (problem.residual_jacobian(x + e)[1] - problem.residual_jacobian(x - e)[1]) / (2 * h)
        np.testing.assert_allclose(J[:, k], fd, rtol=1e-6, atol=1e-4)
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
    lean = LeanKinematics(robot_rpy)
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


def test_batch_rows_equal_reference_and_scalar_kernel(robot_rpy, rng):
    """dk.kernel.BatchRows (component-wise batch) against the reference cable model and the
    scalar kernel: lengths, swivel angles and all six Jacobian columns."""
    from cdpr_pin.dk.kernel import BatchRows

    poses = random_poses(robot_rpy, rng, 12)
    L, S, JL, JS, singular = BatchRows(robot_rpy).evaluate(poses, True, True, True)
    ik, jac = robot_rpy.kinematics_batch(poses)
    assert not singular.any()
    np.testing.assert_allclose(L, ik.lengths, atol=1e-13)
    np.testing.assert_allclose(S, ik.swivel, atol=1e-13)
    np.testing.assert_allclose(JL, jac.lengths, atol=1e-12)
    np.testing.assert_allclose(JS, jac.swivel, atol=1e-12)
    lean = LeanKinematics(robot_rpy)
    _, _, JL0, _ = lean.evaluate(poses[0])
    cols = (0, 1, 2, 5)
    _, _, JLc, _, _ = BatchRows(robot_rpy).evaluate(poses[:1], True, False, True, cols)
    np.testing.assert_allclose(JLc[0], JL0[:, cols], atol=1e-12)
