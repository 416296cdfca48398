"""The tangent-equation Jacobian of ml_dynamic against central differences of whole
simulations (finite differences only here, never in the method)."""

from dataclasses import replace

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin.calibration import NoiseModel
from cdpr_pin.calibration.dynamic import ESTIMABLE, DynamicOptions
from cdpr_pin.calibration.dynamic.method import initial_estimate
from cdpr_pin.calibration.dynamic.start import start_from
from cdpr_pin.experiments import ExperimentConfig, load_config, run_experiment
from cdpr_pin.experiments.sensors import SensorSuite


def _model(robot, log, options):
    options, noise = options.resolved(log), NoiseModel()
    start = start_from(robot, log, options, noise)
    return initial_estimate(robot, log, options, ESTIMABLE, noise, start)


def _fd_columns(model, est, k, eps):
    """Central differences of swing k's residuals over every Jacobian column."""
    lay = model.layout
    nb, ng, n_use = lay.block_size, lay.n_globals, model.n_use(None)
    cols = []
    for j in range(nb + ng):
        out = []
        for sign in (1.0, -1.0):
            db, dg = np.zeros((lay.n_swings, nb)), np.zeros(ng)
            if j < nb:
                db[k, j] = sign * eps[j]
            else:
                dg[j - nb] = sign * eps[j]
            trial, u = model.apply(est, db, dg)
            _, _, predicted, _ = model.simulate_at(trial, u, n_use)
            out.append(model.weighted(trial, predicted, n_use)[k].ravel())
        cols.append((out[0] - out[1]) / (2.0 * eps[j]))
    return np.array(cols).T


def _check(model, est, k, tol=1e-6):
    """Analytic (tangent) columns of swing k equal the central differences."""
    lin = model.linearize(est)
    J = np.concatenate([lin.Jb[k], lin.Jg[k]], axis=1)
    eps = np.full(J.shape[1], 1e-6)  # [rad, rad/s, m, rad, m]: FD truncation ~1e-9
    eps[-7:] = 1e-5  # inertia parameters and damping: weak columns, FD round-off ~ 1/eps
    fd = _fd_columns(model, est, k, eps)
    # relative to each column, with a floor of 1e-3 of the strongest column (weak columns,
    # e.g. I_zz, are at the level of the FD round-off)
    scale = np.maximum(np.abs(J).max(axis=0), 1e-3 * np.abs(J).max())
    keep = np.abs(J).max(axis=0) > 0
    err = (np.abs(J - fd).max(axis=0) / scale)[keep]
    assert err.max() < tol, err
    return lin, fd


@pytest.mark.parametrize(
    "encoders, inclinometer", [("incremental", "ideal"), ("absolute", "accelerometer")]
)
def test_tangents_match_finite_differences(encoders, inclinometer):
    robot = cdpr_pin.thesis_robot()
    cfg = load_config("A")
    cfg = replace(
        cfg,
        samples_per_swing=np.full(3, 40),
        sensors=replace(cfg.sensors, inclinometer_model=inclinometer),
    )
    log, _ = run_experiment(robot, cfg, seed=3, encoders=encoders)
    opt = DynamicOptions(swivel=encoders, inclinometer=inclinometer)
    model, est = _model(robot, log, opt)
    cog = est.p_PG + np.array([1e-3, -2e-3, 1e-3])
    est = replace(est, damping=0.05, p_PG=cog)  # a generic point
    lin, fd = _check(model, est, k=1)
    if encoders == "incremental":  # the sigma0 columns: -1 / sd on the swing's own swivel rows
        sl = model.layout.global_slices()["sigma0"]
        offset = model.layout.block_size
        np.testing.assert_allclose(
            lin.Jg[1][:, sl], fd[:, offset + sl.start : offset + sl.stop], atol=1e-6 * 200
        )


def test_tangents_offset_robot():
    """Pulley radius > 0 (the wrapped arc and the tangency angle in every term)."""
    robot = cdpr_pin.embedded_robot("offset")
    cfg = ExperimentConfig(
        name="offset",
        centres=np.array([[0.0, -0.4, -1.0, 0.05]]),
        samples_per_swing=np.array([30]),
        free_velocity=np.array([0.004, -0.003]),
        sensors=SensorSuite(encoders="absolute"),
    )
    log, _ = run_experiment(robot, cfg, seed=1)
    model, est = _model(robot, log, DynamicOptions(swivel="absolute", windows=(None,)))
    _check(model, replace(est, damping=0.05), k=0)
