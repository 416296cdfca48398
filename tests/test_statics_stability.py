"""Reduced stiffness vs finite differences of the potential energy on the locked-cable
manifold; natural frequencies vs a finite-difference linearization of the KKT dynamics."""

import numpy as np
import pytest
from fd import jacobian

import cdpr_pin
from cdpr_pin.exceptions import NotAnEquilibriumError, SlackCableError, UnstableEquilibriumError
from cdpr_pin.statics import (
    direct,
    inverse_geometrico_static,
    is_stable,
    natural_frequencies,
    normal_modes,
    reduced_mass_matrix,
    reduced_stiffness,
    wrench,
)

POINTS = {
    "thesis": [[0.0, 0.0, -1.0, 0.0], [0.5, -0.3, -1.3, 0.1]],
    "offset": [[0.0, 0.0, -1.0, 0.03], [0.2, 0.1, -0.8, 0.035]],
}


@pytest.fixture(scope="module", params=["thesis", "offset"])
def robot(request):
    return cdpr_pin.embedded_robot(request.param)


def on_manifold(robot, lengths, zeta_ref, free):
    """Pose with free coordinates ``free`` and cable lengths ``lengths`` (near zeta_ref)."""
    zeta0 = zeta_ref.copy()
    zeta0[list(robot.free)] = free
    zeta = direct.geometric_guess(robot, lengths, zeta0)
    assert np.allclose(robot.inverse_kinematics(zeta).lengths, lengths, atol=1e-12)
    return zeta


def potential(robot, zeta):
    R = robot.orientation.matrix(zeta[3:])
    p_G = zeta[:3] + R @ robot.platform.p_PG
    return -robot.platform.mass * robot.platform.gravity @ p_G


def energy_hessian_on_manifold(robot, eq, h=1e-4):
    f0 = eq.zeta[list(robot.free)]
    nf = robot.n_free

    def U(df):
        return potential(robot, on_manifold(robot, eq.lengths, eq.zeta, f0 + df))

    H = np.empty((nf, nf))
    E = np.eye(nf) * h
    for i in range(nf):
        for j in range(nf):
            H[i, j] = (U(E[i] + E[j]) - U(E[i] - E[j]) - U(-E[i] + E[j]) + U(-E[i] - E[j])) / (
                4 * h * h
            )
    return H


def test_lagrangian_hessian_matches_finite_differences(robot, rng):
    zeta = robot.home_pose + np.array([0.1, -0.1, 0.1, 0.2, -0.1, 0.15])
    tau = rng.uniform(1, 6, (1, 4))

    def lagrangian(z):
        return potential(robot, z) + tau[0] @ robot.inverse_kinematics(z).lengths

    H = wrench.lagrangian_hessian(robot, wrench.pose_terms(robot, zeta), tau)[0]
    h, H_fd = 1e-4, np.empty((6, 6))
    E = np.eye(6) * h
    for i in range(6):
        for j in range(6):
            H_fd[i, j] = (
                lagrangian(zeta + E[i] + E[j])
                - lagrangian(zeta + E[i] - E[j])
                - lagrangian(zeta - E[i] + E[j])
                + lagrangian(zeta - E[i] - E[j])
            ) / (4 * h * h)
    assert np.allclose(H, H.T, atol=1e-12)
    assert np.allclose(H, H_fd, atol=1e-5)


def test_reduced_stiffness_is_energy_hessian_on_manifold(robot):
    for c in POINTS[robot.name]:
        eq = inverse_geometrico_static(robot, c)
        assert eq.converged and eq.stable
        K = reduced_stiffness(robot, eq.zeta)
        assert np.allclose(K, reduced_stiffness(robot, eq.zeta, eq.tensions), atol=1e-8)
        assert np.allclose(K, energy_hessian_on_manifold(robot, eq), rtol=1e-4, atol=1e-4)
        assert np.all(np.linalg.eigvalsh(K) > 0) and is_stable(robot, eq.zeta)


def test_energy_gradient_vanishes_on_manifold_at_equilibrium(robot):
    eq = inverse_geometrico_static(robot, POINTS[robot.name][1])
    f0 = eq.zeta[list(robot.free)]
    energy = lambda f: potential(robot, on_manifold(robot, eq.lengths, eq.zeta, f))  # noqa: E731
    grad = jacobian(energy, f0, 1e-5)
    assert np.all(np.abs(grad) < 1e-7)


def test_saddle_with_pushing_cables_is_unstable():
    """Far outside the pulleys the equilibrium needs pushing cables and is a saddle of the
    energy on the manifold: the reduced stiffness has a negative eigenvalue (and matches FD)."""
    robot = cdpr_pin.thesis_robot()
    eq = inverse_geometrico_static(robot, [3.0, 0.0, -0.5, 0.0])
    assert eq.converged and not eq.stable
    K = reduced_stiffness(robot, eq.zeta, eq.tensions)
    assert np.linalg.eigvalsh(K)[0] < 0 and not is_stable(robot, eq.zeta, eq.tensions)
    assert np.allclose(K, energy_hessian_on_manifold(robot, eq), rtol=1e-4, atol=1e-4)


def kkt_free_acceleration(robot, zeta):
    """zeta_f_ddot at rest from the constrained dynamics M a + h = J^T lambda, J a = 0
    (body twist), using Pinocchio's M and bias forces: independent of the statics module."""
    R = robot.orientation.matrix(zeta[3:])
    q = robot.configuration(zeta)
    M = robot.platform.mass_matrix(q)
    h = robot.platform.nonlinear_effects(q, np.zeros(6))
    S = np.zeros((6, 6))
    S[:3, :3], S[3:, 3:] = R.T, R.T
    J = robot.jacobians(zeta).xi_lengths @ S.T  # l_dot = Xi_l v_world, v_world = S^T v_body
    n = robot.n_cables
    A = np.block([[M, J.T], [J, np.zeros((n, n))]])
    a_body = np.linalg.solve(A, np.concatenate([-h, np.zeros(n)]))[:6]
    zeta_ddot = np.linalg.solve(robot.D(zeta), S.T @ a_body)
    return zeta_ddot[list(robot.free)]


def test_frequencies_match_kkt_linearization(robot):
    for c in POINTS[robot.name]:
        eq = inverse_geometrico_static(robot, c)
        f0 = eq.zeta[list(robot.free)]
        assert np.allclose(kkt_free_acceleration(robot, eq.zeta), 0, atol=1e-8)
        A = jacobian(
            lambda f, eq=eq: kkt_free_acceleration(
                robot, on_manifold(robot, eq.lengths, eq.zeta, f)
            ),
            f0,
            1e-5,
        )
        omega2 = np.sort(np.linalg.eigvals(-A).real)
        f = natural_frequencies(robot, eq.zeta)
        assert f.shape == (robot.n_free,)
        assert np.all(f > 0) and np.all(np.diff(f) >= 0)
        assert np.allclose((2 * np.pi * f) ** 2, omega2, rtol=1e-5)


def test_modes_are_free_motions_and_mass_orthonormal(robot):
    eq = inverse_geometrico_static(robot, POINTS[robot.name][1])
    f, modes = normal_modes(robot, eq.zeta)
    assert modes.shape == (6, robot.n_free)
    J_l = robot.jacobians(eq.zeta).lengths
    assert np.allclose(J_l @ modes, 0, atol=1e-10)
    split = robot.free_controlled(eq.zeta)
    phi = modes[list(robot.free)]  # the zeta_f components of the modes
    M_f = reduced_mass_matrix(robot, eq.zeta, split.nullspace)
    assert np.allclose(phi.T @ M_f @ phi, np.eye(robot.n_free), atol=1e-9)
    K_f = reduced_stiffness(robot, eq.zeta)
    assert np.allclose(phi.T @ K_f @ phi, np.diag((2 * np.pi * f) ** 2), atol=1e-8)


def test_frequencies_scale_with_sqrt_of_gravity(tmp_path):
    """Same geometry, gravity x4: same equilibrium, tensions x4, frequencies x2."""
    import shutil

    urdf, yaml_path = cdpr_pin.model.loader.embedded_paths("thesis")
    shutil.copy(urdf, tmp_path / urdf.name)
    text = yaml_path.read_text()
    text = text.replace("gravity: [0.0, 0.0, -9.81]", "gravity: [0.0, 0.0, -39.24]")
    assert "-39.24" in text
    (tmp_path / "pulleys.yaml").write_text(text)
    heavy = cdpr_pin.load_robot(tmp_path / urdf.name, tmp_path / "pulleys.yaml")
    robot = cdpr_pin.thesis_robot()
    c = POINTS["thesis"][1]
    eq, eq4 = inverse_geometrico_static(robot, c), inverse_geometrico_static(heavy, c)
    assert np.allclose(eq4.zeta, eq.zeta, atol=1e-9)
    assert np.allclose(eq4.tensions, 4 * eq.tensions, rtol=1e-9)
    f, f4 = natural_frequencies(robot, eq.zeta), natural_frequencies(heavy, eq.zeta)
    assert np.allclose(f4, 2 * f, rtol=1e-9)


def test_errors_off_equilibrium_and_with_slack_cables():
    robot = cdpr_pin.thesis_robot()
    eq = inverse_geometrico_static(robot, [0.2, 0.1, -1.0, 0.0])
    off = eq.zeta.copy()
    off[3] += 0.05
    with pytest.raises(NotAnEquilibriumError) as info:
        natural_frequencies(robot, off)
    assert info.value.residual > 1e-3
    push = inverse_geometrico_static(robot, [3.0, 0.0, -0.5, 0.0])
    with pytest.raises(SlackCableError):
        natural_frequencies(robot, push.zeta)


PENDULUM_URDF = """<?xml version="1.0"?>
<robot name="pendulum">
  <link name="platform">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.04"/>
    </inertial>
  </link>
</robot>
"""


def pendulum_yaml(h, b):
    """Five cables: three meet at A1 = (-b, 0, h), two at A2 = (b, 0, h) (platform frame)."""
    cables = [
        ("c1", -b, [-1.0, 0.8, 0.0]),
        ("c2", -b, [-1.0, -0.8, 0.0]),
        ("c3", -b, [0.5, 0.0, 0.0]),
        ("c4", b, [0.6, 0.8, 0.0]),
        ("c5", b, [0.6, -0.8, 0.0]),
    ]
    lines = [
        "name: pendulum",
        "orientation: rpy",
        "gravity: [0.0, 0.0, -9.81]",
        "controlled: [x, y, z, pitch, yaw]",
        "home_pose: [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]",
        "cables:",
    ]
    for name, x, point in cables:
        lines += [
            f"  - name: {name}",
            f"    anchor: {{parent_frame: platform, position: [{x}, 0.0, {h}]}}",
            f"    pulley_point: {point}",
            "    radius: 0.0",
            "    axes: {x: [1.0, 0.0, 0.0], y: [0.0, -1.0, 0.0], z: [0.0, 0.0, -1.0]}",
        ]
    return "\n".join(lines) + "\n"


def test_compound_pendulum_hand_formula(tmp_path):
    """A1 and A2 are held fixed by the cables, so the platform swings about the line A1 A2
    (the x' axis, h above the COG): f = sqrt(m g h / (I_xx + m h^2)) / (2 pi)."""
    h, b = 0.15, 0.2
    (tmp_path / "platform.urdf").write_text(PENDULUM_URDF)
    (tmp_path / "pulleys.yaml").write_text(pendulum_yaml(h, b))
    robot = cdpr_pin.load_robot(tmp_path / "platform.urdf", tmp_path / "pulleys.yaml")
    assert robot.n_free == 1 and robot.free == (3,)
    eq = inverse_geometrico_static(robot, [0.0, 0.0, -1.0, 0.0, 0.0])
    assert eq.converged and eq.feasible, eq.message
    assert abs(eq.zeta[3]) < 1e-12  # symmetric about the x-z plane
    m, g, I_xx = 2.0, 9.81, 0.02
    assert reduced_stiffness(robot, eq.zeta)[0, 0] == pytest.approx(m * g * h, rel=1e-9)
    f = natural_frequencies(robot, eq.zeta)
    assert f[0] == pytest.approx(np.sqrt(m * g * h / (I_xx + m * h**2)) / (2 * np.pi), rel=1e-9)


def test_inverted_pendulum_is_unstable(tmp_path):
    """The same robot with the COG above the axis A1 A2: taut cables, K_f = -m g |h|."""
    h = -0.15
    (tmp_path / "platform.urdf").write_text(PENDULUM_URDF)
    (tmp_path / "pulleys.yaml").write_text(pendulum_yaml(h, 0.2))
    robot = cdpr_pin.load_robot(tmp_path / "platform.urdf", tmp_path / "pulleys.yaml")
    eq = inverse_geometrico_static(robot, [0.0, 0.0, -1.0, 0.0, 0.0])
    assert eq.converged and not eq.slack and not eq.stable and not eq.feasible
    assert "unstable" in eq.message
    assert reduced_stiffness(robot, eq.zeta)[0, 0] == pytest.approx(2.0 * 9.81 * h, rel=1e-9)
    with pytest.raises(UnstableEquilibriumError) as info:
        natural_frequencies(robot, eq.zeta)
    assert info.value.eigenvalues[0] < 0
