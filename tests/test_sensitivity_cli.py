"""``cdpr sensitivity``: map files, figures, JSON summary, served Meshcat scene."""

from __future__ import annotations

import json
import urllib.request

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin import sensitivity
from cdpr_pin.app.cli import main
from cdpr_pin.app.commands.sensitivity import parse_grid
from cdpr_pin.exceptions import ConfigurationError


def run_json(capsys, *argv):
    assert main(["sensitivity", "--json", *argv]) == 0
    return json.loads(capsys.readouterr().out)


def test_json_summary_and_files_match_the_api(capsys, tmp_path):
    out = run_json(capsys, "--robot", "thesis", "--grid", "7x5x5x1", "--out", str(tmp_path),
                   "--no-figures")  # fmt: skip
    data = np.load(tmp_path / "sensitivity_map.npz")
    robot = cdpr_pin.thesis_robot()
    k = 3
    idx = sensitivity.indices(robot, data["zeta"][k])
    assert data["position"][k] == pytest.approx(idx.position, rel=1e-9)
    assert out["feasible_points"] == len(data["zeta"]) <= out["grid_points"] == 175
    r = out["ranges"]["position"]
    assert r["min"] == pytest.approx(data["position"].min()) and r["report_unit"] == "mm/mm"
    assert out["ranges"]["yaw"]["report_max"] == pytest.approx(np.degrees(data["yaw"].max()) / 1000)
    pos, yaw = sensitivity.max_errors(
        robot, out["centre"]["zeta"], measurement_bound=0.02, tilt_bound=np.radians(0.2)
    )
    assert out["centre"]["position_error"] == pytest.approx(pos)
    assert out["centre"]["yaw_error"] == pytest.approx(yaw)
    assert out["measurement_bound"] == 0.02
    assert (tmp_path / "sensitivity_map.csv").is_file() and (tmp_path / "scene.html").is_file()


def test_human_output_with_figures(capsys, tmp_path):
    argv = [
        "sensitivity",
        "--robot",
        "thesis",
        "--grid",
        "5",
        "3",
        "5",
        "1",
        "--out",
        str(tmp_path),
    ]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "mm/mm" in text and "deg/mm" in text and "max position error" in text
    for name in ("sensitivity_lengths.png", "sensitivity_lengths_roll_pitch.png",
                 "accuracy_lengths.png"):  # fmt: skip
        assert (tmp_path / name).read_bytes().startswith(b"\x89PNG")


def test_view_serves_the_scene(capsys, tmp_path):
    out = run_json(capsys, "--robot", "thesis", "--grid", "3x3x3x1", "--out", str(tmp_path),
                   "--no-figures", "--view", "--serve-seconds", "0")  # fmt: skip
    assert out["url"].startswith("http://127.0.0.1:")
    with pytest.raises(OSError):  # served only while the command runs
        urllib.request.urlopen(out["url"], timeout=2)


def test_swivel_on_the_offset_robot_reports_singular(capsys, tmp_path):
    out = run_json(capsys, "--robot", "offset", "--measured", "swivel", "--grid", "3x3x3x1",
                   "--out", str(tmp_path), "--no-figures", "--color", "condition")  # fmt: skip
    assert out["singular_points"] == out["feasible_points"] > 0
    assert out["centre"]["position_error"] is None  # NaN -> null in JSON


def test_bad_options(capsys, tmp_path):
    assert main(["sensitivity", "--grid", "3x3", "--out", str(tmp_path)]) == 2
    assert main(["sensitivity", "--color", "nope", "--out", str(tmp_path)]) == 2
    with pytest.raises(ConfigurationError):
        parse_grid(["a"], 4)
    assert parse_grid(["25x20", "20", "1"], 4) == (25, 20, 20, 1)
