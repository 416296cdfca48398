"""Bounded measurement noise: DK errors within the first-order bounds of Eqs. 4.46-4.47 and
4.61-4.62 (issue 4, "what it must show" 2). The bounds come from cdpr_pin.sensitivity and are
cross-checked against the linearisation ``dzeta_c = J_c^-1 (dtheta - J_f dzeta_f)`` here."""

import numpy as np
import pytest
from test_dk_poses import equilibrium_poses

import cdpr_pin
from cdpr_pin import sensitivity
from cdpr_pin.dk.solver import direct_kinematics
from cdpr_pin.sensitivity.norms import norm_inf_2

# robot, measured, d theta_max [m or rad], d zeta_f,max [rad]. Thesis robot + lengths: 1 mm and
# the thesis's 0.2 deg inclinometer bound (first-order bounds ~3 mm / 1 deg). The two
# ill-conditioned cases (offset + lengths, thesis + swivel) have first-order yaw bounds of
# 16-48 deg / 3-27 deg at such noise, where the linearisation (and even the existence of a
# solution of the noisy square system) fails; they are tested at bounds giving < ~2 deg.
CASES = [
    ("thesis", "lengths", 1e-3, np.radians(0.2)),
    ("offset", "lengths", 5e-5, np.radians(0.01)),
    ("thesis", "swivel", np.radians(0.002), np.radians(0.01)),
]
# Allowed excess of the ratio over 1 (second-order terms): small for the well-conditioned case,
# a few % where the solution curves strongly (near folds of the DK).
SECOND_ORDER = {"thesis-lengths": 0.02, "offset-lengths": 0.10, "thesis-swivel": 0.10}


def local_bounds(robot, zeta, measured, d_theta, d_tilt):
    """Eqs. 4.46-4.47 / 4.61-4.62 from J_c, J_f (RPY) with the exact ||.||_inf,2 norms."""
    jac = robot.jacobians(zeta)  # robot in RPY: columns x, y, z, roll, pitch, yaw
    J = jac.lengths if measured == "lengths" else jac.swivel
    J_c, J_f = J[:, [0, 1, 2, 5]], J[:, [3, 4]]
    M = np.linalg.inv(J_c)
    N = -M @ J_f
    position = norm_inf_2(M[:3]) * d_theta + norm_inf_2(N[:3]) * d_tilt
    yaw = norm_inf_2(M[3:]) * d_theta + norm_inf_2(N[3:]) * d_tilt
    return position, yaw


def noise_draws(rng, count, size, bound):
    """Half uniform in the box, half at random vertices (where the worst cases are)."""
    draws = rng.uniform(-bound, bound, (count, size))
    draws[count // 2 :] = bound * rng.choice([-1.0, 1.0], (count - count // 2, size))
    return draws


def max_ratios(robot, measured, d_theta, d_tilt_max, n_poses=12, n_draws=16, seed=0):
    rng = np.random.default_rng(seed)
    worst, failed = [0.0, 0.0], 0
    for zeta in equilibrium_poses(robot, n_poses):
        pos_bound, yaw_bound = sensitivity.max_errors(
            robot, zeta, measured=measured, measurement_bound=d_theta, tilt_bound=d_tilt_max
        )
        ik = robot.inverse_kinematics(zeta)
        exact = ik.lengths if measured == "lengths" else ik.swivel
        d_meas = noise_draws(rng, n_draws, robot.n_cables, d_theta)
        d_tilt = noise_draws(rng, n_draws, 2, d_tilt_max)
        for dm, dt in zip(d_meas, d_tilt):
            res = direct_kinematics(
                robot, zeta, **{measured: exact + dm}, roll_pitch=zeta[3:5] + dt
            )
            if not res.converged:  # noisy square system near a fold: flagged, no solution
                failed += 1
                continue
            pos_err = np.linalg.norm(res.zeta[:3] - zeta[:3])
            yaw_err = abs(res.zeta[5] - zeta[5])
            worst[0] = max(worst[0], pos_err / pos_bound)
            worst[1] = max(worst[1], yaw_err / yaw_bound)
    return worst[0], worst[1], failed / (n_poses * n_draws)


@pytest.mark.parametrize(("name", "measured", "d_theta", "d_tilt"), CASES)
def test_errors_within_first_order_bounds(name, measured, d_theta, d_tilt):
    """Largest error/bound ratio <= 1 + second-order terms; the few noisy square systems
    without a solution (near folds) are flagged as not converged."""
    robot = cdpr_pin.embedded_robot(name)
    pos_ratio, yaw_ratio, failed = max_ratios(robot, measured, d_theta, d_tilt)
    limit = 1.0 + SECOND_ORDER[f"{name}-{measured}"]
    assert pos_ratio <= limit and yaw_ratio <= limit
    assert failed <= (0.0 if name == "thesis" and measured == "lengths" else 0.05)
    assert pos_ratio > 0.3 and yaw_ratio > 0.3  # the vertex draws come close to the bound


@pytest.mark.parametrize(("name", "measured", "d_theta", "d_tilt"), CASES)
def test_sensitivity_bounds_equal_local_linearisation(name, measured, d_theta, d_tilt):
    robot = cdpr_pin.embedded_robot(name)
    for zeta in equilibrium_poses(robot, 4):
        expected = local_bounds(robot, zeta, measured, d_theta, d_tilt)
        got = sensitivity.max_errors(
            robot, zeta, measured=measured, measurement_bound=d_theta, tilt_bound=d_tilt
        )
        np.testing.assert_allclose(got, expected, rtol=1e-9)


def test_vertex_noise_reaches_the_yaw_bound_to_first_order():
    """With the worst-case sign pattern and small bounds the yaw error equals the bound."""
    robot = cdpr_pin.embedded_robot("thesis")
    zeta = equilibrium_poses(robot, 1)[0]
    d_l, d_f = 1e-5, 1e-5
    jac = robot.jacobians(zeta)
    M = np.linalg.inv(jac.lengths[:, [0, 1, 2, 5]])
    N = -M @ jac.lengths[:, [3, 4]]
    s_l, s_f = np.sign(M[3]), np.sign(N[3])
    ik = robot.inverse_kinematics(zeta)
    res = direct_kinematics(
        robot, zeta, lengths=ik.lengths + d_l * s_l, roll_pitch=zeta[3:5] + d_f * s_f
    )
    bound = sensitivity.max_errors(robot, zeta, measurement_bound=d_l, tilt_bound=d_f)[1]
    assert abs(res.zeta[5] - zeta[5]) == pytest.approx(bound, rel=1e-3)
