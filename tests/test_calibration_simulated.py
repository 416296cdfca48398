"""Calibration on logs of the free-motion simulator (cdpr_pin.experiments)."""

from dataclasses import replace

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin.calibration import METHODS, calibrate
from cdpr_pin.experiments.runner import load_config, run_experiment
from cdpr_pin.experiments.sensors import SensorSuite

EXACT = SensorSuite(swivel_error=0.0, length_error=0.0, inclinometer_sd=0.0)


def small_config(name, samples, sensors=None):
    config = load_config(name)
    config = replace(config, samples_per_swing=np.full(config.n_segments, samples))
    return replace(config, sensors=sensors) if sensors is not None else config


@pytest.fixture(scope="module")
def exact_logs():
    robot = cdpr_pin.thesis_robot()
    config = small_config("C", 40, EXACT)
    return robot, {
        enc: run_experiment(robot, config, seed=0, encoders=enc)
        for enc in ("incremental", "absolute")
    }


@pytest.mark.parametrize("method", METHODS)
def test_exact_simulated_data_recovers_initial_lengths(exact_logs, method):
    robot, logs = exact_logs
    log, truth = logs["absolute" if "absolute" in method else "incremental"]
    res = calibrate(robot, log, method, initial_lengths=1.05 * truth.initial_lengths)
    assert res.converged and res.well_posed
    np.testing.assert_allclose(res.initial_lengths, truth.initial_lengths, atol=1e-6)


def test_noisy_simulated_config_c_within_uncertainty():
    robot = cdpr_pin.thesis_robot()
    log, truth = run_experiment(robot, small_config("C", 100), seed=3, encoders="absolute")
    res = calibrate(robot, log)  # ml_inclinometer, data-only guess
    assert res.converged
    err = np.abs(res.initial_lengths - truth.initial_lengths)
    assert np.all(err < 5 * res.initial_lengths_std)
    assert err.max() < 10e-3
