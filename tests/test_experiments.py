"""Experiments: shipped configurations, run_experiment, log and ground truth, CLI."""

import json
import subprocess
import sys

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin import experiments, statics
from cdpr_pin.exceptions import ConfigurationError, LogFormatError
from cdpr_pin.experiments.logs import read_log, write_log
from cdpr_pin.experiments.truth import read_truth, write_truth

SAMPLES = {"P0": (1, 500), "A": (3, 600), "B": (3, 600), "C": (6, 1200), "D": (11, 2200)}


@pytest.fixture(scope="module")
def robot():
    return cdpr_pin.thesis_robot()


@pytest.fixture(scope="module")
def run_a(robot):
    return experiments.run_experiment(robot, "A", seed=5)


@pytest.mark.parametrize("name", experiments.SHIPPED)
def test_shipped_configs_match_the_thesis_and_lie_in_the_workspace(robot, name):
    config = experiments.load_config(name)
    assert (config.n_segments, config.n_samples) == SAMPLES[name]
    assert config.sampling_rate == 100.0
    box = statics.default_box(robot)
    assert np.all(config.centres >= box[:, 0]) and np.all(config.centres <= box[:, 1])
    assert np.allclose(config.centres[0], [0, 0, -1.0, 0])  # the workspace centre
    for centre in config.centres:
        eq = experiments.swing_centre(robot, centre)
        assert eq.stable and eq.tensions.min() > 0


def test_config_geometry():
    a, b = experiments.load_config("A").centres, experiments.load_config("B").centres
    assert np.ptp(a[:, :2], axis=0).max() == 0 and np.ptp(a[:, 2]) > 0  # vertical
    assert np.ptp(b[:, 2]) == 0  # horizontal
    c = experiments.load_config("C").centres
    assert np.all(c[1:, 2] == c[1, 2]) and c[1, 2] < c[0, 2]
    d = experiments.load_config("D").centres
    assert len(np.unique(d[1:, 2])) == 2 and np.all(d[1:, 2] < d[0, 2])


def test_run_experiment_log_and_truth(robot, run_a):
    log, truth = run_a
    config = experiments.load_config("A")
    assert log.n_samples == truth.zeta.shape[0] == 600
    assert [len(rows) for rows in log.segments] == [200, 200, 200]
    assert log.swivel_increments is not None and log.swivel is None
    np.testing.assert_allclose(np.diff(log.t[:200]), 0.01, atol=1e-9)
    assert np.all(np.diff(log.t) > 0)
    # true lengths are locked within each segment, and segment k uses centre k's lengths
    for k, rows in enumerate(log.segments):
        lengths = robot.inverse_kinematics_batch(truth.zeta[rows]).lengths
        np.testing.assert_allclose(
            lengths, truth.segment_lengths[k][None].repeat(200, 0), atol=1e-9
        )
        eq = experiments.swing_centre(robot, config.centres[k])
        np.testing.assert_allclose(truth.centres[k], eq.zeta, atol=1e-9)
    np.testing.assert_allclose(truth.initial_lengths, truth.segment_lengths[0])
    # measurement errors within the thesis bounds
    sigma = robot.inverse_kinematics_batch(truth.zeta).swivel
    np.testing.assert_allclose(truth.swivel_0, sigma[0])
    err = log.swivel_increments - (sigma - truth.swivel_0)
    assert np.abs(err).max() <= np.radians(0.5) and np.abs(err).max() > np.radians(0.4)
    dl_err = log.segment_length_changes() - truth.length_changes
    assert np.abs(dl_err).max() <= 0.004 and np.all(dl_err[0] == 0)
    rp_err = log.roll_pitch - truth.zeta[:, 3:5]
    assert 0.1 < np.degrees(rp_err.std()) < 0.3
    assert truth.tensions.min() > 0
    # the platform really swings about every centre (about 2 deg)
    for rows in log.segments:
        assert np.degrees(np.ptp(truth.zeta[rows, 3])) > 1.0


def test_seed_and_encoder_override(robot):
    config = experiments.config_from_dict(
        {"centres": [[0, 0, -1.0, 0]], "samples_per_swing": 50, "name": "small"}
    )
    a = experiments.run_experiment(robot, config, seed=1)[0]
    b = experiments.run_experiment(robot, config, seed=1)[0]
    c, truth = experiments.run_experiment(robot, config, seed=2, encoders="absolute")
    np.testing.assert_array_equal(a.swivel_increments, b.swivel_increments)
    assert c.swivel is not None and c.swivel_increments is None
    sigma = robot.inverse_kinematics_batch(truth.zeta).swivel
    assert np.abs(c.swivel - sigma).max() <= np.radians(0.5)


def test_log_and_truth_round_trip(tmp_path, run_a):
    log, truth = run_a
    write_log(tmp_path / "log.csv", log)
    write_truth(tmp_path / "truth.json", truth)
    log2, truth2 = read_log(tmp_path / "log.csv"), read_truth(tmp_path / "truth.json")
    np.testing.assert_array_equal(log2.swivel_increments, log.swivel_increments)
    np.testing.assert_array_equal(log2.segment, log.segment)
    for name in ("t", "zeta", "segment_lengths", "swivel_0", "centres", "tensions"):
        np.testing.assert_array_equal(getattr(truth2, name), getattr(truth, name))
    assert truth2.metadata["seed"] == 5 and truth2.orientation == "rpy"
    (tmp_path / "bad.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(LogFormatError):
        read_truth(tmp_path / "bad.json")


def test_bad_configs(robot, tmp_path):
    with pytest.raises(ConfigurationError, match="shipped"):
        experiments.load_config("E")
    with pytest.raises(ConfigurationError, match="unknown keys"):
        experiments.config_from_dict({"centres": [[0, 0, -1, 0]], "samples_per_swing": 5, "x": 1})
    with pytest.raises(ConfigurationError):
        experiments.config_from_dict({"centres": [[0, 0, -1, 0]], "samples_per_swing": 1.5})
    outside = experiments.config_from_dict({"centres": [[0, 0, 0.5, 0]], "samples_per_swing": 5})
    with pytest.raises(ConfigurationError, match="static workspace"):
        experiments.run_experiment(robot, outside)
    wrong = experiments.config_from_dict({"centres": [[0, 0, -1]], "samples_per_swing": 5})
    with pytest.raises(ConfigurationError, match="controls 4"):
        experiments.run_experiment(robot, wrong)
    (tmp_path / "c.yaml").write_text("centres: [[0, 0, -1, 0]]\nsamples_per_swing: 20\n")
    assert experiments.load_config(tmp_path / "c.yaml").n_samples == 20


def test_cli_simulate(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "cdpr_pin.app.cli", "simulate", "P0", "--out", str(out)]
    result = subprocess.run([*cmd, "--seed", "3", "--json"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    payload = json.loads(result.stdout)
    assert payload["samples"] == 500 and len(payload["segments"]) == 1
    assert len(payload["segments"][0]["frequencies"]) == 2
    log, truth = read_log(out / "log.csv"), read_truth(out / "truth.json")
    assert log.n_samples == 500 and truth.metadata["seed"] == 3
    again = subprocess.run([*cmd, "--encoders", "absolute"], capture_output=True, text=True)
    assert again.returncode == 2 and "--force" in again.stderr  # the first run is kept
    assert read_log(out / "log.csv").swivel is None
    human = subprocess.run([*cmd, "--encoders", "absolute", "--force"], capture_output=True,
                           text=True)  # fmt: skip
    assert human.returncode == 0 and "f [Hz]" in human.stdout
    assert read_log(out / "log.csv").swivel is not None


def test_cli_reports_a_centre_outside_the_workspace(tmp_path):
    cmd = [sys.executable, "-m", "cdpr_pin.app.cli", "simulate", "P0", "--out", str(tmp_path)]
    result = subprocess.run([*cmd, "--robot", "offset"], capture_output=True, text=True)
    assert result.returncode == 2
    assert "not in the static workspace" in result.stderr
    assert not (tmp_path / "log.csv").exists()


def test_scoring(run_a):
    from cdpr_pin.experiments.truth import score_initial_lengths, score_poses

    _, truth = run_a
    est = truth.initial_lengths * 1.01
    score = score_initial_lengths(truth, est)
    np.testing.assert_allclose(score["percent"], 1.0)
    assert score["max_abs_error"] == pytest.approx(0.01 * truth.initial_lengths.max())
    zeta = truth.zeta[:10].copy()
    zeta[:, 0] += 0.003
    zeta[:, 5] += 0.02  # yaw
    poses = score_poses(truth, zeta, rows=np.arange(10))
    np.testing.assert_allclose(poses["position"], 0.003, atol=1e-12)
    np.testing.assert_allclose(poses["angle"], 0.02, atol=1e-9)
    with pytest.raises(LogFormatError):
        score_initial_lengths(truth, [1.0, 2.0])


@pytest.mark.parametrize("name", ["offset", "grab3"])
def test_workspace_config_of_any_under_actuated_robot(name):
    """Swing centres chosen in the static workspace: distinct, stable, feasible equilibria,
    the first nearest the home pose, the excitation reduced until the swings stay taut
    ("offset": its anchors off the COG slacken a cable at 0.5 rad/s)."""
    robot = cdpr_pin.embedded_robot(name)
    config = experiments.workspace_config(robot, swings=4, samples_per_swing=50)
    assert config.centres.shape == (4, robot.n_cables) and config.robot == name
    assert len(np.unique(np.round(config.centres, 9), axis=0)) == 4
    assert config.free_velocity.shape == (robot.n_free,)
    assert np.abs(config.free_velocity).max() <= 0.5
    for c in config.centres:
        eq = statics.inverse_geometrico_static(robot, c)
        assert eq.ok
    home = robot.home_pose[list(robot.controlled)]
    dist = np.linalg.norm(config.centres - home, axis=1)
    assert dist[0] == dist.min()
    log, _ = experiments.run_experiment(robot, config, seed=2)
    assert log.n_samples == 200 and len(log.segments) == 4
    with pytest.raises(ConfigurationError, match="under-actuated"):
        experiments.workspace_config(cdpr_pin.embedded_robot("ipanema8"))
