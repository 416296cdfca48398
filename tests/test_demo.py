"""The end-to-end `cdpr demo` (issue 7): files, summary numbers, JSON."""

import json

import numpy as np
import pytest

from cdpr_pin.app.cli import main


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    assert main(["demo", "--out", str(out), "--json"]) == 0
    return out


def test_demo_writes_log_results_and_figures(demo_dir):
    results = json.loads((demo_dir / "results.json").read_text())
    for name in results["files"].values():
        assert (demo_dir / name).is_file(), name
    assert results["experiment"]["samples"] == 1200 and results["experiment"]["segments"] == 6
    assert (demo_dir / "log.csv").read_text().startswith("t,segment,")  # header first
    assert json.loads((demo_dir / "log.meta.json").read_text())["comments"]


def test_demo_numbers_are_consistent(demo_dir):
    results = json.loads((demo_dir / "results.json").read_text())
    cal, dk, sens = results["calibration"], results["direct_kinematics"], results["sensitivity"]
    assert cal["converged"] and cal["well_posed"]
    error = np.array(cal["initial_lengths"]) - np.array(cal["true_initial_lengths"])
    np.testing.assert_allclose(error, cal["error"], atol=1e-12)
    assert cal["max_abs_error"] < 0.01  # thesis noise model: a few mm
    assert dk["failed"] == 0 and dk["max_position_error"] < 0.05
    lo, hi = sens["ranges"]["position"]["ours"]
    assert 1.0 < lo < hi < 10.0  # mm/mm
    assert results["workspace"]["feasible"] > 0.5 * results["workspace"]["points"]


def test_demo_human_summary(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path / "demo"), "--config", "P0"]) in (0, 1)
    text = capsys.readouterr().out
    assert "self-calibration" in text and "sensitivity over" in text
