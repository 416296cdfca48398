"""The `cdpr ik` subcommand: human and JSON output, robot selection, errors."""

import json

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin.app.cli import main
from cdpr_pin.model.loader import embedded_paths


def run_json(capsys, *argv):
    assert main(["ik", "--json", *argv]) == 0
    return json.loads(capsys.readouterr().out)


def test_ik_json_matches_python_api(capsys):
    pose = [0.1, -0.05, -0.9, 0.02, -0.01, 0.1]
    out = run_json(capsys, "--pose", *map(str, pose))
    ik, jac = cdpr_pin.thesis_robot().kinematics(np.array(pose))
    np.testing.assert_allclose(out["lengths"], ik.lengths)
    np.testing.assert_allclose(out["swivel"], ik.swivel)
    np.testing.assert_allclose(out["J_lengths"], jac.lengths)
    assert out["robot"] == "thesis" and len(out["tangency"]) == 4


def test_ik_human_output(capsys):
    assert main(["ik", "--robot", "offset"]) == 0
    text = capsys.readouterr().out
    assert "length [mm]" in text and "J_swivel" in text and "cable_4" in text


def test_ik_with_urdf_and_pulleys(capsys):
    urdf, yaml_path = embedded_paths("offset")
    out = run_json(capsys, "--urdf", str(urdf), "--pulleys", str(yaml_path))
    assert out["robot"] == "offset"


def test_ik_errors_are_reported(capsys):
    assert main(["ik", "--robot", "nosuchrobot"]) == 2
    assert "unknown embedded robot" in capsys.readouterr().err
    assert main(["ik", "--robot", "thesis", "--pulleys", "x.yaml"]) == 2
    with pytest.raises(SystemExit):
        main(["ik", "--pose", "1", "2"])
