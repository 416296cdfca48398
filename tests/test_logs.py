"""The log format (issues 10, 16): new optional channels, NaN where documented, non-uniform
timing, gaps, static holds, exact round trips, the real FreeMotion02 log."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import cdpr_pin
from cdpr_pin import experiments
from cdpr_pin.exceptions import ConfigurationError, LogFormatError
from cdpr_pin.experiments.log_checks import check_log_for_robot
from cdpr_pin.experiments.logs import LogWarning, MeasurementLog, as_log, read_log, write_log
from cdpr_pin.experiments.sensors import SensorSuite

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def robot():
    return cdpr_pin.thesis_robot()


@pytest.fixture(scope="module")
def two_swings(robot):
    config = experiments.config_from_dict(
        {
            "centres": [[0, 0, -1.0, 0], [0.2, 0.1, -1.1, 0]],
            "samples_per_swing": 120,
            "sensors": {"length_sd": 0.0005, "load_cell_sd": 0.1},
        }
    )
    return experiments.run_experiment(robot, config, seed=3)


def full_log(n=6, rng=None):
    rng = rng or np.random.default_rng(0)
    t = np.array([0.0, 0.01, 0.02, 0.5, 0.51, 2.0])[:n]
    segment = np.array([0, 0, 0, 1, 1, 2])[:n]
    dl = np.array([0, 0, 0, 0.05, 0.05, -0.02])[:n, None] * np.ones((1, 4))
    lengths = 1.8 + dl + rng.normal(0, 1e-3, (n, 4))
    lengths[2, 1] = np.nan  # a missing reading
    tensions = rng.uniform(2, 5, (n, 4))
    tensions[4] = np.nan
    yaw = rng.uniform(-0.1, 0.1, n)
    yaw[0] = np.nan
    return MeasurementLog(t=t, segment=segment, swivel=rng.uniform(-1, 1, (n, 4)),
                          length_changes=dl, roll_pitch=rng.uniform(-0.1, 0.1, (n, 2)),
                          lengths=lengths, tensions=tensions, yaw=yaw,
                          comments=("hand-made",))  # fmt: skip


def test_every_channel_round_trips_exactly(tmp_path):
    log = full_log()
    assert log.channels == ("sigma", "dl", "l", "tau", "roll_pitch", "yaw")
    path = write_log(tmp_path / "log.csv", log)
    back = read_log(path)
    for name in ("t", "segment", "swivel", "length_changes", "roll_pitch", "lengths",
                 "tensions", "yaw"):  # fmt: skip
        np.testing.assert_array_equal(getattr(back, name), getattr(log, name), err_msg=name)
    assert back.comments == ("hand-made",) and back.source == str(path)
    frame = pd.read_csv(path)  # header first: pandas and numpy read it as is
    assert list(frame.columns[:3]) == ["t", "segment", "sigma_1"] and frame["yaw"].isna()[0]
    assert np.genfromtxt(path, delimiter=",", names=True).dtype.names[-1] == "yaw"


def test_rows_with_readings():
    log = full_log()
    np.testing.assert_array_equal(log.rows_with("l"), [0, 1, 3, 4, 5])
    np.testing.assert_array_equal(log.rows_with("l", "tau", "yaw"), [1, 3, 5])
    with pytest.raises(LogFormatError, match="no 'x' channel"):
        log.rows_with("x")


def test_a_120_hz_log_written_by_write_log_reads_back_and_calibrates(tmp_path, robot):
    config = experiments.config_from_dict(
        {"centres": [[0, 0, -1.0, 0], [0.3, 0.0, -1.0, 0], [0, 0.3, -1.2, 0]],
         "samples_per_swing": 240, "sampling_rate": 120.0, "time_step": 1.0 / 1200}
    )  # fmt: skip
    log, truth = experiments.run_experiment(robot, config, seed=2)
    back = read_log(write_log(tmp_path / "log.csv", log))
    np.testing.assert_array_equal(back.t, log.t)  # full precision, not 6 decimals
    assert back.timing()["jitter"] < 1e-9
    from cdpr_pin.calibration import calibrate

    result = calibrate(robot, back)
    assert result.converged and np.abs(result.initial_lengths - truth.initial_lengths).max() < 0.03


def test_non_uniform_timing_gaps_and_static_holds():
    t = np.concatenate([np.arange(10) * 0.01, [0.13, 0.14], 5.0 + np.arange(5) * 0.01, [9.0]])
    t[3] += 0.002  # jitter
    segment = np.array([0] * 12 + [1] * 5 + [2])  # segment 2: a one-sample static hold
    log = MeasurementLog(t=t, segment=segment, swivel_increments=np.zeros((18, 4)))
    timing = log.timing()
    assert timing["gaps"] == 1 and timing["runs"] == 4 and timing["jitter"] == pytest.approx(0.2)
    assert [len(r) for r in log.segments] == [12, 5, 1]
    split = log.split_at_gaps()
    assert [len(r) for r in split.segments] == [10, 2, 5, 1]
    assert split.n_samples == log.n_samples and np.array_equal(split.t, log.t)
    assert log.sample_period == pytest.approx(0.01)


def test_dropped_rows_split_for_backward_differences(two_swings, robot):
    from cdpr_pin.calibration import calibrate

    log, _ = two_swings
    keep = np.ones(log.n_samples, bool)
    keep[[10, 50, 51, 130, 200]] = False  # 2 % dropped
    dropped = log.subset(np.flatnonzero(keep))
    with pytest.raises(LogFormatError, match="uniformly sampled"):
        calibrate(robot, dropped)
    split = dropped.split_at_gaps()
    assert len(split.segments) == 6
    np.testing.assert_array_equal(split.segment_length_changes()[:3], 0.0)  # pieces of seg 0
    assert calibrate(robot, split).converged


def test_simulated_load_cells_and_absolute_lengths(two_swings):
    log, truth = two_swings
    assert log.lengths is not None and log.tensions is not None
    err = log.lengths - truth.segment_lengths[truth.segment]
    assert 0.0003 < err.std() < 0.0007
    assert 0.05 < (log.tensions - truth.tensions).std() < 0.15
    assert "load cells sd 0.1 N" in log.comments[1]


def test_subset_of_a_later_segment_keeps_its_length_changes(two_swings):
    log, _ = two_swings
    later = log.subset(log.segments[1])
    assert later.segment_length_changes()[0].any()  # relative to the original first segment
    with pytest.raises(LogFormatError, match="first segment"):
        replace(later, dl_relative_to_first=True)


def test_the_real_freemotion02_log_reads(robot):
    log = read_log(DATA / "freemotion02_head.csv")
    assert log.channels == ("sigma", "l", "roll_pitch") and log.n_samples == 300
    assert log.n_cables == 4 and len(log.segments) == 1
    assert log.sample_period == pytest.approx(0.01) and log.timing()["gaps"] == 0
    assert np.ptp(log.lengths, axis=0).max() < 1e-4  # held by the winches (a few um)
    assert log.comments[0].startswith("IRMA4U")
    irma = cdpr_pin.load_grab_json(DATA / "irma4u_robot.json", far_side_wrap=True)
    check_log_for_robot(log, irma)
    with pytest.raises(LogFormatError, match=r"3 cables|has 4"):
        check_log_for_robot(replace(log, swivel=log.swivel[:, :3], lengths=None), irma)


def test_unknown_columns_warn(tmp_path):
    path = tmp_path / "log.csv"
    path.write_text("t,segment,sigma_1,temperature\n0,0,0.1,20\n")
    with pytest.warns(LogWarning, match="temperature"):
        assert read_log(path).n_cables == 1


def test_as_log(tmp_path):
    log = full_log()
    assert as_log(log) is log
    np.testing.assert_array_equal(as_log(write_log(tmp_path / "l.csv", log)).swivel, log.swivel)


def test_sensor_suite_validation():
    assert SensorSuite(length_sd=0.0).length_sd == 0.0
    with pytest.raises(ConfigurationError, match="load_cell_sd"):
        SensorSuite(load_cell_sd=-1.0)


def test_calibrate_guesses_l0_from_absolute_lengths(robot):
    from cdpr_pin.app.commands.calibrate import _initial_lengths

    log = read_log(DATA / "freemotion02_head.csv")
    guess = _initial_lengths(robot, None, log)
    np.testing.assert_allclose(guess, np.median(log.lengths, axis=0))
    np.testing.assert_array_equal(_initial_lengths(robot, [1.0, 1.1, 1.2, 1.3], log),
                                  [1.0, 1.1, 1.2, 1.3])  # fmt: skip
    assert _initial_lengths(robot, None, full_log().subset([3, 4])) is not None
