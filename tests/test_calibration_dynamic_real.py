"""ml_dynamic on real data: 1 s of the IRMA4U FreeMotion02 log (tests/data/README.md), a
stretch where the platform is pushed by hand, i.e. not free motion. The adequacy check must
see it and the method must say so: fall back to the kinematic result, or, without one,
return ``ok=False`` (and raise with ``raise_on_failure``)."""

from pathlib import Path

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin.calibration.dynamic import DynamicOptions, calibrate_dynamic
from cdpr_pin.calibration.problem import NoiseModel
from cdpr_pin.exceptions import ConvergenceError
from cdpr_pin.experiments.logs import MeasurementLog

DATA = Path(__file__).parent / "data"
ROWS = 100  # t = 14.47-15.46 s
#: Measured noise of this robot (the data's README): swivel 0.16 deg, inclinometer 0.4 deg.
NOISE = NoiseModel(swivel_amplitude=np.radians(0.16) * np.sqrt(3),
                   inclinometer_sd=np.radians(0.4), length_change_amplitude=1e-5,
                   length_model_sd=1e-5)  # fmt: skip


@pytest.fixture(scope="module")
def pushed():
    """Robot, log (absolute swivel, roll/pitch, lengths locked) and the logged lengths."""
    data = np.loadtxt(DATA / "freemotion02_reduced.csv", delimiter=",", comments="#", skiprows=12)
    data = data[:ROWS]
    robot = cdpr_pin.load_grab_json(DATA / "irma4u_robot.json", far_side_wrap=True)
    log = MeasurementLog(t=data[:, 0], segment=data[:, 1].astype(int), swivel=data[:, 2:6],
                         length_changes=np.zeros((ROWS, 4)), roll_pitch=data[:, 10:12])  # fmt: skip
    return robot, log, data[0, 6:10]


def _options(start):
    return DynamicOptions(swivel="absolute", length_changes="exact", start=start, windows=(None,),
                          max_iterations=3, cog_prior_sd=0.01, inertia_prior_sd=0.2,
                          modes=False)  # fmt: skip


def _assert_inadequate(res):
    a = res.adequacy
    assert not a.adequate and a.F > 10 * a.F_limit, a
    assert a.ljung_box_median_p < 1e-3  # coloured residuals
    assert "dynamic model inadequate for the data" in res.status and not res.consistent


def test_pushed_platform_falls_back_to_the_kinematic_result(pushed):
    robot, log, lengths = pushed
    res = calibrate_dynamic(robot, log, lengths, noise=NOISE, options=_options("kinematic"))
    _assert_inadequate(res)
    assert res.ok and res.fallback and res.status.startswith("fallback to ml_inclinometer")
    np.testing.assert_array_equal(res.l0, res.kinematic_lengths)
    assert not np.array_equal(res.l0, res.dynamic_lengths)


def test_pushed_platform_without_kinematic_result_is_refused(pushed):
    robot, log, lengths = pushed
    with pytest.raises(ConvergenceError, match="inadequate") as info:
        calibrate_dynamic(robot, log, lengths, noise=NOISE, options=_options("guess"),
                          raise_on_failure=True)  # fmt: skip
    res = info.value.diagnostics
    _assert_inadequate(res)
    assert not res.ok and not res.fallback and res.kinematic_lengths is None
