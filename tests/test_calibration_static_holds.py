"""Static-hold self-calibration (issue 16): simulated IRMA4U holds, detection, defaults,
one-sample holds, a faulty load cell, malformed logs."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin.calibration import CalibrationOptions, CalibrationWarning, calibrate
from cdpr_pin.calibration.static_holds import detect
from cdpr_pin.calibration.synthetic import make_log
from cdpr_pin.exceptions import CdprError, LogFormatError
from cdpr_pin.experiments.logs import read_log, write_log
from cdpr_pin.experiments.static_holds import (
    REAL_LOAD_CELL_OFFSET,
    REAL_LOAD_CELL_SCALE,
    HoldNoise,
    simulate_static_holds,
)

ROBOT_JSON = Path(__file__).parent / "data" / "irma4u_robot.json"


@pytest.fixture(scope="module")
def irma4u():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the documented pulley-frame warning of this JSON
        return cdpr_pin.load_grab_json(ROBOT_JSON)


def test_simulated_holds_are_equilibria_with_drift(irma4u):
    log, truth = simulate_static_holds(irma4u, 8, 6, seed=1)
    assert len(log.segments) == 8 and log.n_samples == 48
    assert np.all(truth.tensions > 0)
    drift = max(np.ptp(truth.unstretched[r], axis=0).max() for r in log.segments)
    assert 0.5e-3 < drift <= 2e-3 + 1e-12
    # the truth is consistent: geometric length = unstretched + stretch
    stretched = truth.unstretched + truth.compliance * truth.tensions
    np.testing.assert_allclose(truth.geometric, stretched, atol=1e-7)
    report = detect(log)
    assert report.static and report.equilibrium and report.holds == 8


def test_a_free_swing_is_not_static():
    robot = cdpr_pin.thesis_robot()
    log, _ = make_log(robot, "C", seed=0, n_samples=300)
    assert not detect(log).static


@pytest.mark.parametrize("swivel", ["incremental", "absolute"])
def test_defaults_reach_5_mm_with_honest_sd(irma4u, swivel):
    log, truth = simulate_static_holds(irma4u, 8, 5, seed=2, swivel=swivel)
    res = calibrate(irma4u, log)
    assert res.converged and res.ok, res.status
    assert "force_x" in res.extra["sensor_sd"]  # the equilibrium block is on by default
    err = np.abs(res.initial_lengths - truth.initial_lengths)
    assert err.max() < 5e-3
    assert np.all(err <= 2.0 * res.initial_lengths_std)
    assert np.all(res.initial_lengths_std < 6e-3)  # informative: 2 sd below 12 mm
    # the AHRS heading reference is recovered
    yaw = res.nuisances["yaw_offset"].value[0]
    assert abs(np.angle(np.exp(1j * (yaw - truth.yaw_offset)))) < np.radians(3.0)


def test_exact_holds_give_the_truth(irma4u):
    log, truth = simulate_static_holds(irma4u, 8, 2, seed=0, noise=HoldNoise().exact())
    res = calibrate(irma4u, log)
    assert res.converged
    np.testing.assert_allclose(res.initial_lengths, truth.initial_lengths, atol=2e-4)


def test_one_sample_holds_round_trip(irma4u, tmp_path):
    log, truth = simulate_static_holds(irma4u, 8, 1, seed=4, swivel="absolute")
    path = tmp_path / "holds.csv"
    write_log(path, log)
    back = read_log(path)
    assert [len(r) for r in back.segments] == [1] * 8
    res = calibrate(irma4u, back)
    assert res.converged, res.status
    assert np.all(np.isfinite(res.initial_lengths_std))
    assert np.abs(res.initial_lengths - truth.initial_lengths).max() < 10e-3


def test_faulty_load_cell_is_flagged(irma4u):
    log, _ = simulate_static_holds(irma4u, 8, 5, seed=3)
    tau = log.tensions.copy()
    tau[:, 2] = 1.3 * tau[:, 2] + 15.0  # cable 3: wrong scale and offset
    bad = dataclasses.replace(log, tensions=tau)
    with pytest.warns(CalibrationWarning):
        res = calibrate(irma4u, bad)
    assert not res.ok
    assert "inconsistent" in res.status
    assert "tau_3 offset" in res.status  # the scale error shows up as a huge offset


def test_real_load_cell_offsets_are_estimated(irma4u):
    """Load cells off by the offsets measured on the real IRMA4U (4-22 N): l0 within 5 mm
    and 2 sd, ok, the offsets estimated to within 3 sd (and 3 N) of the truth."""
    noise = HoldNoise(load_cell_offset=REAL_LOAD_CELL_OFFSET)
    log, truth = simulate_static_holds(irma4u, 8, 8, seed=2, noise=noise)
    res = calibrate(irma4u, log)
    err = res.initial_lengths - truth.initial_lengths
    assert res.ok, res.status
    assert np.abs(err).max() < 5e-3
    assert np.all(np.abs(err) <= 2 * res.initial_lengths_std)
    est = res.nuisances["tension_offsets"]
    assert truth.tension_offsets is not None
    miss = np.abs(est.value - truth.tension_offsets)
    assert np.all(miss <= np.maximum(3 * est.std, 1e-9)) and miss.max() < 3.0
    assert "tension_offsets" in " ".join(res.global_names)
    # switched off: no offsets estimated, the equilibrium rows down-weighted instead
    off = calibrate(irma4u, log, options=CalibrationOptions(tension_offsets=False))
    assert "tension_offsets" not in off.nuisances
    assert off.extra["sensor_sd"]["force_x"] > 3 * res.extra["sensor_sd"]["force_x"]


def test_load_cell_scale_errors_can_be_estimated(irma4u):
    """The real misfit read as scale errors (up to -34 %): with ``tension_scales`` the
    scales come out (``s = 1 - 1 / (1 + true scale error)``) and l0 is within 5 mm, 2 sd."""
    noise = HoldNoise(load_cell_scale=REAL_LOAD_CELL_SCALE)
    log, truth = simulate_static_holds(irma4u, 8, 8, seed=1, noise=noise)
    res = calibrate(irma4u, log, options=CalibrationOptions(tension_scales=True))
    err = res.initial_lengths - truth.initial_lengths
    assert res.ok, res.status
    assert np.abs(err).max() < 5e-3
    assert np.all(np.abs(err) <= 2 * res.initial_lengths_std)
    est = res.nuisances["tension_scales"]
    assert truth.tension_scales is not None
    expected = 1.0 - 1.0 / (1.0 + truth.tension_scales)
    assert np.all(np.abs(est.value - expected) <= 3 * est.std), (est.value, expected, est.std)


def _write(path: Path, header: str, rows: list[str]) -> Path:
    path.write_text("\n".join([header, *rows]) + "\n")
    return path


def test_malformed_hold_logs_are_rejected(irma4u, tmp_path):
    head = "t,segment,sigma_1,sigma_2,sigma_3,sigma_4,l_1,l_2,l_3,l_4,tau_1,tau_2,tau_3,roll,pitch"
    row = "0.0,0,0.8,-0.8,0.8,-0.8,1.8,1.8,1.7,1.7,60,60,60,0.0,0.0"
    with pytest.raises(LogFormatError, match="tensions"):  # tau_4 missing
        read_log(_write(tmp_path / "a.csv", head, [row]))
    head4 = head.replace("tau_3,", "tau_3,tau_4,")
    kn = "0.0,0,0.8,-0.8,0.8,-0.8,1.8,1.8,1.7,1.7,6e7,60,60,60,0.0,0.0"  # not newtons
    with pytest.raises(CdprError):
        read_log(_write(tmp_path / "b.csv", head4, [kn]))
    log, _ = simulate_static_holds(irma4u, 8, 2, seed=5)
    no_tau = dataclasses.replace(log, tensions=None)
    opts = cdpr_pin.calibration.CalibrationOptions(statics=True)
    with pytest.raises(LogFormatError, match="load-cell"):
        calibrate(irma4u, no_tau, options=opts)
    empty = np.full_like(log.lengths, np.nan)
    empty[:, 1:] = log.lengths[:, 1:]
    with pytest.raises(LogFormatError, match="l_1"):
        calibrate(irma4u, dataclasses.replace(log, lengths=empty))


def test_example_log_is_what_the_generator_writes():
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "analysis" / "static_holds_example.py"
    spec = importlib.util.spec_from_file_location("static_holds_example", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    log, _ = module.example()
    committed = read_log(Path(__file__).parent / "data" / "irma4u_static_holds8.csv")
    for name in ("t", "segment", "swivel_increments", "lengths", "tensions", "roll_pitch", "yaw"):
        np.testing.assert_array_equal(getattr(committed, name), getattr(log, name))
