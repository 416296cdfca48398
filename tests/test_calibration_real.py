"""Issue 16 on a reduced real log: IRMA4U FreeMotion02, every 16th row (309 rows, absolute
swivel from the raw increments + Vicon-fitted offsets, corrected inclinometer, load cells;
tests/data/README.md). The full log: analysis/calibration_real.py, docs/calibration_real.md.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin.calibration import calibrate
from cdpr_pin.experiments.logs import read_log

DATA = Path(__file__).parent / "data"
#: Vicon-fitted L_offset + dl_raw[0] [m] (the log's comment line says the same)
REFERENCE = np.array([1.898500, 1.885422, 1.735147, 1.749783])


@pytest.fixture(scope="module")
def result():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the JSON's pulley frames (loader)
        robot = cdpr_pin.load_grab_json(DATA / "irma4u_robot.json")
    log = read_log(DATA / "freemotion02_swing16.csv")
    assert any("reference l0" in c and "1.898500" in c for c in log.comments)
    return calibrate(robot, log)  # defaults only


def test_defaults_converge_consistently(result):
    assert result.converged and result.ok, result.status
    assert 0.5 < result.consistency.chi2_ratio < 2.0
    swivel = [c for c in result.noise if c.name.startswith("sigma_")]
    assert all(c.estimated and np.radians(0.05) < c.sd < np.radians(0.4) for c in swivel)
    incl = [c for c in result.noise if c.name in ("roll", "pitch")]
    assert all(not c.estimable for c in incl)  # free swings: the inclinometer is not redundant


def test_error_lies_along_the_reported_weak_direction(result):
    err = result.initial_lengths - REFERENCE
    assert np.abs(err).max() < 0.025  # tens of mm, not the 160-320 mm of the old defaults
    assert np.all(np.abs(err) < 3.0 * result.std)  # 2 sd: 2.2 sd here, see the docs
    assert np.all(result.std >= result.std_variants["naive"])  # never below the naive sd
    weak = result.observability.weakest(1)[0]
    assert "l0 (+0.5" in weak and ", -0.4" in weak  # the (+, +, -, -) pattern
    v = result.observability.directions[:4, -1]
    along = abs(err @ v) / np.linalg.norm(err)
    assert along > 0.95, along  # the error is the weak direction
