"""Cable/pulley kinematics (thesis Ch. 2) against finite differences and Pinocchio."""

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_poses
from fd import directional, second_directional

from cdpr_pin.kinematics import cables, closed_forms, orientation

FIELDS = ("lengths", "swivel", "tangency")


def ik_values(robot, zeta):
    ik = robot.inverse_kinematics(zeta)
    return {f: getattr(ik, f) for f in FIELDS}


def trajectory(robot, rng):
    """A smooth pose curve zeta(t) = zeta0 + zd t + zdd t^2 / 2 and its derivatives at 0."""
    zeta = random_poses(robot, rng, 1)[0]
    zd = rng.normal(size=6) * [0.3, 0.3, 0.3, 0.5, 0.5, 0.5]
    zdd = rng.normal(size=6) * [0.5, 0.5, 0.5, 1.0, 1.0, 1.0]
    return zeta, zd, zdd


def test_first_order_matches_finite_differences(any_robot, rng):
    for _ in range(5):
        zeta, zd, _ = trajectory(any_robot, rng)
        jac = any_robot.jacobians(zeta)
        for f in FIELDS:
            value = lambda z, f=f: ik_values(any_robot, z)[f]  # noqa: E731
            fd = directional(value, zeta, zd, wrap=f != "lengths")
            np.testing.assert_allclose(getattr(jac, f) @ zd, fd, atol=1e-7, err_msg=f)


def test_second_order_matches_finite_differences(any_robot, rng):
    for _ in range(5):
        zeta, zd, zdd = trajectory(any_robot, rng)
        sd = any_robot.second_derivatives(zeta, zd, zdd)
        jac = any_robot.jacobians(zeta)
        for f in FIELDS:
            fd2 = second_directional(
                lambda z, f=f: ik_values(any_robot, z)[f],
                lambda t, zeta=zeta, zd=zd, zdd=zdd: zeta + zd * t + 0.5 * zdd * t**2,
            )
            np.testing.assert_allclose(getattr(sd, f), fd2, atol=2e-5, err_msg=f)
            np.testing.assert_allclose(getattr(sd, f + "_dot"), getattr(jac, f) @ zd, atol=1e-10)


def test_kinematic_jacobians_equal_thesis_closed_forms(robot_rpy, rng):
    """Xi rows of the kernel equal Eqs. (2.34), (2.41), (2.46) and Pinocchio's anchor
    Jacobians composed with the rate rows ``w / (u . varrho)``, ``n / |rho|``, ``t``."""
    plat = robot_rpy.platform
    for zeta in random_poses(robot_rpy, rng, 5):
        ik, jac = robot_rpy.kinematics(zeta)
        a_rel = ik.p_WA - zeta[:3]
        xs, xp, xl, _ = closed_forms.xi_vectors(ik.geometry, a_rel)
        np.testing.assert_allclose(jac.xi_swivel, xs, atol=1e-12)
        np.testing.assert_allclose(jac.xi_tangency, xp, atol=1e-12)
        np.testing.assert_allclose(jac.xi_lengths, xl, atol=1e-12)
        R = robot_rpy.orientation.matrix(zeta[3:])
        plat.update(robot_rpy.configuration(zeta))
        np.testing.assert_allclose(ik.p_WA, plat.anchor_positions(), atol=1e-14)
        np.testing.assert_allclose(ik.R_WP, R, atol=1e-15)
        g = ik.geometry
        rates = np.stack([g.w / g.varrho_u[:, None], g.n / g.rho_norm[:, None], g.t], axis=1)
        xi_pin = rates @ plat.anchor_jacobians(R)  # (n, 3, 6): sigma, psi, l
        np.testing.assert_allclose(jac.xi_swivel, xi_pin[:, 0], atol=1e-12)
        np.testing.assert_allclose(jac.xi_tangency, xi_pin[:, 1], atol=1e-12)
        np.testing.assert_allclose(jac.xi_lengths, xi_pin[:, 2], atol=1e-12)


def test_xi_prime_matrices_give_second_derivatives(robot_rpy, rng):
    """x_ddot = v^T xi' v + xi . v_dot with xi' of Eqs. (2.64), (2.72), (2.81, corrected)."""
    for _ in range(5):
        zeta, zd, zdd = trajectory(robot_rpy, rng)
        v, v_dot = robot_rpy.twist(zeta, zd, zdd)
        ik = robot_rpy.inverse_kinematics(zeta)
        a_rel = ik.p_WA - zeta[:3]
        xis = closed_forms.xi_vectors(ik.geometry, a_rel)[:3]
        primes = closed_forms.xi_prime(ik.geometry, a_rel, robot_rpy.pulleys.radius)
        sd = robot_rpy.second_derivatives(zeta, zd, zdd)
        for f, xi, xp in zip(("swivel", "tangency", "lengths"), xis, primes):
            closed = np.einsum("i,nij,j->n", v, xp, v) + xi @ v_dot
            np.testing.assert_allclose(closed, getattr(sd, f), atol=1e-10, err_msg=f)


def test_thesis_printed_A_t_is_wrong(rng):
    """Erratum of Eq. (2.81): with the printed block skew(a') t (a vector) the formula fails."""
    import cdpr_pin

    robot = cdpr_pin.thesis_robot()
    zeta, zd, zdd = trajectory(robot, rng)
    v, v_dot = robot.twist(zeta, zd, zdd)
    ik = robot.inverse_kinematics(zeta)
    a_rel = ik.p_WA - zeta[:3]
    _, _, xl_prime = closed_forms.xi_prime(ik.geometry, a_rel, robot.pulleys.radius)
    without_A = xl_prime.copy()
    without_A[:, 3:, 3:] -= orientation.skew(a_rel) @ orientation.skew(ik.geometry.t)
    sd = robot.second_derivatives(zeta, zd, zdd)
    wrong = (
        np.einsum("i,nij,j->n", v, without_A, v)
        + closed_forms.xi_vectors(ik.geometry, a_rel)[2] @ v_dot
    )
    assert np.max(np.abs(wrong - sd.lengths)) > 1e-4


def test_anchor_velocity_and_acceleration_match_eqs_2_29_2_60(robot_rpy, rng):
    for _ in range(5):
        zeta, zd, zdd = trajectory(robot_rpy, rng)
        v, v_dot = robot_rpy.twist(zeta, zd, zdd)
        plat = robot_rpy.platform
        R = robot_rpy.orientation.matrix(zeta[3:])
        plat.update(robot_rpy.configuration(zeta))
        a_dot_jac = np.einsum("nij,j->ni", plat.anchor_jacobians(R), v)
        plat.update(
            robot_rpy.configuration(zeta),
            plat.body_velocity(R, v),
            plat.body_acceleration(R, v, v_dot),
        )
        a_rel = plat.anchor_positions() - zeta[:3]
        a_dot = plat.anchor_velocities()
        np.testing.assert_allclose(a_dot_jac, a_dot, atol=1e-12)
        w, alpha = v[3:], v_dot[3:]
        np.testing.assert_allclose(a_dot, v[:3] + np.cross(w, a_rel), atol=1e-12)  # Eq. 2.29
        expected = v_dot[:3] + np.cross(alpha, a_rel) + np.cross(w, np.cross(w, a_rel))
        np.testing.assert_allclose(plat.anchor_accelerations(), expected, atol=1e-12)  # (2.60)


def test_pinocchio_configuration_round_trip(any_robot, rng):
    for zeta in random_poses(any_robot, rng, 5):
        q = any_robot.configuration(zeta)
        R = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
        np.testing.assert_allclose(R, any_robot.orientation.matrix(zeta[3:]), atol=1e-12)
        np.testing.assert_allclose(any_robot.pose_from_configuration(q), zeta, atol=1e-9)


def test_tangency_equals_eq_2_18_and_geometry_is_consistent(robot_rpy, rng):
    for zeta in random_poses(robot_rpy, rng, 10):
        g = robot_rpy.inverse_kinematics(zeta).geometry
        vk = np.einsum("nj,nj->n", g.varrho, robot_rpy.pulleys.R_WD[:, :, 2])
        psi = cables.tangency_eq_2_18(g.varrho_u, vk, robot_rpy.pulleys.radius)
        np.testing.assert_allclose(g.tangency, psi, atol=1e-10)
        rho = g.varrho - robot_rpy.pulleys.radius[:, None] * (g.u + g.n)  # Eq. 2.12
        np.testing.assert_allclose(rho, g.rho_norm[:, None] * g.t, atol=1e-12)  # Eq. 2.20
        np.testing.assert_allclose(np.einsum("nj,nj->n", g.n, rho), 0, atol=1e-12)  # (2.11)
        np.testing.assert_allclose(np.einsum("nj,nj->n", g.w, g.varrho), 0, atol=1e-12)


def test_nullspace_keeps_lengths_constant(any_robot, rng):
    for zeta in random_poses(any_robot, rng, 5):
        jac = any_robot.jacobians(zeta)
        split = any_robot.free_controlled(zeta)
        np.testing.assert_allclose(jac.lengths @ split.nullspace, 0, atol=1e-12)  # Eq. 2.94
        np.testing.assert_allclose(jac.xi_lengths @ split.free_twist_basis, 0, atol=1e-12)
        # the free coordinates of the nullspace rows are the identity (Eq. 2.98)
        np.testing.assert_allclose(split.nullspace[list(any_robot.free)], np.eye(2), atol=1e-14)
        P = split.P
        np.testing.assert_allclose(P @ P.T, np.eye(6))
        np.testing.assert_allclose(np.hstack([split.J_c, split.J_f]), jac.lengths @ P.T)


def test_batch_equals_single_pose(any_robot, rng):
    poses = random_poses(any_robot, rng, 7)
    ik_b, jac_b = any_robot.kinematics_batch(poses)
    for k, zeta in enumerate(poses):
        ik, jac = any_robot.kinematics(zeta)
        for f in FIELDS:
            np.testing.assert_allclose(getattr(ik_b, f)[k], getattr(ik, f), atol=1e-12)
            np.testing.assert_allclose(getattr(jac_b, f)[k], getattr(jac, f), atol=1e-12)


def test_thesis_robot_is_symmetric_at_home():
    import cdpr_pin

    robot = cdpr_pin.thesis_robot()
    ik = robot.inverse_kinematics([0, 0, -1.0, 0, 0, 0])
    expected = np.sqrt(1.4**2 + 0.85**2 + 0.85**2)  # r = 0: |D - A|, A 0.15 m above P
    np.testing.assert_allclose(ik.lengths, expected, rtol=1e-12)
    assert robot.n_cables == 4 and robot.controlled == (0, 1, 2, 5)


@pytest.mark.parametrize("bad", [[0, 0, 0], [np.nan, 0, -1, 0, 0, 0]])
def test_bad_pose_raises(bad):
    import cdpr_pin
    from cdpr_pin.exceptions import CdprError

    with pytest.raises(CdprError):
        cdpr_pin.thesis_robot().inverse_kinematics(bad)


def test_anchor_on_swivel_axis_is_singular():
    import cdpr_pin
    from cdpr_pin.exceptions import SingularPoseError

    robot = cdpr_pin.embedded_robot("offset")
    # put anchor 1 exactly below pulley 1 (vertical swivel axis): sigma undefined
    d = robot.pulleys.p_WD[0]
    zeta = np.array([*(d - robot.p_PA[0] + [0, 0, -1.0]), 0, 0, 0])
    with pytest.raises(SingularPoseError):
        robot.inverse_kinematics(zeta)
