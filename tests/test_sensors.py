"""Sensor models: noise distributions and bounds, increments, roll/pitch in the RPY sense."""

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.experiments import sensors
from cdpr_pin.kinematics.orientation import get

DEG = np.pi / 180


def test_absolute_swivel_uniform_within_amplitude():
    rng = np.random.default_rng(0)
    sigma = np.linspace(-3, 3, 20000).reshape(-1, 4)
    meas = sensors.absolute_swivel(sigma, 0.5 * DEG, rng)
    err = meas - sigma
    assert np.abs(err).max() <= 0.5 * DEG
    assert np.abs(err).max() > 0.49 * DEG
    # uniform on [-a, a]: mean 0, standard deviation a / sqrt(3)
    assert abs(err.mean()) < 0.01 * DEG
    assert err.std() == pytest.approx(0.5 * DEG / np.sqrt(3), rel=0.02)


def test_incremental_swivel_starts_at_zero_and_unwraps():
    rng = np.random.default_rng(1)
    sigma = np.column_stack([np.linspace(3.0, 3.3, 50), np.full(50, -1.0)])
    sigma = np.angle(np.exp(1j * sigma))  # wrapped through +-pi
    meas = sensors.incremental_swivel(sigma, 0.5 * DEG, rng)
    np.testing.assert_array_equal(meas[0], 0.0)
    true_increment = np.column_stack([np.linspace(0, 0.3, 50), np.zeros(50)])
    assert np.abs(meas - true_increment).max() <= 0.5 * DEG
    exact = sensors.incremental_swivel(sigma, 0.0, rng)
    np.testing.assert_allclose(exact, true_increment, atol=1e-12)


def test_winch_length_changes():
    rng = np.random.default_rng(2)
    L = np.array([[1.0, 2.0], [1.1, 1.9], [0.95, 2.2]])
    dl = sensors.winch_length_changes(L, 0.004, rng)
    np.testing.assert_array_equal(dl[0], 0.0)
    assert np.abs(dl - (L - L[0])).max() <= 0.004
    assert np.abs(dl[1:] - (L[1:] - L[0])).min() > 0


def test_inclinometers_are_rpy_roll_pitch_for_any_parametrization():
    rng = np.random.default_rng(3)
    rpy = rng.uniform(-0.4, 0.4, (200, 3))
    R = get("rpy").matrix(rpy)
    for name in ("tilt_torsion", "tait_bryan", "euler_zyz"):
        eps = get(name).from_matrix(R)
        np.testing.assert_allclose(sensors.roll_pitch(get(name).matrix(eps)), rpy[:, :2])
    # gravity direction in the platform frame depends only on roll and pitch
    R_yawed = get("rpy").matrix(rpy * [1, 1, 0])
    np.testing.assert_allclose(R.swapaxes(1, 2)[:, :, 2], R_yawed.swapaxes(1, 2)[:, :, 2])
    big = rng.uniform(-0.4, 0.4, (20000, 3))
    err = sensors.inclinometers(get("rpy").matrix(big), 0.2 * DEG, rng) - big[:, :2]
    assert err.std() == pytest.approx(0.2 * DEG, rel=0.03)
    assert abs(err.mean()) < 0.01 * DEG


def test_seeded_and_reproducible():
    sigma = np.zeros((10, 4))
    a = sensors.absolute_swivel(sigma, 0.01, np.random.default_rng(7))
    b = sensors.absolute_swivel(sigma, 0.01, np.random.default_rng(7))
    c = sensors.absolute_swivel(sigma, 0.01, np.random.default_rng(8))
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_sample_indices():
    t = np.arange(0, 2.0005, 0.001)
    idx = sensors.sample_indices(t, 100.0, 201)
    np.testing.assert_allclose(t[idx], np.arange(201) * 0.01, atol=1e-12)
    with pytest.raises(ConfigurationError):
        sensors.sample_indices(t, 100.0, 202)  # beyond the simulated motion
    with pytest.raises(ConfigurationError):
        sensors.sample_indices(t, 300.0, 10)  # not a multiple of dt


def test_suite_measure_columns_and_truth():
    robot = cdpr_pin.thesis_robot()
    rng = np.random.default_rng(4)
    zeta = robot.home_pose + np.zeros((6, 6))
    zeta[:, 3] = np.linspace(0, 0.05, 6)
    segment = np.array([0, 0, 0, 1, 1, 1])
    L = np.array([robot.inverse_kinematics(zeta[0]).lengths] * 2)
    L[1] += 0.1
    exact = sensors.SensorSuite(
        encoders="absolute", swivel_error=0.0, length_error=0.0, inclinometer_sd=0.0
    )
    log = exact.measure(robot, np.arange(6) * 0.01, segment, zeta, L, rng)
    assert log.swivel_increments is None
    np.testing.assert_allclose(log.swivel, robot.inverse_kinematics_batch(zeta).swivel)
    np.testing.assert_allclose(log.segment_length_changes(), [[0, 0, 0, 0], [0.1] * 4])
    np.testing.assert_allclose(log.roll_pitch[:, 0], zeta[:, 3], atol=1e-12)
    noisy = sensors.SensorSuite(inclinometer_sd=None, winch_encoders=False)
    log = noisy.measure(robot, np.arange(6) * 0.01, segment, zeta, L, rng)
    assert log.swivel is None and log.roll_pitch is None and log.length_changes is None
    np.testing.assert_array_equal(log.swivel_increments[0], 0.0)


def test_bad_sensor_options():
    with pytest.raises(ConfigurationError):
        sensors.SensorSuite(encoders="optical")
    with pytest.raises(ConfigurationError):
        sensors.SensorSuite.from_dict({"swivel_err": 0.1})
    with pytest.raises(ConfigurationError):
        sensors.absolute_swivel(np.zeros((2, 2)), -1.0, np.random.default_rng(0))
    with pytest.raises(ConfigurationError):
        sensors.inclinometers(np.eye(3)[None], -0.1, np.random.default_rng(0))


def test_accelerometer_inclinometer_against_finite_differences(robot_rpy):
    """Specific force at the COG from twice-differentiated COG positions of a swing."""
    from cdpr_pin import simulation, statics

    robot = robot_rpy
    home = robot.home_pose
    eq = statics.inverse_geometrico_static(robot, home[list(robot.controlled)], guess=home)
    amplitude = 0.5 if robot.name == "thesis" else 0.05
    traj = simulation.swing(robot, eq.zeta, 1.0, free_velocity=[amplitude, -0.8 * amplitude])
    R = robot.orientation.matrix(traj.zeta[:, 3:])
    p_G = traj.q[:, :3] + R @ robot.platform.p_PG
    dt = traj.t[1] - traj.t[0]
    a_G = (-p_G[:-4] + 16 * p_G[1:-3] - 30 * p_G[2:-2] + 16 * p_G[3:-1] - p_G[4:]) / (12 * dt**2)
    f = np.einsum("Nji,Nj->Ni", R[2:-2], a_G - robot.platform.gravity)
    expected = np.column_stack(
        [np.arctan2(f[:, 1], f[:, 2]), np.arctan2(-f[:, 0], np.hypot(f[:, 1], f[:, 2]))]
    )
    model = sensors.specific_force_tilt(
        R, traj.v_body, traj.v_body_dot, robot.platform.p_PG, robot.platform.gravity
    )
    np.testing.assert_allclose(model[2:-2], expected, atol=1e-6)
    # at rest it reads the true roll and pitch
    rest = sensors.specific_force_tilt(
        R, 0 * traj.v_body, 0 * traj.v_body, [0.1, 0.2, 0.3], robot.platform.gravity
    )
    np.testing.assert_allclose(rest, sensors.roll_pitch(R), atol=1e-12)
    if robot.name == "thesis":  # on a 2 deg swing the error dwarfs the 0.2 deg noise
        assert np.degrees(np.abs(model - sensors.roll_pitch(R)).max()) > 0.5


def test_suite_accelerometer_model_needs_motion():
    robot = cdpr_pin.thesis_robot()
    suite = sensors.SensorSuite(inclinometer_model="accelerometer", inclinometer_sd=0.0)
    zeta = np.tile(robot.home_pose, (3, 1))
    L = robot.inverse_kinematics(robot.home_pose).lengths[None]
    args = (robot, [0.0, 0.01, 0.02], [0, 0, 0], zeta, L, np.random.default_rng(0))
    with pytest.raises(ConfigurationError, match="motion"):
        suite.measure(*args)
    log = suite.measure(*args, motion=(np.zeros((3, 6)), np.zeros((3, 6))))
    np.testing.assert_allclose(log.roll_pitch, 0.0, atol=1e-12)
    with pytest.raises(ConfigurationError):
        sensors.SensorSuite(inclinometer_model="magic")


def test_imu_attitude_reads_rpy_angles_with_noise():
    from cdpr_pin.experiments.sensors import imu_attitude
    from cdpr_pin.kinematics.orientation import get

    rpy = np.array([[0.1, -0.2, 3.1], [0.0, 0.05, -3.1]])
    R = get("rpy").matrix(rpy)
    np.testing.assert_allclose(imu_attitude(R, 0.0, np.random.default_rng(0)), rpy, atol=1e-12)
    noisy = imu_attitude(R, 0.01, np.random.default_rng(0))
    assert np.all(np.abs(noisy) <= np.pi) and 0 < np.abs(noisy[:, :2] - rpy[:, :2]).max() < 0.05
    with pytest.raises(ConfigurationError, match="IMU"):
        imu_attitude(R, -1.0, np.random.default_rng(0))
