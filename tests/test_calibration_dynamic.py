"""ml_dynamic end to end: noise-free recovery, estimates against their reported uncertainty,
fallback on an inadequate model, physical inertia where it is not identifiable, bad input."""

import json
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin import statics
from cdpr_pin.calibration.dynamic import Adequacy, DynamicOptions, calibrate_dynamic
from cdpr_pin.calibration.dynamic.bounds import perturbed_robot
from cdpr_pin.calibration.dynamic.method import verdict
from cdpr_pin.calibration.dynamic.start import Start
from cdpr_pin.exceptions import ConfigurationError, ConvergenceError, LogFormatError
from cdpr_pin.experiments import load_config, run_experiment
from cdpr_pin.experiments.logs import MeasurementLog


@pytest.fixture(scope="module")
def thesis():
    return cdpr_pin.thesis_robot()


def _config(name, count, samples, noise=True):
    cfg = load_config(name)
    cfg = replace(cfg, centres=cfg.centres[:count], samples_per_swing=np.full(count, samples))
    if not noise:
        sensors = replace(cfg.sensors, swivel_error=0.0, length_error=0.0, inclinometer_sd=0.0)
        cfg = replace(cfg, sensors=sensors)
    return cfg


@pytest.mark.slow
@pytest.mark.parametrize(
    "encoders, swivel, guess_mm",
    [("absolute", "absolute", 0.0), ("incremental", "incremental", 0.0), ("absolute", "none", 3.0)],
)
def test_noise_free_recovery(thesis, encoders, swivel, guess_mm):
    """Truth: COG moved by (1, -1, 1) mm, inertia x (1.01, 0.99, 1.02); the estimator starts
    from the nominal mass properties (and, without swivel encoders, from l0 3 mm off). The
    limit is the RK4 model's integration error (3 substeps) against the DOP853 truth, which
    the ten times weaker information on l0 without swivel encoders maps to ~1e-8 m."""
    truth_robot = perturbed_robot(thesis, [1e-3, -1e-3, 1e-3], [1.01, 0.99, 1.02])
    log, truth = run_experiment(truth_robot, _config("C", 4, 60, noise=False), encoders=encoders)
    opt = DynamicOptions(swivel=swivel, substeps=3, windows=(None,), cost_tolerance=0.0,
                         max_iterations=40, inertia_prior_sd=None)  # fmt: skip
    guess = truth.initial_lengths + guess_mm * 1e-3 * np.array([1, -1, 1, -1]) if guess_mm else None
    res = calibrate_dynamic(thesis, log, guess, options=opt)
    assert res.ok and res.converged and not res.fallback, res.status
    assert res.kinematic_method == ("guess" if swivel == "none" else "ml_inclinometer")
    pl = truth_robot.platform
    tol_l0 = 1e-8 if swivel != "none" else 1e-7
    np.testing.assert_allclose(res.dynamic_lengths, truth.initial_lengths, rtol=0, atol=tol_l0)
    np.testing.assert_allclose(res.p_PG, pl.p_PG, rtol=0, atol=1e-8)
    np.testing.assert_allclose(np.diag(res.I_G), np.diag(pl.I_G), rtol=1e-6)
    np.testing.assert_allclose(res.I_G - np.diag(np.diag(res.I_G)), 0.0, atol=1e-9)
    assert abs(res.damping) < 1e-7
    assert res.adequacy.adequate and res.adequacy.rms < 1e-3


@pytest.fixture(scope="module")
def perturbed_c(thesis):
    """Config C (4 swings of 2 s, absolute swivel, thesis noise), truth inertia + 5 %: fits
    with the mass properties estimated and with them held at the nominal values."""
    truth_robot = perturbed_robot(thesis, (0.0, 0.0, 0.0), (1.05, 1.05, 1.05))
    log, truth = run_experiment(truth_robot, _config("C", 4, 200), seed=0, encoders="absolute")
    estimated = calibrate_dynamic(thesis, log)
    held = calibrate_dynamic(thesis, log, estimated.kinematic, estimate=())
    return truth_robot, log, truth, estimated, held


@pytest.mark.slow
def test_estimates_lie_within_their_reported_uncertainty(perturbed_c):
    truth_robot, _, truth, res, _ = perturbed_c
    assert res.ok and res.converged and not res.fallback and res.adequacy.adequate, res.status
    assert res.estimated == ("cog", "inertia", "damping") and res.well_posed and res.consistent
    assert res.n_equations == 4 * 200 * 6 and res.n_unknowns == 4 * 4 + 3 * 4 + 4 + 10
    assert 1.0 < res.condition < np.inf
    np.testing.assert_array_equal(res.l0, res.initial_lengths)
    err = res.dynamic_lengths - truth.initial_lengths
    assert np.all(np.abs(err) < 4 * res.dynamic_lengths_std)
    assert np.all(res.dynamic_lengths_std < 2e-3)
    np.testing.assert_array_equal(res.initial_lengths, res.dynamic_lengths)
    true_I = truth_robot.platform.I_G
    for k, name in enumerate(("I_xx", "I_yy", "I_zz")):
        assert abs(res.I_G[k, k] - true_I[k, k]) < 4 * res.mass_std[name], name
    for k, name in enumerate(("c_x", "c_y", "c_z")):
        assert abs(res.p_PG[k]) < 4 * res.mass_std[name], name
    # every sample's pose on the fitted motion: roll and pitch far better than the kinematic
    # fit's (z and yaw follow the l0 error)
    tilt = np.abs(res.poses[:, 3:5] - truth.zeta[:, 3:5]).max()
    assert tilt < np.radians(0.2) < np.abs(res.kinematic.poses[:, 3:5] - truth.zeta[:, 3:5]).max()
    assert np.abs(res.poses[:, :3] - truth.zeta[:, :3]).max() < 2e-3
    json.dumps(res.to_dict())  # JSON-friendly


@pytest.mark.slow
def test_swing_frequencies_per_segment(perturbed_c):
    """Predicted and measured frequencies per swing agree with each other (2 s records, modes
    the record resolves) and with the natural frequencies of the true robot."""
    truth_robot, _, truth, res, _ = perturbed_c
    modes = res.modes
    assert modes.channel == "inclinometer" and modes.measured.shape == (4, 2, 2)
    natural = np.array([statics.natural_frequencies(truth_robot, c) for c in truth.centres])
    np.testing.assert_allclose(modes.predicted[..., 0], natural, rtol=0.02)
    assert modes.resolved.sum() >= 2 and np.allclose(modes.resolution, 0.5 / 1.99)
    assert np.abs(modes.frequency_error[modes.resolved]).max() < 0.05
    # no damping in the truth (unresolved pairs beat, which a decay fit cannot tell apart)
    assert np.abs(modes.predicted[..., 1][modes.resolved]).max() < 0.05 and abs(res.damping) < 0.05


@pytest.mark.slow
def test_inadequate_model_falls_back_to_the_kinematic_result(perturbed_c):
    """Inertia held at the nominal value while the truth is 5 % heavier: the residuals are
    larger than the kinematic fit's, so the method reports the kinematic l0."""
    _, _, truth, good, held = perturbed_c
    assert held.fallback and held.ok and not held.adequacy.adequate
    assert held.status.startswith("fallback to ml_inclinometer: dynamic model inadequate")
    assert held.adequacy.F > held.adequacy.F_limit > 1.0
    np.testing.assert_array_equal(held.initial_lengths, held.kinematic_lengths)
    np.testing.assert_array_equal(held.kinematic_lengths, good.kinematic_lengths)
    biased = np.abs(held.dynamic_lengths - truth.initial_lengths).max()
    assert biased > 5 * held.dynamic_lengths_std.max()  # the dynamic l0 would be wrong


def test_inertia_stays_physical_where_it_is_not_identifiable(thesis):
    """Config A (swings on the vertical through the workspace centre) barely excites yaw:
    I_zz is reported as a weak direction and stays physical (and near the prior)."""
    log, _ = run_experiment(thesis, _config("A", 3, 100), seed=0, encoders="absolute")
    res = calibrate_dynamic(thesis, log, options=DynamicOptions(modes=False))
    assert res.ok, res.status
    moments = np.linalg.eigvalsh(res.I_G)
    assert moments.min() > 0 and 2 * moments.max() < moments.sum()
    weakest = max(res.weak_directions, key=lambda w: w["sd"])
    assert set(weakest["components"]) == {"I_zz"} and weakest["sd"] > 10  # > 100 % of I_zz
    assert res.mass_std["I_zz"] < 0.5 * thesis.platform.I_G[2, 2]  # held by the prior


def test_unconverged_fit_without_fallback_says_so(thesis):
    """No swivel encoders (no kinematic method, so no fallback) and one iteration."""
    log, _ = run_experiment(thesis, _config("A", 3, 40), seed=1)
    opt = DynamicOptions(swivel="none", max_iterations=1, windows=(None,), modes=False)
    res = calibrate_dynamic(thesis, log, options=opt)
    assert not res.ok and not res.converged and not res.fallback
    assert "did not converge" in res.status and res.kinematic_lengths is None
    with pytest.raises(ConvergenceError, match="did not converge"):
        calibrate_dynamic(thesis, log, options=opt, raise_on_failure=True)


def _adequacy(adequate: bool) -> Adequacy:
    return Adequacy(1.0, 1.0, 100, 1.0, 1.0, 1.1, 0.5, adequate, "ok" if adequate else "bad")


def test_verdict_rules():
    class Kin:
        converged = True

    kin = Start(np.ones(4), None, np.zeros((1, 4)), np.zeros((2, 6)), "ml_absolute", 0.0, Kin())
    guess = replace(kin, result=None, method="guess")
    assert verdict(True, "x", _adequacy(True), kin) == (True, False, "", "converged (x)")
    ok, fallback, reason, status = verdict(True, "x", _adequacy(False), kin)
    assert ok and fallback and "inadequate" in reason and status.startswith("fallback to ml_abs")
    ok, fallback, _, status = verdict(False, "max it", _adequacy(True), kin)
    assert ok and fallback and "did not converge (max it)" in status
    ok, fallback, _, status = verdict(True, "x", _adequacy(False), guess)
    assert not ok and not fallback and status.startswith("dynamic model inadequate")


def test_bad_input_is_reported(thesis):
    log, _ = run_experiment(thesis, _config("A", 2, 20), seed=0)
    with pytest.raises(ConfigurationError, match="swivel"):
        DynamicOptions(swivel="relative")
    with pytest.raises(ConfigurationError, match="windows"):
        DynamicOptions(windows=(0.0,))
    with pytest.raises(ConfigurationError, match="estimate"):
        calibrate_dynamic(thesis, log, estimate=("mass",))
    with pytest.raises(ConfigurationError, match="4 positive lengths"):
        calibrate_dynamic(thesis, log, initial=[1.0, 2.0])
    bare = MeasurementLog(t=log.t, segment=log.segment, swivel_increments=log.swivel_increments,
                          length_changes=log.length_changes)  # fmt: skip
    with pytest.raises(LogFormatError, match="roll and pitch"):
        calibrate_dynamic(thesis, bare, options=DynamicOptions(inclinometer="ideal"))
    with pytest.raises(ConfigurationError, match="swivel or inclinometer"):
        calibrate_dynamic(thesis, bare, options=DynamicOptions(swivel="none"))


def test_calibrate_dispatches_ml_dynamic(monkeypatch):
    """``calibrate(..., method="ml_dynamic")`` (and ``cdpr calibrate --method ml_dynamic``)
    call :func:`calibrate_dynamic` with the checked start lengths and the iteration limit."""
    import cdpr_pin.calibration as calibration
    import cdpr_pin.calibration.dynamic as dynamic

    assert "ml_dynamic" in calibration.available_methods()
    seen = {}

    def fake(robot, log, initial, *, options, progress):
        seen.update(initial=initial, max_iterations=options.max_iterations)
        return SimpleNamespace(ok=False, status="fake")

    monkeypatch.setattr(dynamic, "calibrate_dynamic", fake)
    robot = cdpr_pin.thesis_robot()
    log, _ = run_experiment(robot, _config("C", 2, 20), seed=0, encoders="absolute")
    l0 = robot.inverse_kinematics(robot.home_pose).lengths
    res = calibration.calibrate(robot, log, "ml_dynamic", initial_lengths=l0, max_iterations=7)
    assert res.status == "fake" and seen["max_iterations"] == 7
    np.testing.assert_allclose(seen["initial"], l0)
    with pytest.raises(calibration.CalibrationError, match="fake"):
        calibration.calibrate(robot, log, "ml_dynamic", raise_on_failure=True)


def test_ml_dynamic_refuses_options_it_does_not_use():
    import cdpr_pin.calibration as calibration

    robot = cdpr_pin.thesis_robot()
    log, _ = run_experiment(robot, _config("C", 2, 20), seed=0, encoders="absolute")
    with pytest.raises(ConfigurationError, match="velocity_equations"):
        calibration.calibrate(robot, log, "ml_dynamic", velocity_equations=True)
    with pytest.raises(ConfigurationError, match="solver"):
        calibration.calibrate(robot, log, "ml_dynamic", solver="trf")


def test_ml_dynamic_refuses_a_sensor_model_or_options_it_would_ignore():
    import cdpr_pin.calibration as calibration

    robot = cdpr_pin.thesis_robot()
    log, _ = run_experiment(robot, _config("C", 2, 20), seed=0, encoders="absolute")
    with pytest.raises(ConfigurationError, match="estimate_mount"):
        calibration.calibrate(
            robot, log, "ml_dynamic", sensors=calibration.SensorModel(estimate_mount=2)
        )
    with pytest.raises(ConfigurationError, match="exclude"):
        options = calibration.CalibrationOptions(exclude=("dsigma_2",))
        calibration.calibrate(robot, log, "ml_dynamic", options=options)
