"""Bad-input corpus (issue 10), Python API: experiments, outputs, robot loading, grids.

Cases that today end in a non-CdprError exception in code owned by others are marked
``xfail(strict=True)`` with the fix to make; they turn into failures once fixed.
"""

from __future__ import annotations

import numpy as np
import pytest
from bad_input_helpers import expect

import cdpr_pin
from cdpr_pin import experiments
from cdpr_pin.app.commands import check_grid_size, parse_grid
from cdpr_pin.exceptions import (
    ConfigurationError,
    LogFormatError,
    OutputError,
    ParametrizationError,
    RobotDescriptionError,
)
from cdpr_pin.experiments.logs import write_log
from cdpr_pin.experiments.sensors import SensorSuite
from cdpr_pin.experiments.truth import read_truth, score_initial_lengths, score_poses
from cdpr_pin.kinematics.spatial import as_pose
from cdpr_pin.model.loader import embedded_paths, load_robot
from cdpr_pin.outputs import RunFolder, check_output_file, write_text


@pytest.fixture(scope="module")
def robot():
    return cdpr_pin.thesis_robot()


@pytest.fixture(scope="module")
def small_run(robot):
    config = experiments.config_from_dict({"centres": [[0, 0, -1.0, 0]], "samples_per_swing": 20})
    return experiments.run_experiment(robot, config, seed=1)


BASE = {"centres": [[0, 0, -1.0, 0]], "samples_per_swing": 20}
CONFIG_CASES = {
    "centre_string": ({"centres": [["0", 0, -1.0, 0]]}, r"centres: expected .*finite numbers"),
    "centre_ragged": ({"centres": [[0, 0, -1.0, 0], [0, 0]]}, r"centres must be a \(K, n\)"),
    "rate_string": ({"sampling_rate": "fast"}, r"sampling_rate.*finite number.*'fast'"),
    "rate_zero": ({"sampling_rate": 0}, r"sampling_rate.*> 0"),
    "pause_negative": ({"pause": -1.0}, r"pause.*>= 0"),
    "pause_string": ({"pause": "1 s"}, r"pause.*'1 s'"),
    "samples_wrong_count": ({"samples_per_swing": [10, 10]}, r"one per centre \(1\)"),
    "samples_float": ({"samples_per_swing": 20.5}, r"samples_per_swing must be an integer"),
    "samples_one": ({"samples_per_swing": 1}, r"integer >= 2"),
    "velocity_strings": ({"excitation": {"free_velocity": ["0.5", 0]}}, r"free_velocity"),
    "excitation_key": ({"excitation": {"kick": 1}}, r"excitation takes only 'free_velocity'"),
    "unknown_key": ({"colour": 1}, r"unknown keys \['colour'\]"),
    "sensor_string": ({"sensors": {"swivel_error": "0.5"}}, r"sensors\.swivel_error.*'0\.5'"),
    "sensor_negative": ({"sensors": {"inclinometer_sd": -1}}, r"sensors\.inclinometer_sd"),
    "sensor_unknown": ({"sensors": {"gyro": 1}}, r"sensors: unknown keys \['gyro'\]"),
    "sensor_winch_flag": ({"sensors": {"winch_encoders": "yes"}}, r"winch_encoders.*true or"),
    "sensor_position": ({"sensors": {"inclinometer_position": [0, 0]}}, r"3 numbers \[m\]"),
    "sensor_encoders": ({"sensors": {"encoders": "optical"}}, r"encoders must be one of"),
    "sensors_not_mapping": ({"sensors": [1]}, r"sensors: expected a mapping"),
}


@pytest.mark.parametrize("case", sorted(CONFIG_CASES))
def test_bad_experiment_config(case):
    edit, pattern = CONFIG_CASES[case]
    expect(lambda: experiments.config_from_dict({**BASE, **edit}, "my.yaml"), ConfigurationError,
           pattern)  # fmt: skip


def test_config_file_errors(tmp_path):
    expect(lambda: experiments.load_config("E"), ConfigurationError, r"'E': no such file.*P0")
    path = tmp_path / "c.yaml"
    path.write_bytes(b"name: caf\xe9\n")
    expect(lambda: experiments.load_config(path), ConfigurationError, r"c\.yaml: not UTF-8")
    path.write_text("centres: [\n")
    expect(lambda: experiments.load_config(path), ConfigurationError, r"cannot read .*c\.yaml")


@pytest.mark.parametrize("seed", [-1, 1.5, "3", True])
def test_bad_seed(robot, seed):
    expect(lambda: experiments.run_experiment(robot, "P0", seed=seed), ConfigurationError,
           r"seed: expected an integer >= 0")  # fmt: skip


def test_bad_scores(small_run):
    _, truth = small_run
    expect(lambda: score_initial_lengths(truth, "abc"), LogFormatError, r"estimate: expected")
    expect(lambda: score_initial_lengths(truth, [1.0, 2.0]), LogFormatError, r"shape \(4,\)")
    expect(lambda: score_poses(truth, np.zeros(7)), LogFormatError, r"poses of 6 values")


def test_bad_truth_files(tmp_path):
    path = tmp_path / "truth.json"
    path.write_bytes(b'{"format": "caf\xe9"}')
    expect(lambda: read_truth(path), LogFormatError, r"cannot read ground truth .*truth\.json")
    path.write_text('{"format": "cdpr_pin.ground_truth/1"}')
    expect(lambda: read_truth(path), LogFormatError, r"missing \[")


def test_output_paths_are_checked(tmp_path, small_run):
    log, _ = small_run
    expect(lambda: write_log(tmp_path / "no" / "log.csv", log), OutputError,
           r"folder .*no does not exist")  # fmt: skip
    (tmp_path / "folder").mkdir()
    expect(lambda: write_log(tmp_path / "folder", log), OutputError, r"is a folder")
    (tmp_path / "file").write_text("x")
    expect(lambda: write_text(tmp_path / "file" / "a.txt", "x"), OutputError, r"is a file")
    expect(lambda: check_output_file(tmp_path / "file"), OutputError, r"exists; use --force")
    expect(lambda: RunFolder(tmp_path / "file"), OutputError, r"--out .*file: is a file")
    expect(lambda: RunFolder(tmp_path / "file" / "sub"), OutputError, r"is a file, not a folder")
    (tmp_path / "folder" / "notes.txt").write_text("mine")
    expect(lambda: RunFolder(tmp_path / "folder", force=True), OutputError,
           r"not empty and holds no cdpr run \(notes\.txt\)")  # fmt: skip


def test_robot_loading_api(tmp_path):
    urdf, yaml_path = embedded_paths("thesis")
    expect(lambda: load_robot(urdf, yaml_path, orientation="quaternion"), ParametrizationError,
           r"unknown parametrization 'quaternion'")  # fmt: skip
    expect(lambda: load_robot(urdf, yaml_path, controlled=["x", "y", "z"]), RobotDescriptionError,
           r"need 4 distinct coordinates")  # fmt: skip
    expect(lambda: cdpr_pin.embedded_robot("nope"), RobotDescriptionError,
           r"unknown embedded robot 'nope'; have \('thesis'")  # fmt: skip
    expect(lambda: load_robot(tmp_path / "none.urdf", yaml_path), RobotDescriptionError,
           r"URDF file not found: .*none\.urdf")  # fmt: skip


def test_grids():
    expect(lambda: parse_grid(["a"], 4), ConfigurationError, r"--grid: expected integers")
    expect(lambda: parse_grid(["3x3"], 4), ConfigurationError, r"need 4 positive counts")
    expect(lambda: check_grid_size((400, 400, 400, 1)), ConfigurationError,
           r"64,000,000 points, about [\d.]+ h of CPU and [\d.]+ GiB .*--max-points")  # fmt: skip


# -- other owners' entry points: xfail until fixed -----------------------------------------
@pytest.mark.xfail(
    strict=True,
    raises=AttributeError,
    reason="calibration/__init__.py: calibrate() reads log.roll_pitch of a list; fix: "
    "`log = as_log(log)` (cdpr_pin.experiments.logs) instead of the str/PathLike test",
)
def test_calibrate_rejects_a_non_log(robot):
    from cdpr_pin.calibration import calibrate

    expect(lambda: calibrate(robot, [1, 2, 3]), LogFormatError, r"expected a MeasurementLog")


@pytest.mark.xfail(
    strict=True,
    reason="calibration: max_iterations=-1 runs 0 iterations and returns; fix: reject "
    "max_iterations < 1 with ConfigurationError in calibrate()",
)
def test_calibrate_rejects_negative_max_iterations(robot, small_run):
    from cdpr_pin.calibration import calibrate

    log, _ = small_run
    expect(lambda: calibrate(robot, log, max_iterations=-1), ConfigurationError, "max_iterations")


def test_dk_rejects_negative_max_iterations(robot):
    lengths = robot.inverse_kinematics(robot.home_pose).lengths
    expect(lambda: cdpr_pin.direct_kinematics(robot, robot.home_pose, lengths=lengths,
                                              roll_pitch=[0, 0], max_iterations=-1),
           ConfigurationError, "max_iterations")  # fmt: skip


def test_pose_of_strings(robot):
    expect(lambda: robot.kinematics(["a"] * 6), ConfigurationError, "zeta")
    expect(lambda: robot.inverse_kinematics_batch([["a"] * 6]), ConfigurationError, "zetas")
    expect(lambda: as_pose("x" * 6), ConfigurationError, "zeta: expected numbers")


def test_lengths_of_strings(robot):
    from cdpr_pin import statics

    expect(lambda: statics.direct_geometrico_static(robot, ["a"] * 4), ConfigurationError,
           "lengths")  # fmt: skip


def test_sensor_suite_direct():
    expect(lambda: SensorSuite(length_error=float("nan")), ConfigurationError, "length_error")
