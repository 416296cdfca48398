"""Self-calibration (thesis Ch. 3): recovery on exact data, rank report, bad logs, CLI."""

import json
from dataclasses import replace

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin.app.cli import main
from cdpr_pin.calibration import METHODS, build, calibrate, formulation_for, synthetic
from cdpr_pin.calibration.guess import initial_guess
from cdpr_pin.calibration.problem import unpack
from cdpr_pin.exceptions import ConfigurationError, LogFormatError
from cdpr_pin.experiments.logs import MeasurementLog, write_log

AMPLITUDE = {"thesis": np.radians(8.0), "offset": np.radians(2.0)}


def exact_log(robot, config, swivel, n_samples=120, seed=1):
    if robot.name == "offset":  # smaller workspace (pulleys at +-1.2, +-0.9 m)
        config = [(0.5 * x, 0.5 * y, 0.5 * z) for x, y, z in synthetic.CONFIG_CENTRES[config]]
    return synthetic.make_log(
        robot,
        config,
        seed=seed,
        noise=None,
        swivel=swivel,
        n_samples=n_samples,
        amplitude=AMPLITUDE[robot.name],
    )


def swivel_kind(method):
    return "absolute" if "absolute" in method else "incremental"


#: exact data: the thesis methods stop on a 1e-12 step; the maximum-likelihood ones on the
#: scale-free rule (Newton decrement, step below 1 % of the sd), whose sd on exact data comes
#: from the noise floors (0.01 deg): tens of um on the weakly observable config A
EXACT_TOL = {"thesis": 1e-6, "ml": 1e-4}


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("config", ["A", "C"])
def test_exact_data_recovers_initial_lengths(robot_rpy, method, config):
    log, truth = exact_log(robot_rpy, config, swivel_kind(method))
    res = calibrate(robot_rpy, log, method, initial_lengths=1.05 * truth.initial_lengths)
    assert res.converged, res.message
    assert res.ok, res.status
    assert res.well_posed
    tol = EXACT_TOL["ml" if method.startswith("ml") else "thesis"]
    np.testing.assert_allclose(res.initial_lengths, truth.initial_lengths, atol=tol)
    if res.sigma0 is not None:
        np.testing.assert_allclose(res.sigma0, truth.initial_swivel, atol=100 * tol)
    np.testing.assert_allclose(res.poses, truth.poses, atol=100 * tol)


def test_default_method_uses_best_columns(robot_rpy):
    log, truth = exact_log(robot_rpy, "C", "absolute")
    res = calibrate(robot_rpy, log)
    assert res.method == "ml_inclinometer"
    np.testing.assert_allclose(res.initial_lengths, truth.initial_lengths, atol=1e-6)
    no_incl = replace(log, roll_pitch=None)
    assert calibrate(robot_rpy, no_incl, max_iterations=3).method == "ml_absolute"


def test_static_swing_is_rank_deficient():
    robot = cdpr_pin.thesis_robot()
    log, _ = synthetic.make_log(robot, "P0", noise=None, n_samples=60, amplitude=0.0)
    res = calibrate(robot, log, "incremental_swivel", max_iterations=5)
    assert not res.well_posed
    assert res.rank < res.n_globals
    assert res.global_singular_values[-1] < 1e-6 * res.global_singular_values[0]
    assert not np.all(np.isfinite(res.initial_lengths_std))


def test_single_swing_is_worse_conditioned_than_many():
    robot = cdpr_pin.thesis_robot()
    sv = {}
    for config in ("P0", "C"):
        log, truth = exact_log(robot, config, "incremental")
        res = calibrate(robot, log, "incremental_swivel", initial_lengths=truth.initial_lengths)
        sv[config] = res.global_singular_values[-1]
    assert sv["P0"] < 0.1 * sv["C"]


def test_noisy_estimate_is_within_its_standard_deviation():
    robot = cdpr_pin.thesis_robot()
    log, truth = synthetic.make_log(robot, "C", seed=4, n_samples=600, swivel="absolute")
    res = calibrate(robot, log, "ml_inclinometer")
    assert res.converged
    err = np.abs(res.initial_lengths - truth.initial_lengths)
    assert np.all(err < 5 * res.initial_lengths_std)
    assert np.all(res.initial_lengths_std < 5e-3)


def test_guess_uses_only_log_and_nominal_geometry():
    robot = cdpr_pin.thesis_robot()
    log, _truth = synthetic.make_log(robot, "C", seed=5, n_samples=120)
    # the same measurements under a different hidden truth (lengths shifted) give the same guess
    form = formulation_for("ml_incremental", log)
    data, layout, _ = build(robot, log, form)
    x0 = initial_guess(robot, data, layout, form)
    u = unpack(x0, layout, data)
    nominal = robot.inverse_kinematics(robot.home_pose).lengths
    np.testing.assert_allclose(u.l0, nominal)
    copy = MeasurementLog(
        t=log.t.copy(),
        segment=log.segment.copy(),
        swivel_increments=log.swivel_increments.copy(),
        length_changes=log.length_changes.copy(),
        roll_pitch=log.roll_pitch.copy(),
    )
    data2, layout2, _ = build(robot, copy, form)
    np.testing.assert_array_equal(initial_guess(robot, data2, layout2, form), x0)


def test_bad_logs_raise_clear_errors():
    robot = cdpr_pin.thesis_robot()
    log, _ = synthetic.make_log(robot, "A", seed=0, n_samples=60)
    bad = log.swivel_increments.copy()
    bad[5, 1] = np.nan
    with pytest.raises(LogFormatError, match="NaN"):
        replace(log, swivel_increments=bad)
    with pytest.raises(LogFormatError, match="sigma_i"):
        calibrate(robot, log, "absolute_swivel")
    with pytest.raises(LogFormatError, match="inclinometer"):
        calibrate(robot, replace(log, roll_pitch=None), "swivel_inclinometer")
    with pytest.raises(LogFormatError, match="dl_i"):
        calibrate(robot, replace(log, length_changes=None), "ml_incremental")
    three = replace(
        log,
        swivel_increments=log.swivel_increments[:, :3],
        length_changes=log.length_changes[:, :3],
    )
    with pytest.raises(LogFormatError, match="cables"):
        calibrate(robot, three, "incremental_swivel")
    with pytest.raises(ConfigurationError, match="unknown calibration method"):
        calibrate(robot, log, "magic")
    with pytest.raises(ConfigurationError, match="initial_lengths"):
        calibrate(robot, log, "ml_incremental", initial_lengths=[1.0, 2.0])


def test_cli_json_has_initial_lengths(tmp_path, capsys):
    robot = cdpr_pin.thesis_robot()
    log, truth = synthetic.make_log(robot, "C", seed=2, noise=None, n_samples=120)
    path = tmp_path / "log.csv"
    write_log(path, log)
    assert main(["calibrate", str(path), "--robot", "thesis", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(payload["initial_lengths"], truth.initial_lengths, atol=1e-6)
    assert payload["method"] == "ml_inclinometer"
    assert main(["calibrate", str(path), "--method", "incremental_swivel"]) == 0
    out = capsys.readouterr().out
    assert "l0 [mm]" in out and "incremental_swivel" in out


def test_equation_count_with_segments():
    """Thesis count n(3 lambda - N) holds for one segment; with S segments it is
    2 n lambda + n (lambda - S N) (the G_k stencils do not straddle a segment change)."""
    robot = cdpr_pin.thesis_robot()
    log, _ = synthetic.make_log(robot, "C", seed=0, noise=None, n_samples=120)
    n, lam, S, N = 4, 120, 6, 7
    for method, unknowns in (
        ("incremental_swivel", 2 * n + 6 * lam),
        ("swivel_inclinometer", 2 * n + 4 * lam),
    ):
        _data, layout, res = build(robot, log, formulation_for(method, log))
        assert res.n_rows == 2 * n * lam + n * (lam - S * N)
        assert layout.size == unknowns
    single, _ = synthetic.make_log(robot, "P0", seed=0, noise=None, n_samples=60, swivel="absolute")
    _, _, res = build(robot, single, formulation_for("absolute_swivel", single))
    assert res.n_rows == n * (3 * 60 - N)


def test_robust_loss_with_scipy_solver():
    robot = cdpr_pin.thesis_robot()
    log, truth = exact_log(robot, "C", "absolute", n_samples=60)
    res = calibrate(
        robot,
        log,
        "ml_absolute",
        solver="trf",
        loss="soft_l1",
        initial_lengths=1.02 * truth.initial_lengths,
        max_iterations=200,
    )
    np.testing.assert_allclose(res.initial_lengths, truth.initial_lengths, atol=1e-6)
    with pytest.raises(ConfigurationError, match="robust"):
        calibrate(robot, log, "ml_absolute", loss="huber")


def test_calibrate_accepts_a_log_path(tmp_path):
    from cdpr_pin.experiments.runner import load_config, run_experiment

    robot = cdpr_pin.thesis_robot()
    config = load_config("B")
    config = replace(config, samples_per_swing=np.full(config.n_segments, 60))
    log, _ = run_experiment(robot, config, seed=3)
    write_log(tmp_path / "log.csv", log)
    from_path = calibrate(robot, str(tmp_path / "log.csv"))
    from_log = calibrate(robot, log)
    np.testing.assert_allclose(from_path.initial_lengths, from_log.initial_lengths, atol=1e-9)
