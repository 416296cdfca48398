"""The CLI on robots of any cable count: ``cdpr workspace`` (wrench-feasible poses for
n >= 6, its table and sidecar), ``cdpr sensitivity`` (3 cables with an IMU, 8 cables with
lengths alone)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

import cdpr_pin
from cdpr_pin import sensitivity
from cdpr_pin.app.cli import main
from cdpr_pin.statics.wrench_workspace import box_wrenches, wrench_feasible_workspace
from cdpr_pin.tables import sidecar_path

WRENCH = ["--wrench", "1", "1", "1", "0.2", "0.2", "0.2"]


def run_json(capsys, *argv):
    assert main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_workspace_wrench_mode(capsys, tmp_path):
    grid = ["--grid", "5", "5", "4", "1", "1", "1"]
    out = run_json(capsys, "workspace", "--robot", "robocrane6", *WRENCH, *grid,
                   "--out", str(tmp_path / "ws.npz"))  # fmt: skip
    robot = cdpr_pin.embedded_robot("robocrane6")
    ws = wrench_feasible_workspace(
        robot, None, (5, 5, 4, 1, 1, 1), box_wrenches((1, 1, 1), (0.2, 0.2, 0.2))
    )
    assert out["points"] == 100 and out["feasible"] == int(ws.feasible.sum()) > 0
    assert out["grid"] == [5, 5, 4, 1, 1, 1] and len(out["box"]) == 6
    np.testing.assert_array_equal(np.load(tmp_path / "ws.npz")["feasible"], ws.feasible)
    # the table convention: one header row, names with units, the inputs in the sidecar
    csv = tmp_path / "ws.csv"
    run_json(capsys, "workspace", "--robot", "robocrane6", *WRENCH, *grid, "--out", str(csv))
    frame = pd.read_csv(csv)
    array = np.genfromtxt(csv, delimiter=",", names=True)
    assert list(frame.columns) == list(array.dtype.names)
    assert list(frame.columns) == ["x_m", "y_m", "z_m", "e1_rad", "e2_rad", "e3_rad",
                                   "feasible", "margin_N", "rank"]  # fmt: skip
    np.testing.assert_array_equal(frame["feasible"].to_numpy(), ws.feasible.astype(int))
    np.testing.assert_allclose(frame["margin_N"], ws.margin, rtol=1e-15)
    meta = json.loads(sidecar_path(csv).read_text())["metadata"]
    assert meta["wrench_half_widths"] == [1, 1, 1, 0.2, 0.2, 0.2] and meta["grid"] == out["grid"]
    assert main(["workspace", "--robot", "robocrane6", *grid, "--out", str(csv)]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["workspace", "--robot", "robocrane6", *grid, "--out", str(csv), "--force"]) == 0


def test_workspace_wrench_needs_six_cables(capsys):
    assert main(["workspace", "--robot", "thesis", *WRENCH]) == 2
    assert "--wrench" in capsys.readouterr().err
    assert main(["workspace", "--robot", "ipanema8", "--box", "0", "1"]) == 2
    assert "--box needs 12 values" in capsys.readouterr().err
    assert main(["workspace", "--robot", "ipanema8", "--plot", "ws.png"]) == 2
    assert "--plot" in capsys.readouterr().err


def test_sensitivity_of_three_cables_with_an_imu(capsys, tmp_path):
    argv = ["sensitivity", "--robot", "grab3", "--grid", "3", "3", "3", "--no-figures"]
    out = run_json(capsys, *argv, "--out", str(tmp_path / "a"))
    assert out["measured_angles"] == ["roll", "pitch", "yaw"] and out["feasible_points"] > 0
    data = np.load(tmp_path / "a" / "sensitivity_map.npz")
    robot = cdpr_pin.embedded_robot("grab3")
    idx = sensitivity.indices(robot, data["zeta"][0], measured_angles=("roll", "pitch", "yaw"))
    assert data["position"][0] == pytest.approx(idx.position, rel=1e-9)
    assert main([*argv, "--angles", "roll", "pitch", "--out", str(tmp_path / "b")]) == 2
    assert "at least 4 cables" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()  # refused before any work


def test_sensitivity_of_eight_cables(capsys, tmp_path):
    out = run_json(capsys, "sensitivity", "--robot", "ipanema8", "--grid", "3", "3", "3", "1",
                   "1", "1", "--out", str(tmp_path))  # fmt: skip
    assert out["measured_angles"] == [] and out["feasible_points"] == 27
    position = out["ranges"]["position"]
    assert 2.0 < position["min"] <= position["max"] < 4.0  # m/m, as docs/any_robot.md
    assert "figure_measured" in out["files"] and "figure_tilt" not in out["files"]
    robot = cdpr_pin.embedded_robot("ipanema8")
    data = np.load(tmp_path / "sensitivity_map.npz")
    idx = sensitivity.indices(robot, data["zeta"][4])
    assert data["position"][4] == pytest.approx(idx.position, rel=1e-9)
