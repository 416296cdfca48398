"""The compiled cable rows of the calibration residuals
(:func:`cdpr_pin.kinematics.compiled.pose_rows_into`, through
:func:`cdpr_pin.calibration.model.cable_rows`) against the numpy reference
(``Robot.kinematics_batch``): lengths, swivel angles, rotations, their proper Jacobians and H,
on robots with and without pulley radius, in every parametrization; and the residuals and
Jacobians of :meth:`Problem.evaluate` with the kernel on and off."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin.calibration import SensorModel
from cdpr_pin.calibration import model as cal_model
from cdpr_pin.calibration.data import build_data
from cdpr_pin.calibration.options import CalibrationOptions, make_layout, start_sd
from cdpr_pin.experiments.runner import load_config, run_experiment
from cdpr_pin.kinematics import compiled

pytestmark = pytest.mark.skipif(not compiled.AVAILABLE, reason="numba not installed")
FIELDS = ("lengths", "swivel", "R_WP", "J_lengths", "J_swivel", "H")


def _rows(robot, poses, use, monkeypatch, **kw):
    monkeypatch.setattr(cal_model, "COMPILED", use)
    return cal_model.cable_rows(robot, poses, **kw)


@pytest.mark.parametrize("name", ["thesis", "offset"])
@pytest.mark.parametrize("orientation", ["rpy", "tilt_torsion", "tait_bryan", "euler_zyz"])
def test_compiled_rows_match_reference(name, orientation, monkeypatch):
    robot = cdpr_pin.embedded_robot(name, orientation=orientation)
    rng = np.random.default_rng(1)
    poses = np.asarray(robot.home_pose) + rng.normal(0, [0.2, 0.2, 0.2, 0.3, 0.3, 1.0], (300, 6))
    fast = _rows(robot, poses, True, monkeypatch)
    ref = _rows(robot, poses, False, monkeypatch)
    for field in FIELDS:
        a, b = getattr(fast, field), getattr(ref, field)
        assert a.shape == b.shape, field
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12, err_msg=field)
    bare = _rows(robot, poses, True, monkeypatch, jacobians=False)
    np.testing.assert_array_equal(bare.lengths, fast.lengths)
    assert bare.J_lengths is None


def test_compiled_rows_nan_at_singular_pose(monkeypatch):
    robot = cdpr_pin.thesis_robot()
    pose = np.array(robot.home_pose, dtype=float)
    d = robot.pulleys.p_WD[0]
    a = robot.p_PA[0]
    pose[:3] = d - a  # anchor 0 on its swivel axis (zero rotation: R a'_P = a'_P)
    pose[3:] = 0.0
    rows = _rows(robot, np.array([pose, robot.home_pose]), True, monkeypatch)
    assert np.isnan(rows.lengths[0, 0]) and np.all(np.isnan(rows.J_lengths[0, 0]))
    assert np.all(np.isfinite(rows.lengths[1])) and np.all(np.isfinite(rows.J_swivel[1]))


@pytest.fixture(scope="module")
def config_c():
    robot = cdpr_pin.thesis_robot()
    config = load_config("C")
    config = replace(config, samples_per_swing=np.full(config.n_segments, 12))
    log, truth = run_experiment(robot, config, seed=0)
    sensors = SensorModel(estimate_mount=3, estimate_lag=True)
    data = build_data(log, None, sensors)
    layout = make_layout(robot, data, sensors, CalibrationOptions(compliance=True))
    sd, _, _ = start_sd(data, sensors)
    pr = cal_model.Problem(robot, data, layout, sd, mount0=sensors.mount, lag0=sensors.lag)
    values = layout.unpack(np.zeros(layout.size))
    values["l0"] = truth.initial_lengths
    g = layout.pack(values)
    poses = truth.zeta + np.random.default_rng(0).normal(0, 1e-3, truth.zeta.shape)
    return pr, g, poses


def test_evaluate_same_with_compiled_rows(config_c, monkeypatch):
    pr, g, poses = config_c
    out = {}
    for use in (True, False):
        monkeypatch.setattr(cal_model, "COMPILED", use)
        out[use] = pr.evaluate(poses, g)
    for a, b in zip(out[True], out[False]):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_schur_loops_same_with_kernels(config_c, monkeypatch):
    """calibration.kernels (pose elimination, damped pose steps) against the numpy code."""
    from cdpr_pin.calibration.schur import linearize, solve_poses

    pr, g, poses = config_c
    lin, ps = {}, {}
    for use in (True, False):
        monkeypatch.setattr(cal_model, "COMPILED", use)
        lin[use] = linearize(pr, poses, g)
        ps[use] = solve_poses(pr, g, poses, iterations=5)
    a, b = lin[True], lin[False]
    for name in ("H_inv", "X", "x_r", "B_reduced"):
        scale = np.abs(getattr(b, name)).max()
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0,
                                   atol=1e-9 * scale, err_msg=name)  # fmt: skip
    np.testing.assert_allclose(a.S, b.S, rtol=1e-9, atol=1e-9 * np.abs(b.S).max())
    np.testing.assert_allclose(a.grad, b.grad, rtol=0, atol=1e-9 * np.abs(b.grad).max())
    assert abs(a.cost - b.cost) <= 1e-9 * b.cost
    np.testing.assert_allclose(ps[True].poses, ps[False].poses, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(ps[True].stationary, ps[False].stationary)


@pytest.mark.parametrize("name", ["thesis", "offset", "ipanema8"])
def test_length_fit_same_with_compiled_rows(name, monkeypatch):
    from cdpr_pin.model import length_fit

    robot = cdpr_pin.embedded_robot(name)
    rng = np.random.default_rng(2)
    truth = np.asarray(robot.home_pose) + rng.normal(0, [0.1, 0.1, 0.1, 0.1, 0.1, 0.2], (50, 6))
    lengths = robot.inverse_kinematics_batch(truth).lengths
    start = np.asarray(robot.home_pose) + np.zeros((50, 6))
    start[:, list(robot.free)] = truth[:, list(robot.free)]
    fits = {}
    for use in (True, False):
        monkeypatch.setattr(length_fit, "COMPILED", use)
        fits[use] = length_fit.fit_controlled(robot, start, lengths)
    assert fits[True].status == fits[False].status
    np.testing.assert_allclose(fits[True].zeta, fits[False].zeta, rtol=0, atol=1e-9)
