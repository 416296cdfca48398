"""The CLI behaves the same everywhere (issue 15): --version, help for every option, one name
per concept, the output-table convention (pandas and numpy read every table as is), one JSON
key style, --robot-json, exit codes."""

from __future__ import annotations

import argparse
import contextlib
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cdpr_pin.app import exit_codes
from cdpr_pin.app.cli import build_parser, main
from cdpr_pin.tables import column_name, sidecar_path
from cdpr_pin.warnings import PulleyFrameWarning

DATA = Path(__file__).parent / "data"
UNIT_SUFFIXES = ("_m", "_rad", "_N", "_s", "_m_per_m", "_rad_per_m", "_m_per_rad",
                 "_rad_per_rad")  # fmt: skip
UNITLESS = {"converged", "stable", "feasible", "singular", "iterations", "condition",
            "residual_norm", "segment", "ok"}  # fmt: skip


def _subparsers():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return parser, sub.choices


def test_version(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.startswith("cdpr 0.")


def test_every_option_has_help_and_the_exit_table():
    _, commands = _subparsers()
    assert set(commands) >= {"calibrate", "demo", "dk", "ik", "sensitivity", "simulate",
                             "workspace"}  # fmt: skip
    for name, parser in commands.items():
        for action in parser._actions:
            if action.help == argparse.SUPPRESS:
                continue
            assert action.help and action.help.strip(), f"cdpr {name} {action.option_strings}"
        text = parser.format_help()
        for code, _ in exit_codes.TABLE:
            assert f"  {code:>3}  " in text


#: commands whose robots are axes of a spec file (no single-robot selection)
SPEC_COMMANDS = ("study",)


def test_same_concept_same_option():
    _, commands = _subparsers()
    options = {n: {o for a in p._actions for o in a.option_strings} for n, p in commands.items()}
    for name in ("workspace", "sensitivity"):
        assert {"--grid", "--box", "--tau-min", "--tau-max", "--max-points"} <= options[name]
    assert {"--tau-min", "--tau-max"} <= options["demo"] & options["simulate"]
    for name, opts in options.items():
        assert {"--json", "--quiet"} <= opts, name
        if name not in SPEC_COMMANDS:
            assert {"--robot", "--robot-json", "--urdf", "--pulleys"} <= opts, name
        if "--out" in opts and name not in SPEC_COMMANDS:  # a study resumes in --out
            assert "--force" in opts, name
    assert "--initial-lengths" in options["calibrate"] and "--initial-lengths" in options["dk"]


def test_dk_out_refuses_to_overwrite():
    _, commands = _subparsers()
    assert "--force" in {o for a in commands["dk"]._actions for o in a.option_strings}


def test_workspace_shape_is_a_hidden_alias_of_grid(tmp_path, capsys):
    assert main(["workspace", "--shape", "3", "3", "2", "1", "--json"]) == 0
    old = json.loads(capsys.readouterr().out)
    assert main(["workspace", "--grid", "3x3x2x1", "--json"]) == 0
    new = json.loads(capsys.readouterr().out)
    assert old["points"] == new["points"] == 18 and new["grid"] == [3, 3, 2, 1]
    assert len(new["box"]) == 4 and new["elapsed_s"] > 0  # inputs recorded
    assert "--shape" not in _subparsers()[1]["workspace"].format_help()


def _read_both(path: Path):
    frame = pd.read_csv(path)
    array = np.genfromtxt(path, delimiter=",", names=True)
    assert list(frame.columns) == list(array.dtype.names)
    assert len(frame) == len(array) > 0
    return list(frame.columns), frame


def _check_names(names):
    for name in names:
        assert name in UNITLESS or name.endswith(UNIT_SUFFIXES) or name.startswith("tau_"), name


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    """Every table the CLI writes (the log has its own documented names)."""
    root = tmp_path_factory.mktemp("outputs")
    assert main(["workspace", "--grid", "3x3x2x1", "--out", str(root / "ws.csv")]) == 0
    assert main(["sensitivity", "--grid", "3x3x2x1", "--out", str(root / "sens"),
                 "--no-figures", "--quiet"]) == 0  # fmt: skip
    assert main(["simulate", "P0", "--out", str(root / "sim"), "--quiet"]) == 0
    return root


def test_every_output_table_reads_with_pandas_and_numpy(outputs):
    names, _ = _read_both(outputs / "ws.csv")
    assert names[:4] == ["grid_x_m", "grid_y_m", "grid_z_m", "grid_yaw_rad"]
    assert {"roll_rad", "tau_1_N", "feasible"} <= set(names)
    _check_names(names)
    names, _ = _read_both(outputs / "sens" / "sensitivity_map.csv")
    assert {"x_m", "yaw_rad", "position_m_per_m", "yaw_rad_per_m", "position_error_m"} <= set(names)
    _check_names(names)
    names, _ = _read_both(outputs / "sim" / "log.csv")
    assert names[:3] == ["t", "segment", "dsigma_1"]  # the log format keeps its names


def test_dk_poses_table_follows_the_convention(outputs):
    truth = json.loads((outputs / "sim" / "truth.json").read_text())
    out = outputs / "poses.csv"
    lengths = [str(v) for v in truth["initial_lengths"]]
    argv = ["dk", str(outputs / "sim" / "log.csv"), "--initial-lengths", *lengths, "--quiet"]
    assert main([*argv, "--out", str(out)]) == 0
    names, frame = _read_both(out)
    assert names == ["t_s", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad",
                     "converged", "residual_norm", "iterations", "condition", "ok"]  # fmt: skip
    _check_names(names)
    np.testing.assert_allclose(frame["x_m"], np.array(truth["zeta"])[:, 0], atol=0.05)
    meta = json.loads(sidecar_path(out).read_text())["metadata"]
    assert meta["command"] == "cdpr dk" and meta["sensors"][0] == "lengths"
    assert main([*argv, "--out", str(out)]) == 2  # exists: refused before solving
    assert main([*argv, "--out", str(outputs / "poses.npz")]) == 2


def test_sidecars_record_the_inputs(outputs):
    meta = json.loads(sidecar_path(outputs / "ws.csv").read_text())
    assert meta["format"] == "cdpr_pin.table/1" and meta["metadata"]["grid"] == [3, 3, 2, 1]
    assert meta["metadata"]["robot"] == "thesis" and len(meta["metadata"]["box"]) == 4
    assert meta["metadata"]["command"] == "cdpr workspace" and meta["metadata"]["cdpr_pin_version"]
    assert [c["name"] for c in meta["columns"]] == list(pd.read_csv(outputs / "ws.csv").columns)
    sens = json.loads((outputs / "sens" / "sensitivity_map.meta.json").read_text())
    assert sens["metadata"]["grid"] == [3, 3, 2, 1] and sens["metadata"]["measured"] == "lengths"
    summary = json.loads((outputs / "sens" / "summary.json").read_text())
    assert "elapsed_s" in summary and "seconds" not in summary
    log_meta = json.loads((outputs / "sim" / "log.meta.json").read_text())
    assert log_meta["comments"][0].startswith("simulated experiment 'P0'")
    manifest = json.loads((outputs / "sim" / "cdpr_run.json").read_text())
    assert manifest["seed"] == 0 and manifest["config"] == "P0" and "elapsed_s" in manifest


def _json_keys(value, prefix=""):
    if isinstance(value, dict):
        for k, v in value.items():
            yield k
            yield from _json_keys(v)
    elif isinstance(value, list):
        for v in value:
            yield from _json_keys(v)


def test_one_timing_key(outputs):
    for path in outputs.rglob("*.json"):
        keys = set(_json_keys(json.loads(path.read_text())))
        assert not keys & {"seconds", "elapsed", "time"}, path


def test_column_names():
    assert column_name("tau_1", "N") == "tau_1_N" and column_name("converged") == "converged"
    assert column_name("position", "m/rad") == "position_m_per_rad"


def test_workspace_npz_and_bad_out(tmp_path, capsys):
    npz = tmp_path / "ws.npz"
    assert main(["workspace", "--grid", "2", "2", "2", "1", "--out", str(npz)]) == 0
    assert np.load(npz)["zeta"].shape == (8, 6) and sidecar_path(npz).is_file()
    assert main(["workspace", "--grid", "2", "2", "2", "1", "--out", str(npz)]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["workspace", "--grid", "2x2x2x1", "--out", str(npz), "--force"]) == 0
    assert main(["workspace", "--box", "0", "1", "--grid", "2", "2", "2", "1"]) == 2


@pytest.mark.parametrize("json_file", ["thesis_grab.json", "offset_grab.json", "irma4u_robot.json"])
def test_robot_json_is_accepted_by_every_command(tmp_path, capsys, json_file):
    path = str(DATA / json_file)
    far_side = json_file == "irma4u_robot.json"  # its calibrated frames wrap the far side
    with pytest.warns(PulleyFrameWarning) if far_side else contextlib.nullcontext():
        assert main(["ik", "--robot-json", path, "--json"]) == 0
    ik = json.loads(capsys.readouterr().out)
    assert ik["robot"] == Path(json_file).stem and len(ik["lengths"]) == 4
    with pytest.warns(PulleyFrameWarning) if far_side else contextlib.nullcontext():
        assert main(["workspace", "--robot-json", path, "--grid", "3x3x2x1", "--json"]) == 0
    ws = json.loads(capsys.readouterr().out)
    assert ws["feasible"] > 0
    _, commands = _subparsers()
    for name, parser in commands.items():
        if name in SPEC_COMMANDS:
            continue
        args = parser.parse_args([*_required(parser), "--robot-json", path])
        assert args.robot_json == path, name


def _required(parser) -> list[str]:
    argv = []
    for action in parser._actions:
        if not action.option_strings:
            argv.append("x")
        elif action.required:
            argv += [action.option_strings[0], "x"]
    return argv


def test_irma4u_home_pose_is_inside_the_workspace():
    import cdpr_pin
    from cdpr_pin import statics

    robot = cdpr_pin.load_grab_json(DATA / "irma4u_robot.json", far_side_wrap=True)
    eq = statics.inverse_geometrico_static(robot, robot.home_pose[list(robot.controlled)])
    assert eq.feasible and np.allclose(eq.zeta, robot.home_pose, atol=1e-6)
    lengths = robot.inverse_kinematics(robot.home_pose).lengths
    assert np.all((lengths > 1.0) & (lengths < 2.5))  # the real log: 1.74-1.90 m


def test_bologna_l0_gives_the_home_pose(tmp_path):
    import cdpr_pin

    data = json.loads((DATA / "thesis_grab.json").read_text())
    ref = cdpr_pin.thesis_robot()
    zeta = np.array([0.2, -0.1, -1.1, 0.0, 0.0, 0.1])
    from cdpr_pin import statics

    eq = statics.inverse_geometrico_static(ref, zeta[list(ref.controlled)])
    active = [a for a in data["actuator"] if a["active"]]
    for act, length in zip(active, eq.lengths):
        act["winch"]["l0"] = float(length)
    path = tmp_path / "robot.json"
    path.write_text(json.dumps(data))
    robot = cdpr_pin.load_grab_json(path)
    np.testing.assert_allclose(robot.home_pose, eq.zeta, atol=1e-7)


def test_quiet_silences_progress(tmp_path, capsys):
    assert main(["workspace", "--grid", "3x3x2x1", "--quiet"]) == 0
    assert capsys.readouterr().err == ""
    assert main(["workspace", "--grid", "3x3x2x1"]) == 0
    err = capsys.readouterr().err
    assert "static workspace: 18/18 (100 %)" in err and "\r" not in err  # plain lines


def test_copy_of_the_real_robot_is_documented():
    readme = (DATA / "README.md").read_text()
    assert "irma4u_robot.json" in readme and "UACDPR_SelfCalibration" in readme
    assert "freemotion02_head.csv" in readme
