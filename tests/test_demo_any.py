"""``cdpr demo --robot NAME`` end to end on every embedded robot (issue 13): under-actuated
robots through a free-motion experiment chosen in their workspace (3 cables: the DK with an
IMU attitude), robots with n >= 6 cables through the fully constrained demo; the thesis
comparison only for the thesis robot."""

from __future__ import annotations

import json

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin.app.cli import main
from cdpr_pin.app.demo import run_demo
from cdpr_pin.model.loader import embedded_names

SLOW = {"offset", "grab3"}  # calibrations of 8-15 s


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in embedded_names()]
)
def test_demo_runs_on_every_embedded_robot(name, tmp_path):
    """run_demo as ``cdpr demo --robot NAME`` calls it (the CLI itself: tests/test_demo.py,
    test_the_fully_constrained_summary); seed 0."""
    out = tmp_path / "demo"
    run_demo(cdpr_pin.embedded_robot(name), out=out)
    results = json.loads((out / "results.json").read_text())
    assert results["robot"] == name
    for file in results["files"].values():
        assert (out / file).is_file(), file
    dk, sens = results["direct_kinematics"], results["sensitivity"]
    assert dk["failed"] == 0 and results["workspace"]["feasible"] > 0
    if "calibration" not in results:  # n >= 6: no free motion to calibrate from
        assert dk["max_position_error_exact_lengths"] < 1e-9
        assert dk["max_error_over_bound"] <= 1.0  # first order, +-10 mm
        assert sens["points"] == results["workspace"]["feasible"]
        return
    cal = results["calibration"]
    assert cal["converged"] and cal["max_abs_error"] < 0.01  # thesis noise model: a few mm
    assert dk["max_position_error"] < 0.05 and dk["samples"] == results["experiment"]["samples"]
    assert dk["sensors"][-1] == ("attitude" if name == "grab3" else "roll_pitch")
    assert results["config"] == ("C" if name == "thesis" else f"{name}-workspace")
    compared = {"thesis" in v for v in sens["ranges"].values()}
    assert compared == {name == "thesis"}  # the thesis's ranges for the thesis robot only


def test_the_fully_constrained_summary(tmp_path, capsys):
    assert main(["demo", "--robot", "robocrane6", "--out", str(tmp_path / "d"), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "fully constrained" in text and "wrench-feasible workspace" in text
    assert "thesis" not in text
    assert main(["demo", "--robot", "robocrane6", "--out", str(tmp_path / "d")]) == 2
    assert "--force" in capsys.readouterr().err  # the run folder is checked first


def test_a_refused_calibration_is_reported_as_skipped(monkeypatch, tmp_path):
    """A calibration the package refuses for a robot does not end the demo: the step is
    skipped with the reason and the DK uses the nominal initial lengths."""
    from cdpr_pin import calibration
    from cdpr_pin.exceptions import ConfigurationError

    def refuse(robot, log, *args, **kwargs):
        raise ConfigurationError("calibration of this robot is not supported (test)")

    monkeypatch.setattr(calibration, "calibrate", refuse)
    robot = cdpr_pin.embedded_robot("thesis")
    results = run_demo(robot, "P0", out=tmp_path / "d")
    cal = results["calibration"]
    assert cal["skipped"] and "not supported (test)" in cal["reason"]
    assert results["direct_kinematics"]["initial_lengths"] == "nominal (calibration skipped)"
    assert results["direct_kinematics"]["failed"] == 0
    assert "calibration_figure" not in results["files"]
    assert np.isfinite(results["direct_kinematics"]["max_position_error"])
