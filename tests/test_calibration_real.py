"""Issue 16 on reduced real logs: IRMA4U FreeMotion02, every 16th row (309 rows) and every
4th row (1,234 rows), absolute swivel from the raw increments + Vicon-fitted offsets,
corrected inclinometer, load cells (tests/data/README.md). The full log:
analysis/calibration_real.py, docs/calibration_real.md.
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


def _calibrate(name: str):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the JSON's pulley frames (loader)
        robot = cdpr_pin.load_grab_json(DATA / "irma4u_robot.json")
    log = read_log(DATA / name)
    assert any("reference l0" in c and "1.898500" in c for c in log.comments)
    return calibrate(robot, log)  # defaults only


@pytest.fixture(scope="module")
def result():
    return _calibrate("freemotion02_swing16.csv")


@pytest.fixture(scope="module")
def result_25hz():
    return _calibrate("freemotion02_swing4.csv")


def test_defaults_converge_consistently(result):
    assert result.converged and result.ok, result.status
    assert 0.5 < result.consistency.chi2_ratio < 2.0
    swivel = [c for c in result.noise if c.name.startswith("sigma_")]
    assert all(c.estimated and np.radians(0.05) < c.sd < np.radians(0.4) for c in swivel)
    assert len({c.sd for c in swivel}) == 1  # the four encoders pooled into one component
    incl = [c for c in result.noise if c.name in ("roll", "pitch")]
    assert all(not c.estimable for c in incl)  # free swings: the inclinometer is not redundant


def test_error_lies_along_the_reported_weak_direction(result):
    err = result.initial_lengths - REFERENCE
    assert np.abs(err).max() < 0.008  # 5.9 mm (per-encoder noise and 5 N slack: 20 mm)
    assert np.all(np.abs(err) < 2.0 * result.std)  # the reported 2 sd cover the reference
    assert np.all(result.std >= result.std_variants["naive"])  # never below the naive sd
    weak = result.observability.weakest(1)[0]
    assert "l0 (+0.5" in weak and ", -0.4" in weak  # the (+, +, -, -) pattern
    v = result.observability.directions[:4, -1]
    along = abs(err @ v) / np.linalg.norm(err)
    assert along > 0.95, along  # the error is the weak direction


def test_25hz_log_meets_the_absolute_target(result_25hz):
    """Issue 16: absolute swivel + inclinometer within 2.5 mm of the Vicon-fitted l0, from
    the defaults, converged, the reported 2 sd covering the reference."""
    res = result_25hz
    assert res.converged and res.ok, res.status
    err = res.initial_lengths - REFERENCE
    assert np.abs(err).max() <= 2.5e-3, err  # 1.0 mm here (the previous defaults: 9.3 mm)
    assert np.all(np.abs(err) <= 2.0 * res.std), (err, res.std)
    assert np.all(res.std >= res.std_variants["naive"])
