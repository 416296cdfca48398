"""Sensitivity indices (thesis Ch. 4) against brute force on both embedded robots.

Brute force 1: the unit cube of errors propagated through the linearisation (dense samples and
all vertices) gives the induced norms. Brute force 2: perturb the measurements, re-solve the
exact direct kinematics (Newton on [x, y, z, yaw] with finite-difference Jacobians of
``robot.inverse_kinematics``, independent of the closed forms) and take displacement / error.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from conftest import random_poses
from fd import directional, jacobian

import cdpr_pin
from cdpr_pin import sensitivity
from cdpr_pin.exceptions import ConfigurationError, SingularPoseError
from cdpr_pin.kinematics.orientation import get as get_parametrization

RPY = get_parametrization("rpy")
CONTROLLED = [0, 1, 2, 5]
TILT = [3, 4]
VERTICES4 = np.array(list(itertools.product((-1.0, 1.0), repeat=4)))
VERTICES2 = np.array(list(itertools.product((-1.0, 1.0), repeat=2)))


def measure(robot, zeta_rpy, measured):
    """Exact measured variables of an RPY pose on a robot of any parametrization."""
    zeta = zeta_rpy.copy()
    zeta[3:] = robot.orientation.from_matrix(RPY.matrix(zeta_rpy[3:]))
    return getattr(robot.inverse_kinematics(zeta), measured)


def solve_dk(robot, target, tilt, guess, measured, tol=1e-15):
    """Newton on zeta_c = [x, y, z, yaw] with roll/pitch fixed; FD Jacobian (no closed form)."""
    zeta = guess.copy()
    zeta[TILT] = tilt

    def of_controlled(zc):
        pose = zeta.copy()
        pose[CONTROLLED] = zc
        return measure(robot, pose, measured)

    for _ in range(30):
        residual = measure(robot, zeta, measured) - target
        if np.max(np.abs(residual)) < tol:
            return zeta
        J = jacobian(of_controlled, zeta[CONTROLLED], h=1e-7)
        zeta[CONTROLLED] -= np.linalg.solve(J, residual)
    raise AssertionError(f"test Newton did not converge, residual {residual}")


def fd_indices(robot, zeta_rpy, measured, h):
    """Brute-force indices: max over error vertices of displacement / error (central FD)."""
    target = measure(robot, zeta_rpy, measured)
    tilt = zeta_rpy[TILT]

    def ratios(perturb, vertices):
        dp, dpsi = [], []
        for s in vertices:  # the derivative of the exact DK along the error vertex s
            delta = directional(
                lambda e: solve_dk(robot, *perturb(e), zeta_rpy, measured), np.zeros(len(s)), s, h
            )
            dp.append(np.linalg.norm(delta[:3]))
            dpsi.append(abs(delta[5]))
        return max(dp), max(dpsi)

    return (
        *ratios(lambda e: (target + e, tilt), VERTICES4),
        *ratios(lambda e: (target, tilt + e), VERTICES2),
    )


@pytest.mark.parametrize("measured", ["lengths", "swivel"])
def test_indices_equal_finite_difference_direct_kinematics(robot_rpy, rng, measured):
    if measured == "swivel" and robot_rpy.name == "offset":
        # all swivel axes vertical: a vertical translation moves no swivel angle
        with pytest.raises(SingularPoseError):
            sensitivity.indices(robot_rpy, random_poses(robot_rpy, rng, 1)[0], measured)
        return
    for zeta in random_poses(robot_rpy, rng, 3):
        idx = sensitivity.indices(robot_rpy, zeta, measured)
        h = 1e-8
        brute = fd_indices(robot_rpy, zeta, measured, h)
        got = (idx.position, idx.yaw, idx.position_tilt, idx.yaw_tilt)
        np.testing.assert_allclose(got, brute, rtol=1e-4, atol=1e-6)


def test_indices_equal_dense_cube_sampling(robot_rpy, rng):
    samples = rng.uniform(-1.0, 1.0, (20000, 4))
    for zeta in random_poses(robot_rpy, rng, 4):
        idx = sensitivity.indices(robot_rpy, zeta)
        for M, value in ((idx.M_position, idx.position), (idx.M_yaw, idx.yaw)):
            inner = np.linalg.norm(samples @ M.T, axis=1).max()
            corner = np.linalg.norm(VERTICES4 @ M.T, axis=1).max()
            assert inner <= value * (1 + 1e-12)
            assert inner >= 0.8 * value
            assert corner == pytest.approx(value, rel=1e-12)
        for N, value in ((idx.N_position, idx.position_tilt), (idx.N_yaw, idx.yaw_tilt)):
            corner = np.linalg.norm(VERTICES2 @ N.T, axis=1).max()
            assert corner == pytest.approx(value, rel=1e-12, abs=1e-15)


def test_linearization_is_eq_4_6(robot_rpy, rng):
    """J_c M = I and J_c N = -J_f; J_c is the FD Jacobian of the lengths in RPY."""
    zeta = random_poses(robot_rpy, rng, 1)[0]
    lin = sensitivity.linearization(robot_rpy, zeta)
    np.testing.assert_allclose(lin.J_c @ lin.M, np.eye(4), atol=1e-10)
    np.testing.assert_allclose(lin.J_c @ lin.N, -lin.J_f, atol=1e-10)
    J = jacobian(lambda z: measure(robot_rpy, z, "lengths"), zeta, h=1e-7)
    np.testing.assert_allclose(lin.J_c, J[:, CONTROLLED], atol=1e-7)
    np.testing.assert_allclose(lin.J_f, J[:, TILT], atol=1e-7)


def test_indices_do_not_depend_on_the_parametrization(any_robot, rng):
    """Built in RPY whatever the robot's parametrization: same pose, same indices."""
    rpy_robot = cdpr_pin.embedded_robot(any_robot.name)
    for zeta in random_poses(any_robot, rng, 3):
        zeta_rpy = sensitivity.rpy_poses(any_robot, zeta)
        for measured in ("lengths", "swivel"):
            if measured == "swivel" and any_robot.name == "offset":
                continue
            a = sensitivity.indices(any_robot, zeta, measured).as_dict()
            b = sensitivity.indices(rpy_robot, zeta_rpy, measured).as_dict()
            np.testing.assert_allclose(list(a.values()), list(b.values()), rtol=1e-9)


def test_batch_equals_single_pose(robot_rpy, rng):
    zetas = random_poses(robot_rpy, rng, 6)
    batch = sensitivity.indices_batch(robot_rpy, zetas)
    for k, zeta in enumerate(zetas):
        single = sensitivity.indices(robot_rpy, zeta)
        for name, value in single.as_dict().items():
            assert getattr(batch, name)[k] == pytest.approx(value, rel=1e-9, abs=1e-14)


def test_units_and_types(robot_rpy):
    idx = sensitivity.indices(robot_rpy, robot_rpy.home_pose)
    for name, value in idx.as_dict().items():
        assert isinstance(value, float), name
    assert idx.units == {
        "position": "m/m",
        "yaw": "rad/m",
        "position_tilt": "m/rad",
        "yaw_tilt": "rad/rad",
    }
    assert sensitivity.UNITS["swivel"]["position"] == "m/rad"
    # SI: a 1 mm length error moves p by S mm; rescaling lengths to mm would divide yaw by 1000
    assert 0.5 < idx.position < 50.0
    assert idx.M.shape == (4, 4) and idx.N.shape == (4, 2)


def test_thesis_robot_centre_values():
    """Centre of the thesis workspace (symmetric pose): values inside the published ranges."""
    robot = cdpr_pin.thesis_robot()
    idx = sensitivity.indices(robot, [0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
    assert 1.78 <= idx.position <= 6.19  # mm/mm
    assert 0.77 <= np.degrees(idx.yaw) / 1000 <= 1.51  # deg/mm
    assert 0.64 <= idx.position_tilt * 1000 * np.pi / 180 <= 3.89  # mm/deg
    assert idx.yaw_tilt < 1e-9  # symmetric pose: roll/pitch do not turn the yaw


def test_offset_robot_swivel_is_singular():
    """All swivel axes vertical: a vertical translation leaves every swivel angle unchanged."""
    robot = cdpr_pin.embedded_robot("offset")
    with pytest.raises(SingularPoseError, match="condition number"):
        sensitivity.indices(robot, robot.home_pose, "swivel")
    batch = sensitivity.indices_batch(robot, np.tile(robot.home_pose, (2, 1)), "swivel")
    assert batch.linearization.singular.all() and np.isnan(batch.position).all()


def test_max_errors_thesis_sum_and_exact(robot_rpy, rng):
    dl, dtilt = 0.02, np.radians(0.2)
    for zeta in random_poses(robot_rpy, rng, 3):
        idx = sensitivity.indices(robot_rpy, zeta)
        pos, yaw = sensitivity.max_errors(
            robot_rpy, zeta, measured="lengths", measurement_bound=dl, tilt_bound=dtilt
        )
        assert pos == pytest.approx(idx.position * dl + idx.position_tilt * dtilt, rel=1e-12)
        assert yaw == pytest.approx(idx.yaw * dl + idx.yaw_tilt * dtilt, rel=1e-12)
        pos_x, yaw_x = sensitivity.max_errors(
            robot_rpy, zeta, measurement_bound=dl, tilt_bound=dtilt, combined="exact"
        )
        # brute force over the 64 vertices of the joint error box
        verts = np.array(list(itertools.product((-1.0, 1.0), repeat=6)))
        errs = verts[:, :4] * dl @ idx.M.T + verts[:, 4:] * dtilt @ idx.N.T
        assert pos_x == pytest.approx(np.linalg.norm(errs[:, :3], axis=1).max(), rel=1e-12)
        assert yaw_x == pytest.approx(np.abs(errs[:, 3]).max(), rel=1e-12)
        assert pos_x <= pos * (1 + 1e-12)
        assert yaw_x == pytest.approx(yaw, rel=1e-12)  # additive for a row (1-norm)


def test_max_errors_linear_in_bounds(robot_rpy):
    zeta = robot_rpy.home_pose
    a = sensitivity.max_errors(robot_rpy, zeta, measurement_bound=0.01, tilt_bound=0.001)
    b = sensitivity.max_errors(robot_rpy, zeta, measurement_bound=0.02, tilt_bound=0.002)
    np.testing.assert_allclose(b, 2 * np.array(a), rtol=1e-12)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"measured": "tension", "measurement_bound": 0.01},
        {"measurement_bound": -1.0},
        {"measurement_bound": float("nan")},
        {"measurement_bound": "a"},
        {"measurement_bound": 0.01, "tilt_bound": -0.1},
        {"measurement_bound": 0.01, "combined": "max"},
        {},
    ],
)
def test_bad_input_is_rejected(kwargs):
    robot = cdpr_pin.thesis_robot()
    with pytest.raises(ConfigurationError):
        sensitivity.max_errors(robot, robot.home_pose, **kwargs)


def test_bad_pose_is_rejected():
    robot = cdpr_pin.thesis_robot()
    with pytest.raises(ConfigurationError):
        sensitivity.indices(robot, [0.0, 0.0, -1.0])
    with pytest.raises(ConfigurationError):
        sensitivity.indices(robot, [0.0, 0.0, np.nan, 0.0, 0.0, 0.0])
    with pytest.raises(ConfigurationError):
        sensitivity.indices(robot, np.zeros((2, 6)))


def test_norm_is_reexported():
    from cdpr_pin.sensitivity.norms import norm_inf_2

    assert sensitivity.norm_inf_2 is norm_inf_2


def test_only_four_cable_robots():
    from types import SimpleNamespace

    with pytest.raises(ConfigurationError, match="4 cables"):
        sensitivity.indices(SimpleNamespace(n_cables=3), np.zeros(6))
