"""Building blocks of ml_dynamic: complex-step safe kinematics, body terms vs Pinocchio, KKT
accelerations and sampled motion vs the package's simulator, sensors, chart."""

import numpy as np
import pytest
from fd import directional

import cdpr_pin
from cdpr_pin.calibration.dynamic import body, chart, integrate, sensors
from cdpr_pin.calibration.dynamic.bounds import perturbed_robot
from cdpr_pin.calibration.dynamic.dynamics import FreeMotion, MotionParameters, cable_model
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.experiments import sensors as exp_sensors
from cdpr_pin.kinematics import cables
from cdpr_pin.kinematics import complex_step as cs
from cdpr_pin.simulation import LockedCableDynamics
from cdpr_pin.simulation.dynamics import quaternion_matrix


def random_state(robot, rng):
    zeta = robot.home_pose.copy()
    zeta[:3] += rng.uniform(-0.1, 0.1, 3)
    zeta[3:] += rng.uniform(-0.1, 0.1, 3)
    return robot.configuration(zeta), rng.normal(0.0, 0.5, 6)


@pytest.fixture(scope="module")
def heavy_offset(robot_rpy):
    """The robot with the COG off P and an anisotropic inertia (mass properties matter)."""
    return perturbed_robot(robot_rpy, [0.01, -0.02, 0.03], [1.1, 0.9, 1.05])


def test_complex_step_functions_are_numpy_for_real_input(rng):
    x, y = rng.normal(size=50), rng.normal(size=50)
    c = rng.uniform(-0.9, 0.9, 50)
    assert np.array_equal(cs.atan2(y, x), np.arctan2(y, x))
    assert np.array_equal(cs.hypot(x, y), np.hypot(x, y))
    assert np.array_equal(cs.arccos(c), np.arccos(c))
    assert cs.as_float(x) is x and cs.as_float([1, 2]).dtype == float
    dx, dy, dc = rng.normal(size=(3, 50))
    zx, zy, zc = x + 1j * cs.STEP * dx, y + 1j * cs.STEP * dy, c + 1j * cs.STEP * dc
    np.testing.assert_allclose(cs.tangent(cs.atan2(zy, zx)), (x * dy - y * dx) / (x**2 + y**2))
    np.testing.assert_allclose(cs.tangent(cs.hypot(zx, zy)), (x * dx + y * dy) / np.hypot(x, y))
    np.testing.assert_allclose(cs.tangent(cs.arccos(zc)), -dc / np.sqrt(1 - c**2))
    assert np.array_equal(np.real(cs.atan2(zy, zx)), np.arctan2(y, x))


def test_cable_reference_carries_exact_tangents(robot_rpy, rng):
    """Complex anchors through kinematics.cables: real parts equal the real call, tangents
    equal central differences (swivel, tangency, lengths, unit vectors)."""
    pul = robot_rpy.pulleys
    _, p_WA = robot_rpy.anchors_batch(robot_rpy.home_pose + rng.uniform(-0.1, 0.1, (5, 6)))
    d = rng.normal(size=p_WA.shape)

    def geom(a):
        return cables.geometry(a, pul.p_WD, pul.R_WD, pul.radius)

    z = geom(p_WA + 1j * cs.STEP * d)
    real = geom(p_WA)
    for name in ("swivel", "tangency", "lengths", "t", "n", "u", "w"):
        np.testing.assert_allclose(np.real(getattr(z, name)), getattr(real, name), atol=1e-15)
        fd = directional(lambda a, name=name: getattr(geom(a), name), p_WA, d)
        np.testing.assert_allclose(cs.tangent(getattr(z, name)), fd, atol=1e-8)


def test_batched_cable_state_carries_exact_tangents(robot_rpy, rng):
    """Lengths, body Jacobian and drift of LockedCableDynamics.cables_batch (the cable terms of
    the dynamic model) with complex-step states, against central differences."""
    dyn = cable_model(robot_rpy)
    q, v = random_state(robot_rpy, rng)
    x = np.concatenate([q, v])
    d = rng.normal(size=13)
    z = x + 1j * cs.STEP * d
    c = dyn.cables_batch(z[None, :7], z[None, 7:])

    def state(y, name):
        return getattr(dyn.cables_batch(y[None, :7], y[None, 7:]), name)

    for name in ("lengths", "J", "drift"):
        fd = directional(lambda y, name=name: state(y, name), x, d)
        np.testing.assert_allclose(cs.tangent(getattr(c, name)), fd, atol=1e-8)


def test_mass_matrix_and_bias_forces_match_pinocchio(heavy_offset, rng):
    mp = body.MassProperties.of_robot(heavy_offset)
    M = mp.mass_matrix
    assert not np.allclose(M[:3, 3:], 0.0)  # COG off P: coupled blocks are exercised
    for _ in range(3):
        q, v = random_state(heavy_offset, rng)
        np.testing.assert_allclose(M, heavy_offset.platform.mass_matrix(q), atol=1e-12)
        R = quaternion_matrix(q)
        h = body.bias_forces(mp.mass, mp.p_PG, M, v, R.T @ heavy_offset.platform.gravity)
        np.testing.assert_allclose(h, heavy_offset.platform.nonlinear_effects(q, v), atol=1e-12)


def test_inertia_parametrization_is_physical(robot_rpy, rng):
    I_G = robot_rpy.platform.I_G
    p = body.inertia_parameters(I_G)
    np.testing.assert_allclose(body.inertia_from_parameters(p), I_G, atol=1e-15)
    for params in rng.normal(0.0, 2.0, (200, 6)):  # any parameter vector is physical
        moments = np.linalg.eigvalsh(body.inertia_from_parameters(params))
        assert moments.min() > 0 and 2 * moments.max() < moments.sum()
    with pytest.raises(ConfigurationError, match="triangle inequality"):
        body.inertia_parameters(np.diag([1.0, 1.0, 2.5]))
    with pytest.raises(ConfigurationError, match="symmetric"):
        body.inertia_parameters(np.array([[1.0, 0.1, 0], [0, 1, 0], [0, 0, 1]]))


def test_platform_with_other_mass_properties(robot_rpy):
    pl = robot_rpy.platform
    other = pl.with_mass_properties([0.01, 0.0, -0.02], 2.0 * pl.I_G)
    np.testing.assert_allclose(other.p_PG, [0.01, 0.0, -0.02])
    np.testing.assert_allclose(other.I_G, 2.0 * pl.I_G)
    assert other.mass == pl.mass
    np.testing.assert_allclose(other.p_PA, pl.p_PA)
    np.testing.assert_allclose(pl.with_mass_properties().I_G, pl.I_G)


def _free_motion(robot, L, baumgarte=0.0, damping=0.0):
    mp = body.MassProperties.of_robot(robot)
    params = MotionParameters(L[None], mp.p_PG[None], mp.I_G[None], np.array([damping]),
                              mp.mass, robot.platform.gravity)  # fmt: skip
    return FreeMotion(cable_model(robot), params, baumgarte)


def test_kkt_accelerations_match_the_simulator(heavy_offset, rng):
    q, v = random_state(heavy_offset, rng)
    ref = LockedCableDynamics(heavy_offset, np.ones(heavy_offset.n_cables))
    ref = LockedCableDynamics(heavy_offset, ref.cables(q).lengths)
    a, tau, _ = _free_motion(heavy_offset, ref.locked_lengths).accelerations(
        np.concatenate([q, v])[None]
    )
    a_ref, tau_ref, _ = ref.accelerations(q, v)
    np.testing.assert_allclose(a[0], a_ref, atol=1e-10)
    np.testing.assert_allclose(tau[0], tau_ref, atol=1e-10)
    # Rayleigh damping: the generalized force -beta M v_b in the same KKT system
    damped = _free_motion(heavy_offset, ref.locked_lengths, damping=0.3)
    f = -heavy_offset.platform.nonlinear_effects(q, v) - 0.3 * ref.M @ v
    J, drift = ref.cables(q, v).J, ref.cables(q, v).drift
    MiJt = ref.M_inv @ J.T
    tau_d = np.linalg.solve(J @ MiJt, J @ ref.M_inv @ f + drift)
    a_d = ref.M_inv @ f - MiJt @ tau_d
    np.testing.assert_allclose(damped.accelerations(np.concatenate([q, v])[None])[0][0], a_d,
                               atol=1e-10)  # fmt: skip


def test_sampled_motion_matches_the_package_simulator():
    """RK4 at 1 and 4 substeps per 10 ms sample vs the DOP853 simulator (2 s swing): fourth
    order (errors / 4^4)."""
    from cdpr_pin import simulation, statics

    robot = cdpr_pin.thesis_robot()
    eq = statics.inverse_geometrico_static(robot, [0.3, 0.2, -1.2, 0.0])
    traj = simulation.swing(robot, eq.zeta, 2.0, free_velocity=[0.5, -0.4], dt=0.01)
    fm = _free_motion(robot, traj.locked_lengths, baumgarte=20.0)
    x0 = np.concatenate([traj.q[0], traj.v_body[0]])[None]
    for substeps, tol_p, tol_v in ((1, 1e-6, 1e-4), (4, 1e-8, 1e-6)):
        s = integrate.sample(fm, x0, 201, 0.01, substeps)
        np.testing.assert_allclose(s.x[0, :, :3], traj.q[:, :3], atol=tol_p)
        np.testing.assert_allclose(s.x[0, :, 7:], traj.v_body, atol=tol_v)
        np.testing.assert_allclose(s.v_dot[0], traj.v_body_dot, atol=10 * tol_v)


def test_predicted_sensors_are_the_package_sensor_models(robot_rpy, rng):
    Q = np.array([random_state(robot_rpy, rng)[0] for _ in range(4)])
    V, A = rng.normal(0, 0.5, (4, 6)), rng.normal(0, 2.0, (4, 6))
    x = np.concatenate([Q, V], axis=1)
    R = quaternion_matrix(Q)
    zeta = np.array([robot_rpy.pose_from_configuration(q) for q in Q])
    ik = robot_rpy.inverse_kinematics_batch(zeta)
    np.testing.assert_allclose(sensors.swivel_angles(robot_rpy, x), ik.swivel, atol=1e-12)
    g = robot_rpy.platform.gravity
    ideal = sensors.tilt(x, A, "ideal", None, g)
    np.testing.assert_allclose(ideal, exp_sensors.roll_pitch(R), atol=1e-14)
    acc = sensors.tilt(x, A, "accelerometer", [0.01, 0.02, -0.03], g)
    ref = exp_sensors.specific_force_tilt(R, V, A, [0.01, 0.02, -0.03], g)
    np.testing.assert_allclose(acc, ref, atol=1e-15)


def test_chart_states_lie_on_the_manifold(heavy_offset, rng):
    dyn = cable_model(heavy_offset)
    q, v = random_state(heavy_offset, rng)
    L = dyn.cables_batch(q[None]).lengths + rng.uniform(-2e-3, 2e-3, (1, heavy_offset.n_cables))
    W = body.MassProperties.of_robot(heavy_offset).mass_matrix
    c = chart.make_chart(dyn, np.concatenate([q, v])[None], W)
    np.testing.assert_allclose(np.einsum("kif,ij,kjg->kfg", c.B, W, c.B)[0], np.eye(2), atol=1e-12)
    u, u_dot = rng.normal(0, 0.02, (1, 2)), rng.normal(0, 0.3, (1, 2))
    x0, _ = chart.initial_states(dyn, c, np.arange(1), u, u_dot, L)
    cs0 = dyn.cables_batch(x0[:, :7], x0[:, 7:])
    np.testing.assert_allclose(cs0.lengths, L, atol=1e-13)
    np.testing.assert_allclose(cs0.J @ x0[0, 7:], 0.0, atol=1e-13)
    moved, u_dot_new = chart.recentre(dyn, c, x0)  # the same state at u = 0 of the new chart
    x1, _ = chart.initial_states(dyn, moved, np.arange(1), np.zeros((1, 2)), u_dot_new, L)
    np.testing.assert_allclose(x1, x0, atol=1e-12)


def test_prior_draw_robot_follows_the_estimators_prior(robot_rpy):
    """Truths drawn from the CAD-type prior: physical, never the nominal values, and spread
    as the prior rows of the estimator assume (COG sd, unit-sd log-Cholesky deviations)."""
    from cdpr_pin.calibration.dynamic.bounds import prior_draw_robot

    pl, rng = robot_rpy.platform, np.random.default_rng(5)
    nominal = body.inertia_parameters(pl.I_G)
    sds = body.inertia_prior_sds(nominal, 0.04)
    cog, z = [], []
    for _ in range(300):
        draw = prior_draw_robot(robot_rpy, 2e-3, 0.04, rng).platform
        cog.append(draw.p_PG - pl.p_PG)
        z.append((body.inertia_parameters(draw.I_G) - nominal) / sds)
        assert draw.mass == pl.mass
    cog, z = np.array(cog), np.array(z)
    assert np.all(np.abs(cog).max(axis=1) > 0) and np.all(np.abs(z).max(axis=1) > 0)
    np.testing.assert_allclose(cog.std(axis=0), 2e-3, rtol=0.15)
    np.testing.assert_allclose(z.std(axis=0), 1.0, rtol=0.15)
    with pytest.raises(ConfigurationError, match="inertia_prior_sd"):
        prior_draw_robot(robot_rpy, 2e-3, 0.0, rng)
