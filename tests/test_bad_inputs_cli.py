"""Bad-input corpus (issue 10), CLI arguments: every case exits with status 2 and a message
on stderr naming the option or file at fault and what is expected, before any long
computation (output paths, grid sizes, log units, log/robot mismatch are checked first)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from cdpr_pin.app.cli import main
from cdpr_pin.outputs import RunFolder, write_text

DATA = Path(__file__).parent / "data"
LOG = ("t,segment,sigma_1,sigma_2,sigma_3,sigma_4,roll,pitch\n"
       "0,0,0.8,-0.8,0.8,-0.8,0.01,0.02\n0.01,0,0.8,-0.8,0.8,-0.8,0.01,0.02\n")  # fmt: skip


def run_cli(capsys, argv, *patterns, status=2):
    """Run ``cdpr argv``; usage errors (argparse) and input errors both exit with ``status``."""
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse: usage error
        code = exc.code
    err = capsys.readouterr().err
    assert code == status, err
    for pattern in patterns:
        assert re.search(pattern, err), f"{pattern!r} not in {err!r}"
    return err


@pytest.fixture
def files(tmp_path):
    (tmp_path / "log.csv").write_text(LOG)
    (tmp_path / "degrees.csv").write_text(LOG.replace("0.8,", "45.8,"))
    (tmp_path / "header.csv").write_text(LOG.splitlines()[0] + "\n")
    (tmp_path / "latin1.csv").write_bytes(LOG.encode() + b"# \xb0\n")
    (tmp_path / "three.csv").write_text("t,segment,sigma_1,sigma_2,sigma_3\n0,0,0.1,0.2,0.3\n")
    mm = "t,segment,sigma_1,sigma_2,sigma_3,sigma_4,l_1,l_2,l_3,l_4\n0,0,0.8,-0.8,0.8,-0.8"
    (tmp_path / "mm.csv").write_text(mm + ",950,950,950,950\n")
    (tmp_path / "afile").write_text("x")
    return tmp_path


CASES = {
    "seed_negative": (
        ["simulate", "P0", "--out", "{d}/o", "--seed", "-1"],
        [r"--seed: expected an integer >= 0, got -1"],
    ),
    "seed_text": (["demo", "--seed", "one"], [r"--seed: expected an integer >= 0, got 'one'"]),
    "config_missing": (["simulate", "E", "--out", "{d}/o"], [r"'E': no such file.*P0"]),
    "simulate_out_file": (["simulate", "P0", "--out", "{d}/afile"], [r"--out .*afile: is a file"]),
    "out_under_file": (["simulate", "P0", "--out", "{d}/afile/run"], [r"afile is a file"]),
    "workspace_out_missing_dir": (
        ["workspace", "--out", "{d}/no/ws.csv"],
        [r"folder .*no does not exist"],
    ),
    "workspace_out_dir": (["workspace", "--out", "{d}"], [r"is a folder, expected a file"]),
    "workspace_out_exists": (["workspace", "--out", "{d}/afile"], [r"exists; use --force"]),
    "workspace_out_suffix": (["workspace", "--out", "{d}/ws.txt"], [r"use a \.csv or \.npz"]),
    "grid_huge": (
        ["sensitivity", "--grid", "400", "400", "400", "1", "--out", "{d}/s"],
        [r"64,000,000 points, about [\d.]+ h .* GiB", r"--max-points"],
    ),
    "grid_count": (["workspace", "--grid", "3x3"], [r"--grid: need 4 positive counts"]),
    "grid_text": (["workspace", "--grid", "a", "b", "c", "d"], [r"--grid: expected integers"]),
    "grid_zero": (["workspace", "--grid", "3", "0", "3", "1"], [r"need 4 positive counts"]),
    "box_count": (["workspace", "--box", "0", "1"], [r"--box needs 8 values .*got 2"]),
    "box_order": (
        ["workspace", "--box", *"1 0 0 1 -1.5 -0.5 0 0".split()],
        [r"--box: need low <= high"],
    ),
    "box_nan": (
        ["workspace", "--box", "nan", *"1 0 1 -1.5 -0.5 0 0".split()],
        [r"--box: expected a finite number"],
    ),
    "tau_order": (["workspace", "--tau-min", "5", "--tau-max", "1"], [r"need 0 <= min < max"]),
    "tau_negative": (["sensitivity", "--tau-min", "-1", "--out", "{d}/s"], [r"0 <= min"]),
    "max_points_zero": (
        ["workspace", "--max-points", "0"],
        [r"--max-points: .*>= 1, got 0"],
    ),
    "color": (["sensitivity", "--color", "nope", "--out", "{d}/s"], [r"--color must be one of"]),
    "measured": (["sensitivity", "--measured", "tension", "--out", "{d}/s"], [r"invalid choice"]),
    "robot_unknown": (["ik", "--robot", "nosuch"], [r"unknown embedded robot 'nosuch'"]),
    "robot_twice": (
        ["ik", "--robot", "thesis", "--robot-json", "{data}/thesis_grab.json"],
        [r"give one robot selection, not --robot and --robot-json"],
    ),
    "urdf_alone": (["ik", "--urdf", "x.urdf"], [r"--urdf needs --pulleys"]),
    "robot_json_missing": (["ik", "--robot-json", "{d}/none.json"], [r"cannot read .*none"]),
    "pulleys_missing": (["ik", "--pulleys", "{d}/none.yaml"], [r"cannot read .*none\.yaml"]),
    "orientation": (["ik", "--orientation", "quaternion"], [r"unknown parametrization"]),
    "pose_nan": (["ik", "--pose", "0", "0", "nan", "0", "0", "0"], [r"NaN or inf"]),
    "pose_short": (["ik", "--pose", "0", "0"], [r"--pose: expected 6 arguments"]),
    "log_missing": (["calibrate", "{d}/none.csv"], [r"cannot read .*none\.csv"]),
    "log_header_only": (["calibrate", "{d}/header.csv"], [r"header\.csv: no data rows"]),
    "log_latin1": (["calibrate", "{d}/latin1.csv"], [r"latin1\.csv: not UTF-8 text"]),
    "log_degrees": (
        ["calibrate", "{d}/degrees.csv"],
        [
            r"degrees\.csv: line 2: sigma_1 = "
            r"45\.8 .*radians, not degrees"
        ],
    ),
    "log_millimetres": (["calibrate", "{d}/mm.csv"], [r"mm\.csv: l_i up to 950 m .*millimetres"]),
    "log_cables": (
        ["calibrate", "{d}/three.csv"],
        [
            r"three\.csv: the log has 3 cables "
            r"\(sigma_1..sigma_3\) but robot 'thesis' has 4"
        ],
    ),
    "initial_lengths_count": (
        ["calibrate", "{d}/log.csv", "--initial-lengths", "1.8", "1.8"],
        [r"--initial-lengths: need 4 positive lengths"],
    ),
    "initial_lengths_text": (
        ["calibrate", "{d}/log.csv", "--initial-lengths", "x"],
        [r"--initial-lengths: expected a number, got 'x'"],
    ),
    "max_iterations": (
        ["calibrate", "{d}/log.csv", "--max-iterations", "-1"],
        [r"--max-iterations: expected an integer >= 1, got -1"],
    ),
    "method": (["calibrate", "{d}/log.csv", "--method", "magic"], [r"invalid choice: 'magic'"]),
    "dk_log_missing": (["dk", "{d}/none.csv"], [r"cannot read .*none\.csv"]),
    "dk_log_degrees": (["dk", "{d}/degrees.csv"], [r"sigma_1 = 45\.8 .*radians"]),
}


def _argv(case, files):
    return [a.format(d=files, data=DATA) for a in CASES[case][0]]


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_cli_arguments(capsys, files, case):
    run_cli(capsys, _argv(case, files), *CASES[case][1])


def test_demo_refuses_a_foreign_folder_before_computing(capsys, files):
    (files / "mine").mkdir()
    write_text(files / "mine" / "notes.txt", "keep")
    run_cli(capsys, ["demo", "--out", str(files / "mine")], r"holds no cdpr run \(notes\.txt\)")
    run_cli(capsys, ["demo", "--out", str(files / "mine"), "--force"], r"holds no cdpr run")
    assert (files / "mine" / "notes.txt").read_text() == "keep"


def test_previous_run_needs_force(capsys, files):
    run = RunFolder(files / "old", command="cdpr simulate")
    with run.writing() as folder:
        write_text(folder / "log.csv", "old")
    run_cli(capsys, ["sensitivity", "--out", str(files / "old")], r"previous run .*--force")
    with RunFolder(files / "old", force=True).writing() as folder:  # a rerun with --force
        write_text(folder / "log.csv", "new")
    assert (files / "old" / "log.csv").read_text() == "new"
    write_text(files / "old" / "extra.txt", "x")
    run_cli(capsys, ["simulate", "P0", "--out", str(files / "old"), "--force"],
            r"besides the files of a previous run it holds \['extra\.txt'\]")  # fmt: skip
    assert (files / "old" / "log.csv").read_text() == "new"  # foreign files: never replaced


def test_dk_initial_swivel_of_the_wrong_length(capsys, files):
    log = files / "inc.csv"
    log.write_text(LOG.replace("sigma_", "dsigma_").replace("0.8,-0.8,0.8,-0.8", "0,0,0,0"))
    run_cli(capsys, ["dk", str(log), "--initial-swivel", "0.1", "0.2", "--sensors", "swivel"],
            r"initial.swivel: expected 4 values")  # fmt: skip


def test_dk_cable_count_mismatch(capsys, files):
    run_cli(capsys, ["dk", str(files / "three.csv"), "--initial-lengths", *["1.8"] * 4],
            r"3 cables .* robot 'thesis' has 4")  # fmt: skip
