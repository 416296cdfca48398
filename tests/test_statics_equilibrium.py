"""Geometrico-static problems: residuals, analytic Jacobians vs finite differences, direct vs
inverse consistency and clear failures, on both embedded robots."""

import numpy as np
import pytest
from fd import jacobian

import cdpr_pin
from cdpr_pin.exceptions import ConfigurationError, ConvergenceError, SlackCableError
from cdpr_pin.statics import (
    direct,
    direct_geometrico_static,
    inverse,
    inverse_geometrico_static,
    wrench,
)

# A feasible equilibrium of each robot: the thesis robot at its home (symmetric, yaw 0); the
# offset robot's yaw 0 needs pushing cables (see docs/statics.md), its natural yaw is ~0.03.
CENTRES = {"thesis": [0.0, 0.0, -1.0, 0.0], "offset": [0.0, 0.0, -1.0, 0.03]}


@pytest.fixture(scope="module", params=["thesis", "offset"])
def robot(request):
    return cdpr_pin.embedded_robot(request.param)


def independent_wrench(robot, zeta, tensions):
    """Equilibrium wrench from the Pinocchio single-pose path (not the statics module)."""
    ik = robot.inverse_kinematics(zeta)
    R = robot.orientation.matrix(zeta[3:])
    a_rel = ik.p_WA - zeta[:3]
    forces = -tensions[:, None] * ik.geometry.t
    weight = robot.platform.mass * robot.platform.gravity
    force = forces.sum(axis=0) + weight
    moment = np.cross(a_rel, forces).sum(axis=0) + np.cross(R @ robot.platform.p_PG, weight)
    return np.concatenate([force, moment])


def sample_controlled(robot, rng, count):
    base = np.array(CENTRES[robot.name])
    return base + rng.uniform([-0.3, -0.2, -0.3, -0.02], [0.3, 0.2, 0.3, 0.02], (count, 4))


def test_equilibrium_at_centre(robot):
    eq = inverse_geometrico_static(robot, CENTRES[robot.name])
    assert eq.converged and eq.stable and eq.feasible, eq.message
    assert eq.residual < 1e-9
    assert np.all(eq.tensions > 1.0)
    assert np.allclose(eq.zeta[list(robot.controlled)], CENTRES[robot.name])
    assert np.linalg.norm(independent_wrench(robot, eq.zeta, eq.tensions)) < 1e-9
    assert np.allclose(eq.lengths, robot.inverse_kinematics(eq.zeta).lengths)
    # the weight is carried: vertical tension components sum to m g
    assert eq.message == "converged"


def test_thesis_home_is_symmetric():
    robot = cdpr_pin.thesis_robot()
    eq = inverse_geometrico_static(robot, [0.0, 0.0, -1.0, 0.0])
    assert np.allclose(eq.zeta, [0, 0, -1, 0, 0, 0], atol=1e-6)  # axes are rounded in Table 3.2
    assert np.ptp(eq.tensions) < 0.05 * eq.tensions.mean()


@pytest.mark.parametrize("orientation", ["rpy", "tait_bryan"])
@pytest.mark.parametrize("name", ["thesis", "offset"])
def test_wrench_jacobian_matches_finite_differences(name, orientation, rng):
    robot = cdpr_pin.embedded_robot(name, orientation=orientation)
    for _ in range(3):
        zeta = np.concatenate([sample_controlled(robot, rng, 1)[0][:3], rng.uniform(-0.3, 0.3, 3)])
        tau = rng.uniform(1.0, 8.0, (1, robot.n_cables))
        J = wrench.residual_jacobian(robot, wrench.pose_terms(robot, zeta), tau)[0]
        W_of = lambda z, tau=tau: wrench.residual(wrench.pose_terms(robot, z), tau)[0]  # noqa: E731
        J_fd = jacobian(W_of, zeta)
        assert np.allclose(J, J_fd, atol=1e-7, rtol=1e-6)
        W = wrench.residual(wrench.pose_terms(robot, zeta), tau)[0]
        assert np.allclose(W, independent_wrench(robot, zeta, tau[0]), atol=1e-12)


def test_inverse_newton_jacobian_matches_finite_differences(robot, rng):
    controlled = sample_controlled(robot, rng, 1)
    x = np.concatenate([rng.uniform(-0.2, 0.2, 2), rng.uniform(1, 8, 4)])

    def F(x):
        zeta = inverse.assemble_poses(robot, controlled, x[None, :2])
        return inverse.equations(robot, zeta, x[None, 2:], None, False)[0]

    zeta = inverse.assemble_poses(robot, controlled, x[None, :2])
    _, J = inverse.equations(robot, zeta, x[None, 2:], None, True)
    assert np.allclose(J[0], jacobian(F, x), atol=1e-7)


def test_direct_newton_jacobian_matches_finite_differences(robot, rng):
    L = robot.inverse_kinematics(robot.home_pose).lengths
    x = np.concatenate([robot.home_pose + rng.uniform(-0.1, 0.1, 6), rng.uniform(1, 8, 4)])
    _, J = direct.equations(robot, x[None], L)
    J_fd = jacobian(lambda y: direct.equations(robot, y[None], L, jacobian=False)[0], x)
    assert np.allclose(J[0], J_fd, atol=1e-6)


def test_direct_inverts_inverse(robot, rng):
    for controlled in sample_controlled(robot, rng, 4):
        eq = inverse_geometrico_static(robot, controlled)
        assert eq.converged, eq.message
        dgs = direct_geometrico_static(robot, eq.lengths)
        assert dgs.converged, dgs.message
        assert dgs.length_residual < 1e-10 and dgs.residual < 1e-9
        assert np.allclose(dgs.zeta, eq.zeta, atol=1e-8)
        assert np.allclose(dgs.tensions, eq.tensions, atol=1e-6)
        assert dgs.stable == eq.stable


def test_guess_forms_agree(robot):
    c = CENTRES[robot.name]
    ref = inverse_geometrico_static(robot, c)
    for guess in (ref, ref.zeta, ref.zeta[list(robot.free)] + 0.05):
        eq = inverse_geometrico_static(robot, c, guess=guess)
        assert eq.converged and np.allclose(eq.zeta, ref.zeta, atol=1e-9)
    assert inverse_geometrico_static(robot, c, guess=ref).iterations == 0


def test_external_vertical_force_at_cog_scales_tensions():
    robot = cdpr_pin.thesis_robot()  # P is the COG: a force at P acts like extra weight
    c = [0.2, -0.1, -1.1, 0.05]
    eq = inverse_geometrico_static(robot, c)
    heavy = inverse_geometrico_static(robot, c, external_wrench=[0, 0, -4.905, 0, 0, 0])
    assert heavy.converged
    assert np.allclose(heavy.zeta, eq.zeta, atol=1e-9)
    assert np.allclose(heavy.tensions, 1.5 * eq.tensions, rtol=1e-9)


def test_slack_cable_far_outside_is_flagged(robot):
    eq = inverse_geometrico_static(robot, [3.0, 0.0, -0.5, 0.0])
    assert eq.converged  # an equilibrium exists, but only with pushing cables
    assert eq.slack and not eq.feasible and "slack" in eq.message
    assert (eq.tensions < 0).any()
    with pytest.raises(SlackCableError) as info:
        inverse_geometrico_static(robot, [3.0, 0.0, -0.5, 0.0], raise_on_failure=True)
    assert np.allclose(info.value.tensions, eq.tensions)


def test_tension_limits_are_applied(robot):
    eq = inverse_geometrico_static(robot, CENTRES[robot.name])
    low = eq.tensions.min()
    high = eq.tensions.max()
    over = inverse_geometrico_static(robot, CENTRES[robot.name], tension_limits=(0.5, high - 1e-3))
    assert over.over_limit and not over.slack and not over.feasible and "above" in over.message
    under = inverse_geometrico_static(robot, CENTRES[robot.name], tension_limits=(low + 1e-3, 1e3))
    assert under.slack and not under.over_limit
    with pytest.raises(ConfigurationError):
        inverse_geometrico_static(robot, CENTRES[robot.name], tension_limits=(5.0, 1.0))


def test_non_convergence_is_reported(robot):
    eq = inverse_geometrico_static(robot, [0.5, 0.3, -1.2, 0.0], max_iter=1, tol=1e-14)
    assert not eq.converged and "not converged" in eq.message and eq.iterations == 1
    with pytest.raises(ConvergenceError) as info:
        inverse_geometrico_static(
            robot, [0.5, 0.3, -1.2, 0.0], max_iter=1, tol=1e-14, raise_on_failure=True
        )
    assert info.value.diagnostics.residual == pytest.approx(eq.residual)
    bad = direct_geometrico_static(robot, [0.5, 0.5, 0.5, 0.5])  # too short to reach any pose
    assert not bad.converged and not bad.feasible


@pytest.mark.parametrize(
    "controlled", [[np.nan, 0, -1, 0], [0, 0, -1], [[0, 0, -1, 0], [0, 0, -1, 0]]]
)
def test_bad_input_raises_configuration_error(robot, controlled):
    with pytest.raises(ConfigurationError):
        inverse_geometrico_static(robot, controlled)


def test_bad_lengths_raise(robot):
    for lengths in ([1.0, 1.0, np.nan, 1.0], [1.0, 1.0, 1.0], [1.0, -1.0, 1.0, 1.0]):
        with pytest.raises(ConfigurationError):
            direct_geometrico_static(robot, lengths)


def test_cable_wrench_derivative_agrees_with_xi_prime_eq_2_81(robot, rng):
    """d xi_l / dx (from the statics module) gives the same quadratic form as xi'_l of
    Eq. (2.81) (with its erratum), since l_ddot = v^T xi'_l v + xi_l . v_dot."""
    from cdpr_pin.kinematics import closed_forms

    zeta = robot.home_pose + rng.uniform(-0.2, 0.2, 6)
    terms = wrench.pose_terms(robot, zeta)
    base = wrench.wrench_derivative(robot, terms, np.zeros((1, 4)))[0]
    ik = robot.inverse_kinematics_batch(zeta[None])
    xi_p = closed_forms.xi_prime(ik.geometry, terms.a_rel, robot.pulleys.radius)[2][0]
    for i in range(robot.n_cables):
        tau = np.zeros((1, 4))
        tau[0, i] = -1.0
        P_i = wrench.wrench_derivative(robot, terms, tau)[0] - base
        for v in rng.normal(size=(3, 6)):
            assert v @ P_i @ v == pytest.approx(v @ xi_p[i] @ v, rel=1e-9, abs=1e-12)


def test_direct_problem_of_a_strongly_tilted_equilibrium():
    """solo12 at a corner of its workspace (roll 0.22, pitch -0.33 rad): Newton from the home
    pose's free coordinates fails; the restarts (module doc of statics.direct) find the
    stable equilibrium, also for lengths a few mm off (a calibrated l0)."""
    solo = cdpr_pin.embedded_robot("solo12")
    true = inverse_geometrico_static(solo, [0.8, 0.54, -0.4, 0.0])
    assert true.ok and abs(true.zeta[3]) > 0.2 and abs(true.zeta[4]) > 0.3
    for dl in (np.zeros(4), np.array([-1.5e-3, -3.7e-3, 1.3e-3, -2.5e-3])):
        eq = direct_geometrico_static(solo, true.lengths + dl)
        assert eq.converged and eq.stable and np.all(eq.tensions > 0), eq.status
        assert np.abs(eq.zeta - true.zeta).max() < (1e-8 if not dl.any() else 0.05)
        assert np.all(np.abs(eq.zeta[3:]) <= np.pi)
