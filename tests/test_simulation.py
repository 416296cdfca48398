"""Free-motion simulation: KKT dynamics against finite differences and statics, conservation,
constraint holding, natural frequencies and slack detection, on both embedded robots."""

import numpy as np
import pytest
from fd import se3_directional

from cdpr_pin import simulation, statics
from cdpr_pin.exceptions import ConfigurationError, SlackCableError
from cdpr_pin.simulation import LockedCableDynamics, dominant_frequencies, initial_state
from cdpr_pin.simulation.dynamics import quaternion_matrix

# Stable equilibria with all cables taut: controlled coordinates and a guess of the pose (the
# asymmetric "offset" robot has slack cables at most poses, e.g. at its home pose).
CENTRE = {
    "thesis": ([0.0, 0.0, -1.0, 0.0], None),
    "offset": ([0.0, -0.4, -1.0, 0.05], [0.0, -0.4, -1.0, -0.104, -0.030, 0.05]),
}


def equilibrium(robot):
    controlled, guess = CENTRE[robot.name]
    eq = statics.inverse_geometrico_static(robot, controlled, guess=guess)
    assert eq.converged and eq.stable
    return eq


@pytest.fixture(scope="module")
def swings(robot_rpy):
    """A 10 s undamped swing of each robot about a stable equilibrium."""
    eq = equilibrium(robot_rpy)
    traj = simulation.swing(robot_rpy, eq.zeta, 10.0, free_velocity=[0.02, -0.016])
    return eq, traj


def _blockdiag(R):
    out = np.zeros((6, 6))
    out[:3, :3] = out[3:, 3:] = R
    return out


def test_cable_terms_match_kinematics_and_finite_differences(robot_rpy, rng):
    for zeta in robot_rpy.home_pose + rng.uniform(-0.2, 0.2, (3, 6)):
        dyn = LockedCableDynamics(robot_rpy, robot_rpy.inverse_kinematics(zeta).lengths)
        q = robot_rpy.configuration(zeta)
        v_b = rng.normal(size=6)
        cs = dyn.cables(q, v_b)
        R = robot_rpy.orientation.matrix(zeta[3:])
        ik, jac = robot_rpy.kinematics(zeta)
        np.testing.assert_allclose(cs.lengths, ik.lengths, atol=1e-14)
        np.testing.assert_allclose(cs.J, jac.xi_lengths @ _blockdiag(R), atol=1e-13)
        model = robot_rpy.platform.model
        fd = se3_directional(lambda q, v_b=v_b, dyn=dyn: dyn.cables(q).J @ v_b, model, q, v_b, 1e-5)
        np.testing.assert_allclose(cs.drift, fd, atol=1e-8)


def test_drift_matches_second_derivatives(robot_rpy, rng):
    """J v_dot + gamma equals the thesis l_ddot (Eqs. 2.61-2.82) for any v_dot."""
    zeta = robot_rpy.home_pose + rng.uniform(-0.2, 0.2, 6)
    zeta_dot, zeta_ddot = rng.normal(size=6), rng.normal(size=6)
    v, v_dot = robot_rpy.twist(zeta, zeta_dot, zeta_ddot)
    R = robot_rpy.orientation.matrix(zeta[3:])
    from cdpr_pin.model.platform import Platform

    v_b, a_b = Platform.body_velocity(R, v), Platform.body_acceleration(R, v, v_dot)
    dyn = LockedCableDynamics(robot_rpy, robot_rpy.inverse_kinematics(zeta).lengths)
    cs = dyn.cables(robot_rpy.configuration(zeta), v_b)
    sd = robot_rpy.second_derivatives(zeta, zeta_dot, zeta_ddot)
    np.testing.assert_allclose(cs.J @ a_b + cs.drift, sd.lengths, atol=1e-10)


def test_mass_matrix_is_constant_in_body_coordinates(robot_rpy, rng):
    dyn = LockedCableDynamics(robot_rpy, np.ones(robot_rpy.n_cables))
    for zeta in robot_rpy.home_pose + rng.uniform(-0.5, 0.5, (3, 6)):
        M = robot_rpy.platform.mass_matrix(robot_rpy.configuration(zeta))
        np.testing.assert_allclose(M, dyn.M, atol=1e-14)


def test_kkt_holds_constraints_and_baumgarte(robot_rpy, rng):
    zeta = robot_rpy.home_pose + rng.uniform(-0.1, 0.1, 6)
    L = robot_rpy.inverse_kinematics(zeta).lengths
    dyn = LockedCableDynamics(robot_rpy, L + 1e-3, damping=0.3)
    q, v_b = robot_rpy.configuration(zeta), rng.normal(size=6)
    a, tau, cs = dyn.accelerations(q, v_b)
    np.testing.assert_allclose(cs.J @ a + cs.drift, 0.0, atol=1e-11)
    # Newton-Euler with the cable forces -tau_i t_i: M a + h = -0.3 v - J^T tau
    h = robot_rpy.platform.nonlinear_effects(q, v_b)
    np.testing.assert_allclose(dyn.M @ a + h, -0.3 * v_b - cs.J.T @ tau, atol=1e-11)
    a2, _, cs2 = dyn.accelerations(q, v_b, baumgarte=(5.0, 7.0))
    target = -cs2.drift - 10.0 * (cs2.J @ v_b) - 49.0 * (cs2.lengths - dyn.locked_lengths)
    np.testing.assert_allclose(cs2.J @ a2, target, atol=1e-11)


def test_rest_at_equilibrium_gives_static_tensions(robot_rpy):
    eq = equilibrium(robot_rpy)
    dyn = LockedCableDynamics(robot_rpy, robot_rpy.inverse_kinematics(eq.zeta).lengths)
    a, tau, _ = dyn.accelerations(robot_rpy.configuration(eq.zeta), np.zeros(6))
    np.testing.assert_allclose(tau, eq.tensions, rtol=1e-7)
    np.testing.assert_allclose(a, 0.0, atol=1e-7)


def test_energy_conserved_and_lengths_locked(robot_rpy, swings):
    _, traj = swings
    assert traj.completed and traj.t[-1] == pytest.approx(10.0)
    M = robot_rpy.platform.mass_matrix(traj.q[0])
    kinetic = 0.5 * np.einsum("Ni,ij,Nj->N", traj.v_body, M, traj.v_body)
    assert kinetic.max() > 1e-6  # it really swings
    # relative to the total energy and, stricter, to the swing's kinetic energy
    assert np.ptp(traj.energy) <= 1e-6 * np.abs(traj.energy).max()
    assert np.ptp(traj.energy) <= 1e-6 * kinetic.max()
    assert np.abs(traj.lengths - traj.locked_lengths).max() <= 1e-9
    assert traj.tensions.min() > 0


def test_trajectory_poses_and_rates_are_consistent(robot_rpy, swings):
    _, traj = swings
    lengths = robot_rpy.inverse_kinematics_batch(traj.zeta[::500]).lengths
    np.testing.assert_allclose(lengths, traj.lengths[::500], atol=1e-12)
    # pose rates against 4th-order central differences of the poses (dt = 1 ms)
    dt = traj.t[1] - traj.t[0]
    z = traj.zeta
    fd = (z[:-4] - 8 * z[1:-3] + 8 * z[3:-1] - z[4:]) / (12 * dt)
    np.testing.assert_allclose(traj.zeta_dot[2:-2], fd, atol=1e-7)
    R = quaternion_matrix(traj.q)
    np.testing.assert_allclose(traj.twist[:, :3], np.einsum("Nij,Nj->Ni", R, traj.v_body[:, :3]))


@pytest.mark.slow
def test_frequencies_match_statics(robot_rpy):
    """Small swing (10 s): the amplitude-dependent shift stays far below 1 %."""
    eq = equilibrium(robot_rpy)
    traj = simulation.swing(robot_rpy, eq.zeta, 10.0, free_velocity=[0.004, -0.003])
    expected = statics.natural_frequencies(robot_rpy, eq.zeta)
    free = traj.zeta[:, list(robot_rpy.free)]
    measured = dominant_frequencies(traj.t, free, robot_rpy.n_free)
    np.testing.assert_allclose(measured, expected, rtol=0.01)


def test_damping_dissipates(robot_rpy):
    eq = equilibrium(robot_rpy)
    traj = simulation.swing(robot_rpy, eq.zeta, 3.0, free_velocity=[0.05, 0.05], damping=0.05)
    assert np.all(np.diff(traj.energy) <= 1e-12)
    assert traj.energy[-1] < traj.energy[0] - 1e-6


def test_slack_cable_is_detected(robot_rpy):
    eq = equilibrium(robot_rpy)
    with pytest.raises(SlackCableError) as info:
        simulation.swing(robot_rpy, eq.zeta, 2.0, free_velocity=[20.0, 20.0])
    assert info.value.tensions.min() < 0
    traj = simulation.swing(robot_rpy, eq.zeta, 2.0, free_velocity=[20.0, 20.0], on_slack="stop")
    t_slack, cable = traj.slack
    assert 0 <= t_slack < 2.0 and 0 <= cable < robot_rpy.n_cables
    assert traj.t[-1] == pytest.approx(t_slack)
    assert traj.tensions[:-1].min() >= 0 and traj.tensions[-1, cable] < 0


def test_rkmk4_is_fourth_order(robot_rpy):
    eq = equilibrium(robot_rpy)
    start = initial_state(robot_rpy, eq.zeta, free_velocity=[0.05, -0.04])

    def final(dt):
        tr = simulation.simulate(
            robot_rpy, start.q, start.v_body, start.locked_lengths, 0.8, dt, method="rkmk4"
        )
        return tr.zeta[-1]

    ref = final(0.0005)
    e1, e2 = np.abs(final(0.02) - ref).max(), np.abs(final(0.01) - ref).max()
    assert e1 / e2 > 10  # 16 for order 4 (8 would be order 3)


def test_initial_offset_stays_on_the_manifold(robot_rpy):
    eq = equilibrium(robot_rpy)
    offset = [0.02, -0.01] if robot_rpy.name == "thesis" else [0.002, -0.001]
    start = initial_state(robot_rpy, eq.zeta, free_offset=offset)
    assert start.zeta[list(robot_rpy.controlled)] != pytest.approx(eq.zeta[[0, 1, 2, 5]])
    L = robot_rpy.inverse_kinematics(eq.zeta).lengths
    np.testing.assert_allclose(robot_rpy.inverse_kinematics(start.zeta).lengths, L, atol=1e-12)
    free = list(robot_rpy.free)
    np.testing.assert_allclose(start.zeta[free] - eq.zeta[free], offset, atol=1e-14)
    np.testing.assert_allclose(start.v_body, 0.0)


def test_excitation_twist_is_free(robot_rpy):
    eq = equilibrium(robot_rpy)
    start = initial_state(robot_rpy, eq.zeta, free_velocity=[0.1, 0.2])
    jac = robot_rpy.jacobians(start.zeta)
    np.testing.assert_allclose(jac.xi_lengths @ start.twist, 0.0, atol=1e-12)
    assert np.linalg.norm(start.twist) > 0.05


@pytest.mark.slow
def test_damped_motion_settles_at_the_static_equilibrium(robot_rpy):
    """Independent check of statics: a damped swing comes to rest at the DGS solution."""
    eq = equilibrium(robot_rpy)
    start = eq.zeta.copy()
    start[list(robot_rpy.free)] += 0.01
    lengths = robot_rpy.inverse_kinematics(start).lengths
    state = initial_state(robot_rpy, start, locked_lengths=lengths)
    damping = [4.0, 4.0, 4.0, 0.3, 0.3, 0.3]
    traj = simulation.simulate(robot_rpy, state.q, state.v_body, lengths, 8.0, damping=damping)
    dgs = statics.direct_geometrico_static(robot_rpy, lengths, guess=eq.zeta)
    assert dgs.converged
    np.testing.assert_allclose(traj.zeta[-1], dgs.zeta, atol=1e-7)
    np.testing.assert_allclose(traj.tensions[-1], dgs.tensions, rtol=1e-6)


def test_dominant_frequencies_of_synthetic_signal():
    t = np.arange(0, 10, 0.01)
    x = np.column_stack(
        [np.sin(2 * np.pi * 1.234 * t) + 0.3 * np.cos(2 * np.pi * 1.71 * t), 0.5 + 0.0 * t]
    )
    np.testing.assert_allclose(dominant_frequencies(t, x, 2), [1.234, 1.71], rtol=1e-8)
    with pytest.raises(ConfigurationError):
        dominant_frequencies(t[:5], x[:5], 1)


def test_offset_beyond_a_fold_is_reported():
    """The offset robot's (roll, pitch) chart folds a few mrad from this equilibrium."""
    import cdpr_pin
    from cdpr_pin.exceptions import ConvergenceError

    robot = cdpr_pin.embedded_robot("offset")
    eq = equilibrium(robot)
    with pytest.raises(ConvergenceError, match="fold"):
        initial_state(robot, eq.zeta, free_offset=[0.02, -0.01])


def test_bad_inputs(robot_rpy):
    with pytest.raises(ConfigurationError):
        LockedCableDynamics(robot_rpy, [1.0, 2.0])
    with pytest.raises(ConfigurationError):
        LockedCableDynamics(robot_rpy, np.ones(robot_rpy.n_cables), damping=-1.0)
    eq = equilibrium(robot_rpy)
    start = initial_state(robot_rpy, eq.zeta)
    with pytest.raises(ConfigurationError):
        simulation.simulate(robot_rpy, start.q, start.v_body, start.locked_lengths, 1.0, dt=0.0)
    with pytest.raises(ConfigurationError):
        simulation.simulate(
            robot_rpy, start.q, start.v_body, start.locked_lengths, 1.0, on_slack="x"
        )
    with pytest.raises(ConfigurationError):
        initial_state(robot_rpy, eq.zeta, free_velocity=[1.0, 2.0, 3.0])


def test_projection_keeps_lengths_with_a_coarse_step(robot_rpy):
    """With dt = 20 ms RK4 alone drifts; the projection still holds the lengths."""
    eq = equilibrium(robot_rpy)
    start = initial_state(robot_rpy, eq.zeta, free_velocity=[0.05, -0.04])
    traj = simulation.simulate(
        robot_rpy, start.q, start.v_body, start.locked_lengths, 2.0, dt=0.02, method="rkmk4"
    )
    assert traj.projections > 0
    assert np.abs(traj.lengths - traj.locked_lengths).max() <= 1e-9


def test_dop853_equals_rkmk4_and_holds_the_constraints(robot_rpy):
    """The adaptive DOP853 (default) and the 1 ms RKMK4 integrate the same motion; DOP853's
    samples lie on the constraints to rounding and its energy drift is smaller."""
    eq = equilibrium(robot_rpy)
    start = initial_state(robot_rpy, eq.zeta, free_velocity=[0.05, -0.04])
    args = (robot_rpy, start.q, start.v_body, start.locked_lengths, 3.0)
    fast = simulation.simulate(*args, progress=lambda k, n: None)
    ref = simulation.simulate(*args, method="rkmk4")
    assert fast.ok and fast.status == "completed" and len(fast.t) == len(ref.t) == 3001
    np.testing.assert_allclose(fast.zeta, ref.zeta, atol=5e-9)  # RKMK4 1 ms: ~1e-9 error
    np.testing.assert_allclose(fast.tensions, ref.tensions, atol=1e-6)
    np.testing.assert_allclose(fast.v_body_dot, ref.v_body_dot, atol=1e-6)
    assert np.abs(fast.lengths - fast.locked_lengths).max() <= 1e-14
    assert np.ptp(fast.energy) <= np.ptp(ref.energy) * 1.5
    with pytest.raises(ConfigurationError):
        simulation.simulate(*args, method="euler")


def test_twist_and_impulse_excitations(robot_rpy, rng):
    eq = equilibrium(robot_rpy)
    jac = robot_rpy.jacobians(eq.zeta)
    basis = robot_rpy.free_controlled(eq.zeta).free_twist_basis
    free = basis @ np.array([0.1, -0.05])
    # a free twist is kept as is; the constrained part of an arbitrary twist is removed
    start = initial_state(robot_rpy, eq.zeta, twist=free + jac.xi_lengths.T @ [1, 2, 3, 4])
    np.testing.assert_allclose(jac.xi_lengths @ start.twist, 0.0, atol=1e-12)
    np.testing.assert_allclose(start.twist, free + basis @ np.linalg.lstsq(
        basis, jac.xi_lengths.T @ [1, 2, 3, 4], rcond=None)[0], atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(initial_state(robot_rpy, eq.zeta, twist=free).twist, free)
    # impulse: constrained velocity jump minimizes the kinetic-energy metric distance
    iota = rng.normal(size=6) * 0.01
    imp = initial_state(robot_rpy, eq.zeta, impulse=iota)
    np.testing.assert_allclose(jac.xi_lengths @ imp.twist, 0.0, atol=1e-12)
    dyn = LockedCableDynamics(robot_rpy, imp.locked_lengths)
    R = robot_rpy.orientation.matrix(imp.zeta[3:])
    iota_b = np.concatenate([R.T @ iota[:3], R.T @ iota[3:]])
    # Gauss: M dv - iota_b is a cable reaction J^T lambda  =>  orthogonal to free motions
    B_b = np.vstack([R.T @ basis[:3], R.T @ basis[3:]])
    np.testing.assert_allclose(B_b.T @ (dyn.M @ imp.v_body - iota_b), 0.0, atol=1e-12)
    with pytest.raises(ConfigurationError):
        initial_state(robot_rpy, eq.zeta, impulse=[1.0, 2.0])
