"""Direct kinematics: exact recovery, flags, branches, options (issue 4, "what it must show" 1)."""

import numpy as np
import pytest
from conftest import random_poses
from test_dk_poses import equilibrium_poses, perturbed, precise_lengths

import cdpr_pin
from cdpr_pin.dk.solver import direct_kinematics
from cdpr_pin.exceptions import ConvergenceError, SingularPoseError
from cdpr_pin.kinematics.spatial import rotation_angle, rpy_matrix

SETS = {
    "lengths+roll_pitch": ("lengths",),
    "swivel+roll_pitch": ("swivel",),
    "all": ("lengths", "swivel"),
}


def measurements(robot, zeta, sensors):
    """Noise-free lengths/swivel of ``zeta`` and its RPY roll, pitch."""
    ik = robot.inverse_kinematics(zeta)
    rpy = cdpr_pin.kinematics.orientation.get("rpy").from_matrix(robot.orientation.matrix(zeta[3:]))
    out = {"roll_pitch": rpy[:2]}
    if "lengths" in sensors:
        out["lengths"] = ik.lengths
    if "swivel" in sensors:
        out["swivel"] = ik.swivel
    return out


def pose_errors(robot, zeta_a, zeta_b):
    """Position error [m] and rotation angle [rad] between two poses of the robot."""
    R_a, R_b = robot.orientation.matrix(zeta_a[3:]), robot.orientation.matrix(zeta_b[3:])
    return np.linalg.norm(zeta_a[:3] - zeta_b[:3]), rotation_angle(R_a, R_b)


def is_exact_solution(robot, zeta, meas):
    ik = robot.inverse_kinematics(zeta)
    rpy = cdpr_pin.kinematics.orientation.get("rpy").from_matrix(robot.orientation.matrix(zeta[3:]))
    ok = np.allclose(rpy[:2], meas["roll_pitch"], atol=1e-12)
    if "lengths" in meas:
        ok &= np.allclose(ik.lengths, meas["lengths"], atol=1e-10)
    if "swivel" in meas:
        ok &= np.allclose(ik.swivel, meas["swivel"], atol=1e-10)
    return ok


def solve_all(robot, poses, guesses, sensors, **kw):
    out = []
    for zeta, guess in zip(poses, guesses):
        meas = measurements(robot, zeta, sensors)
        out.append((meas, direct_kinematics(robot, guess, **meas, **kw)))
    return out


@pytest.mark.parametrize("sensor_set", ["lengths+roll_pitch", "all"])
def test_exact_recovery_from_5cm_5deg(robot_rpy, sensor_set):
    """Equilibrium poses recovered to 1e-9 m / 1e-9 rad from guesses 5 cm and 5 deg away."""
    poses = equilibrium_poses(robot_rpy, 40)
    guesses = perturbed(poses, np.random.default_rng(3))
    # offset robot, lengths + roll/pitch: yaw sd 16-49 deg with the default 2.3 mm length sd,
    # flagged ill-determined (checks.py); ok with 0.01 mm lengths (yaw sd < 0.3 deg)
    weak = robot_rpy.name == "offset" and sensor_set == "lengths+roll_pitch"
    for weights in [None, {"lengths": 1e-5}] if weak else [None]:
        results = solve_all(robot_rpy, poses, guesses, SETS[sensor_set], weights=weights)
        for (_, res), zeta in zip(results, poses):
            dp, da = pose_errors(robot_rpy, res.zeta, zeta)
            assert res.converged and dp < 1e-9 and da < 1e-9
            assert res.residual_norm < 1e-9
            if weak and weights is None:
                assert not res.ok and res.ambiguous and "ill-determined yaw" in res.status
            else:
                assert res.ok, res.status


def test_swivel_roll_pitch_thesis_robot_recovers_or_finds_another_exact_solution():
    """Thesis robot, swivel + roll/pitch: the equations have nearby second solutions at some
    poses (weighted condition numbers up to 1e4); a converged result is always an exact
    solution, the true one from warm starts, and mostly from 5 cm / 5 deg."""
    robot = cdpr_pin.embedded_robot("thesis")
    poses = equilibrium_poses(robot, 40)
    for (pos, ang), min_rate in (((0.002, np.radians(0.5)), 0.97), ((0.05, np.radians(5)), 0.75)):
        guesses = perturbed(poses, np.random.default_rng(3), pos, ang)
        recovered = 0
        for (meas, res), zeta in zip(solve_all(robot, poses, guesses, ("swivel",)), poses):
            dp, da = pose_errors(robot, res.zeta, zeta)
            if dp < 1e-9 and da < 1e-9:
                recovered += 1
            else:  # another exact solution (or flagged): never a silently wrong pose
                assert res.singular or (res.converged and is_exact_solution(robot, res.zeta, meas))
            if res.converged:
                assert is_exact_solution(robot, res.zeta, meas)
        assert recovered / len(poses) >= min_rate


def test_swivel_roll_pitch_with_parallel_swivel_axes_is_flagged_singular():
    """Offset robot: all swivel axes vertical, z is unobservable from swivel + roll/pitch."""
    robot = cdpr_pin.embedded_robot("offset")
    poses = equilibrium_poses(robot, 5)
    guesses = perturbed(poses, np.random.default_rng(3))
    for _, res in solve_all(robot, poses, guesses, ("swivel",)):
        assert res.singular and not res.ok
        assert "near-singular" in res.status
        assert np.isinf(res.estimate_std).all()
    with pytest.raises(SingularPoseError):
        zeta = poses[0]
        direct_kinematics(
            robot, guesses[0], **measurements(robot, zeta, ("swivel",)), raise_on_failure=True
        )


def test_other_parametrizations_are_converted(any_robot, rng):
    """Inclinometers give RPY roll/pitch whatever the robot's parametrization."""
    for zeta in random_poses(any_robot, rng, 4):
        meas = measurements(any_robot, zeta, ("lengths", "swivel"))
        guess = zeta + np.r_[0.02, -0.02, 0.01, 0.03, -0.02, 0.03]
        res = direct_kinematics(any_robot, guess, **meas)
        dp, da = pose_errors(any_robot, res.zeta, zeta)
        assert res.ok and dp < 1e-9 and da < 1e-9
        np.testing.assert_allclose(res.zeta, zeta, atol=1e-9)  # angles nearest the guess
        R = any_robot.orientation.matrix(res.zeta[3:])
        np.testing.assert_allclose(R, rpy_matrix(res.zeta_rpy[3:]), atol=1e-12)


def test_weighted_roll_pitch_equals_fixed_without_noise(robot_rpy):
    zeta = equilibrium_poses(robot_rpy, 1)[0]
    meas = measurements(robot_rpy, zeta, ("lengths", "swivel"))
    guess = zeta + 0.01
    fixed = direct_kinematics(robot_rpy, guess, **meas)
    soft = direct_kinematics(robot_rpy, guess, **meas, roll_pitch_mode="weighted")
    np.testing.assert_allclose(soft.zeta, fixed.zeta, atol=1e-10)
    assert soft.unknowns == ("x", "y", "z", "roll", "pitch", "yaw")
    assert fixed.unknowns == ("x", "y", "z", "yaw")
    assert soft.residual.shape == (10,) and fixed.residual.shape == (8,)
    assert fixed.sensors == ("lengths", "swivel", "roll_pitch")
    assert list(soft.residuals) == ["lengths", "swivel", "roll_pitch"]
    assert list(fixed.residuals) == ["lengths", "swivel"]  # fixed angles: no residual block
    assert soft.channels[-2:] == ("roll", "pitch") and fixed.channels[0] == "l_1"


def test_swivel_residuals_are_wrapped(robot_rpy):
    zeta = equilibrium_poses(robot_rpy, 1)[0]
    meas = measurements(robot_rpy, zeta, ("lengths", "swivel"))
    meas["swivel"] = meas["swivel"] + 2 * np.pi * np.array([1, -1, 2, 0])
    res = direct_kinematics(robot_rpy, zeta + 0.01, **meas)
    assert res.ok and np.abs(res.zeta - zeta).max() < 1e-9
    assert np.abs(res.residuals["swivel"]).max() < 1e-12


def test_faulty_sensor_is_visible_in_the_residual(robot_rpy):
    """Over-determined: a 3 cm error on cable 2 stands out in the per-measurement residual."""
    zeta = equilibrium_poses(robot_rpy, 1)[0]
    meas = measurements(robot_rpy, zeta, ("lengths", "swivel"))
    meas["lengths"] = meas["lengths"] + np.array([0.0, 0.0, 0.03, 0.0])
    res = direct_kinematics(robot_rpy, zeta, **meas, weights={"lengths": 1e-3, "swivel": 1e-3})
    assert res.converged
    assert res.residual_norm > 3.0  # inconsistent sensors: far above the noise level
    lengths_w = np.abs(res.weighted_residual[:4])
    assert np.argmax(lengths_w) == 2


def test_warm_start_takes_few_iterations(robot_rpy):
    zeta = equilibrium_poses(robot_rpy, 1)[0]
    meas = measurements(robot_rpy, zeta, ("lengths",))
    guess = zeta + np.r_[1e-3, -1e-3, 5e-4, 0, 0, 2e-3]
    res = direct_kinematics(robot_rpy, guess, **meas, weights=precise_lengths(robot_rpy))
    assert res.ok and res.iterations <= 4


def test_not_converged_is_reported_and_raises(robot_rpy):
    zeta = equilibrium_poses(robot_rpy, 1)[0]
    meas = measurements(robot_rpy, zeta, ("lengths",))
    guess = zeta + np.r_[0.05, 0.05, 0.05, 0, 0, 0.1]
    res = direct_kinematics(robot_rpy, guess, **meas, max_iterations=1)
    assert not res.converged and not res.ok and "no convergence" in res.status
    res = direct_kinematics(robot_rpy, guess, **meas, time_budget=1e-12)
    assert not res.converged and "time budget" in res.status
    with pytest.raises(ConvergenceError) as info:
        direct_kinematics(robot_rpy, guess, **meas, max_iterations=1, raise_on_failure=True)
    assert info.value.diagnostics.iterations == 1


def test_solution_far_from_the_guess_is_not_accepted(robot_rpy):
    """The trust-region check: a solution outside max_offset of the guess is flagged."""
    zeta = equilibrium_poses(robot_rpy, 1)[0]
    meas = measurements(robot_rpy, zeta, ("lengths", "swivel"))
    guess = zeta + np.r_[0.1, 0.0, 0.0, 0.0, 0.0, 0.0]
    res = direct_kinematics(robot_rpy, guess, **meas, max_offset=(0.05, 1.0))
    assert not res.converged and "far from the guess" in res.status
    assert res.offset_from_guess[0] == pytest.approx(0.1, abs=1e-9)
    ok = direct_kinematics(robot_rpy, guess, **meas)
    assert ok.ok and ok.offset_from_guess[0] == pytest.approx(0.1, abs=1e-9)


def test_yaw_plus_pi_guess_does_not_return_a_wrong_pose(robot_rpy):
    """Lengths + roll/pitch from a guess with yaw turned by 180 deg: on the embedded robots
    there is no exact solution there, so the result must not claim convergence."""
    zeta = equilibrium_poses(robot_rpy, 1)[0]
    meas = measurements(robot_rpy, zeta, ("lengths",))
    guess = zeta + np.r_[0, 0, 0, 0, 0, np.pi]
    res = direct_kinematics(robot_rpy, guess, **meas, max_offset=None)
    if res.converged:
        assert is_exact_solution(robot_rpy, res.zeta, meas)
    else:
        assert res.status


def test_condition_and_estimate_std(robot_rpy):
    zeta = equilibrium_poses(robot_rpy, 1)[0]
    meas = measurements(robot_rpy, zeta, ("lengths",))
    res = direct_kinematics(robot_rpy, zeta, **meas)
    J = res.jacobian
    sv = np.linalg.svd(J, compute_uv=False)
    assert res.condition == pytest.approx(sv[0] / sv[-1], rel=1e-10)
    cov = np.linalg.inv(J.T @ J)
    np.testing.assert_allclose(res.estimate_std, np.sqrt(np.diag(cov)), rtol=1e-10)
    both = direct_kinematics(robot_rpy, zeta, **measurements(robot_rpy, zeta, SETS["all"]))
    assert np.all(both.estimate_std <= res.estimate_std * (1 + 1e-9))  # more sensors help


def test_singular_guess_raises(robot_rpy):
    pul = robot_rpy.pulleys
    guess = np.zeros(6)
    guess[:3] = pul.p_WD[0] - robot_rpy.p_PA[0] + 0.3 * pul.R_WD[0][:, 2]
    meas = measurements(robot_rpy, robot_rpy.home_pose, ("swivel",))
    with pytest.raises(SingularPoseError):
        direct_kinematics(robot_rpy, guess, **meas)


def test_top_level_entry_point(robot_rpy):
    zeta = robot_rpy.home_pose
    meas = measurements(robot_rpy, zeta, ("lengths",))
    res = cdpr_pin.direct_kinematics(
        robot_rpy, zeta + 0.01, meas["lengths"], None, meas["roll_pitch"], None
    )
    assert res.zeta.shape == (6,) and res.converged and res.iterations >= 1
    assert res.residual.shape == (4,)


def test_prepared_solver_equals_direct_kinematics(robot_rpy):
    from cdpr_pin.dk.solver import DKSolver

    poses = equilibrium_poses(robot_rpy, 3)
    solver = DKSolver(robot_rpy, sensors=("lengths", "swivel", "roll_pitch"))
    for zeta, guess in zip(poses, perturbed(poses, np.random.default_rng(1), 0.01, 0.02)):
        meas = measurements(robot_rpy, zeta, SETS["all"])
        a, b = solver.solve(guess, **meas), direct_kinematics(robot_rpy, guess, **meas)
        np.testing.assert_allclose(a.zeta, b.zeta, atol=1e-14)
        assert a.iterations == b.iterations and a.ok
    with pytest.raises(cdpr_pin.exceptions.ConfigurationError, match="give exactly those"):
        solver.solve(poses[0], lengths=meas["lengths"], roll_pitch=meas["roll_pitch"])
    with pytest.raises(cdpr_pin.exceptions.ConfigurationError, match="unknown"):
        DKSolver(robot_rpy, sensors=("length",))
