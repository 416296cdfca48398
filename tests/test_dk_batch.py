"""DK over many samples: vectorized batch, warm-started series, logs and the ``cdpr dk`` CLI."""

import json

import numpy as np
import pytest
from test_dk_poses import equilibrium_poses, perturbed, precise_lengths

import cdpr_pin
from cdpr_pin.app.cli import main
from cdpr_pin.dk.batch import (
    direct_kinematics_batch,
    direct_kinematics_log,
    direct_kinematics_series,
    log_measurements,
)
from cdpr_pin.dk.solver import direct_kinematics
from cdpr_pin.exceptions import ConfigurationError, ConvergenceError, SingularPoseError
from cdpr_pin.experiments.logs import MeasurementLog, write_log


def trajectory(robot, n_samples=200, dt=0.01):
    """A smooth pose curve around the home pose sampled at 100 Hz (robot parametrization)."""
    t = np.arange(n_samples) * dt
    zeta = np.tile(robot.home_pose, (n_samples, 1))
    zeta[:, 0] += 0.1 * np.sin(t)
    zeta[:, 1] += 0.05 * np.cos(2 * t) - 0.05
    zeta[:, 2] += 0.05 * t
    zeta[:, 3] += 0.05 * np.sin(3 * t)
    zeta[:, 4] -= 0.04 * np.sin(2 * t)
    zeta[:, 5] += 0.02 * np.sin(t)
    return t, zeta


def arrays(robot, zetas):
    ik = robot.inverse_kinematics_batch(zetas)
    return ik.lengths, ik.swivel, zetas[:, 3:5]


@pytest.mark.parametrize("mode", ["fixed", "weighted"])
def test_batch_equals_single_solves(robot_rpy, mode):
    poses = equilibrium_poses(robot_rpy, 20)
    guesses = perturbed(poses, np.random.default_rng(5))
    lengths, swivel, rp = arrays(robot_rpy, poses)
    batch = direct_kinematics_batch(
        robot_rpy, guesses, lengths, swivel, rp, roll_pitch_mode=mode, condition=True
    )
    for k in range(len(poses)):
        single = direct_kinematics(
            robot_rpy, guesses[k], lengths[k], swivel[k], rp[k], roll_pitch_mode=mode
        )
        assert single.ok and batch.ok[k]
        np.testing.assert_allclose(batch.zeta[k], single.zeta, atol=1e-10)
        np.testing.assert_allclose(batch.residual[k], single.residual, atol=1e-10)
        assert batch.condition[k] == pytest.approx(single.condition, rel=1e-6)
    np.testing.assert_allclose(batch.zeta, poses, atol=1e-9)


def test_batch_flags_singular_and_other_parametrizations():
    robot = cdpr_pin.embedded_robot("offset", orientation="tilt_torsion")
    rpy_robot = cdpr_pin.embedded_robot("offset")
    poses_rpy = equilibrium_poses(rpy_robot, 6)
    poses = equilibrium_poses(robot, 6)
    _, swivel, rp = arrays(rpy_robot, poses_rpy)
    res = direct_kinematics_batch(robot, poses + 0.01, swivel=swivel, roll_pitch=rp)
    assert res.singular.all() and not res.ok.any()  # parallel swivel axes: z unobservable
    lengths, swivel, rp = arrays(rpy_robot, poses_rpy)
    res = direct_kinematics_batch(robot, poses + 0.01, lengths, swivel, rp)
    assert res.ok.all()
    np.testing.assert_allclose(res.zeta, poses, atol=1e-9)


def test_series_is_warm_started(robot_rpy):
    _t, zetas = trajectory(robot_rpy)
    lengths, _swivel, rp = arrays(robot_rpy, zetas)
    res = direct_kinematics_series(
        robot_rpy,
        zetas[0] + 0.02,
        lengths=lengths,
        roll_pitch=rp,
        weights=precise_lengths(robot_rpy),
    )
    assert res.ok.all() and res.n_failed == 0
    np.testing.assert_allclose(res.zeta, zetas, atol=1e-9)
    assert np.median(res.iterations[1:]) <= 3 and res.iterations[1:].max() <= 4


def test_series_failures_restart_from_the_last_good_pose(robot_rpy):
    _t, zetas = trajectory(robot_rpy, 30)
    lengths, _swivel, rp = arrays(robot_rpy, zetas)
    lengths[10] += 0.3  # a corrupted sample: far from the previous pose
    w = precise_lengths(robot_rpy)
    res = direct_kinematics_series(
        robot_rpy, zetas[0], lengths=lengths, roll_pitch=rp, max_offset=(0.05, 0.2), weights=w
    )
    assert not res.converged[10] and res.n_failed == 1
    np.testing.assert_allclose(res.zeta[11:], zetas[11:], atol=1e-9)
    with pytest.raises(ConvergenceError, match="sample 10"):
        direct_kinematics_series(
            robot_rpy,
            zetas[0],
            lengths=lengths,
            roll_pitch=rp,
            max_offset=(0.05, 0.2),
            weights=w,
            raise_on_failure=True,
        )


def make_log(robot, zetas, t, increments=False):
    ik = robot.inverse_kinematics_batch(zetas)
    l0 = ik.lengths[0]
    segment = np.arange(len(t))  # lengths change every sample here: one segment each
    swivel = (
        dict(swivel_increments=ik.swivel - ik.swivel[0]) if increments else dict(swivel=ik.swivel)
    )
    log = MeasurementLog(
        t=t, segment=segment, length_changes=ik.lengths - l0, roll_pitch=zetas[:, 3:5], **swivel
    )
    return log, l0, ik.swivel[0]


def test_log_input(robot_rpy):
    t, zetas = trajectory(robot_rpy, 50)
    log, l0, s0 = make_log(robot_rpy, zetas, t, increments=True)
    meas = log_measurements(log, l0, s0)
    assert set(meas) == {"lengths", "swivel", "roll_pitch"}
    res = direct_kinematics_log(robot_rpy, log, l0, guess=zetas[0], initial_swivel=s0)
    assert res.ok.all() and res.sensors == ("lengths", "swivel", "roll_pitch")
    np.testing.assert_allclose(res.zeta, zetas, atol=1e-9)
    np.testing.assert_allclose(res.t, t)
    with pytest.raises(ConfigurationError, match="not available"):
        log_measurements(log, None, None, sensors=("lengths", "roll_pitch"))
    with pytest.raises(ConfigurationError, match="unknown"):
        log_measurements(log, l0, s0, sensors=("length",))
    with pytest.raises(ConfigurationError, match="initial_lengths"):
        log_measurements(log, l0[:3], s0)


def test_series_input_errors(robot_rpy):
    with pytest.raises(ConfigurationError, match="no measurements"):
        direct_kinematics_series(robot_rpy, robot_rpy.home_pose)
    with pytest.raises(ConfigurationError, match="numbers of samples"):
        direct_kinematics_series(
            robot_rpy, robot_rpy.home_pose, lengths=np.ones((3, 4)), roll_pitch=np.zeros((2, 2))
        )
    with pytest.raises(ConfigurationError, match="shape"):
        direct_kinematics_batch(
            robot_rpy, robot_rpy.home_pose, lengths=np.ones((3, 3)), roll_pitch=np.zeros((3, 2))
        )


def test_cli_writes_poses(tmp_path, capsys):
    robot = cdpr_pin.embedded_robot("thesis")
    t, zetas = trajectory(robot, 40)
    log, l0, _ = make_log(robot, zetas, t)
    path = tmp_path / "log.csv"
    write_log(path, log)
    out = tmp_path / "poses.csv"
    args = ["dk", str(path), "--robot", "thesis", "--initial-lengths", *map(str, l0.tolist())]
    assert main([*args, "--out", str(out), "--guess", *map(str, zetas[0].tolist())]) == 0
    text = capsys.readouterr().out
    assert "failed samples: 0" in text and "poses written" in text
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    header = out.read_text().splitlines()[0].split(",")
    assert header[:9] == ["t_s", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad",
                          "converged", "residual_norm"]  # fmt: skip
    np.testing.assert_allclose(table[:, 1:7], zetas, atol=1e-9)
    assert np.all(table[:, 7] == 1)
    assert main([*args, "--json", "--sensors", "lengths", "roll_pitch"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["n_failed"] == 0 and payload["sensors"] == ["lengths", "roll_pitch"]
    np.testing.assert_allclose(payload["poses"]["x_m"], zetas[:, 0], atol=1e-9)


def test_cli_reports_failures(tmp_path, capsys):
    robot = cdpr_pin.embedded_robot("offset")
    t, zetas = trajectory(robot, 5)
    log, _, _ = make_log(robot, zetas, t)
    path = tmp_path / "log.csv"
    write_log(path, log)
    assert main(["dk", str(path), "--robot", "offset", "--json"]) == 1  # swivel only: singular
    payload = json.loads(capsys.readouterr().out)
    assert payload["n_failed"] == 5 and payload["first_failed_sample"] == 0


def test_batch_singular_guess_raises(robot_rpy):
    pul = robot_rpy.pulleys
    guess = np.zeros(6)
    guess[:3] = pul.p_WD[0] - robot_rpy.p_PA[0] + 0.3 * pul.R_WD[0][:, 2]  # A_0 on z_0
    _, swivel, rp = arrays(robot_rpy, robot_rpy.home_pose[None])
    with pytest.raises(SingularPoseError):
        direct_kinematics_batch(robot_rpy, guess, swivel=swivel, roll_pitch=rp)
