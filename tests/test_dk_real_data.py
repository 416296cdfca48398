"""DK on real data (issue 16): 400 rows of the IRMA4U FreeMotion02 log (tests/data/README.md),
against the Vicon pose of every row."""

from pathlib import Path

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin.dk import direct_kinematics_series
from cdpr_pin.kinematics.orientation import get as get_orientation

DATA = Path(__file__).parent / "data"
#: Measured noise of this robot (the data's README): swivel 0.16 deg, inclinometer 0.4 deg,
#: length model error 0.4-0.9 mm rms.
MEASURED = {"lengths": 0.7e-3, "swivel": np.radians(0.16), "roll_pitch": np.radians(0.4)}


@pytest.fixture(scope="module")
def freemotion():
    data = np.loadtxt(DATA / "freemotion02_reduced.csv", delimiter=",", comments="#", skiprows=12)
    robot = cdpr_pin.load_grab_json(DATA / "irma4u_robot.json", far_side_wrap=True)
    return robot, {
        "t": data[:, 0],
        "segment": data[:, 1].astype(int),
        "swivel": data[:, 2:6],
        "lengths": data[:, 6:10],
        "roll_pitch": data[:, 10:12],
        "truth": data[:, 12:18],
    }


def errors(zeta_rpy, truth):
    """Position [mm] and rotation angle [deg] errors per row."""
    rpy = get_orientation("rpy")
    pos = 1e3 * np.linalg.norm(zeta_rpy[:, :3] - truth[:, :3], axis=1)
    M = np.swapaxes(rpy.matrix(zeta_rpy[:, 3:]), 1, 2) @ rpy.matrix(truth[:, 3:])
    angle = np.degrees(np.arccos(np.clip(0.5 * (np.einsum("nii->n", M) - 1.0), -1.0, 1.0)))
    return pos, angle


@pytest.mark.parametrize("mode", ["fixed", "weighted"])
def test_all_sensors_converge_on_real_data(freemotion, mode):
    """Lengths + swivel + roll/pitch: every row converges (the old 1e-12 step tolerance flagged
    correct rows "not converged"), errors against Vicon at the level the data allow (full
    log: benchmarks/bench_dk_real.py)."""
    robot, d = freemotion
    weights = MEASURED if mode == "weighted" else None
    res = direct_kinematics_series(
        robot, d["truth"][0] + 0.01, d["lengths"], d["swivel"], d["roll_pitch"], weights,
        roll_pitch_mode=mode, segment=d["segment"],
    )  # fmt: skip
    assert res.converged.all(), list(res.failures.items())[:3]
    assert res.ok.mean() > 0.95  # the rest flagged inconsistent, with reasons
    pos, angle = errors(res.zeta_rpy, d["truth"])
    assert np.median(pos) < 3.5 and np.median(angle) < 2.0  # this excerpt: 2.5-2.8 mm, 1.5 deg
    assert np.percentile(pos, 95) < 10.0
    assert np.median(res.iterations) <= 6  # fast swings at 100 Hz: 3-7 Gauss-Newton steps


def test_lengths_and_roll_pitch_do_not_drift_silently(freemotion):
    """Lengths + roll/pitch alone: yaw is ill-determined on this robot (~23 deg of yaw per mm
    of length error); no row is accepted (ok) on the yaw + 180 deg branch, and the branch
    window keeps the series on the start branch."""
    robot, d = freemotion
    res = direct_kinematics_series(
        robot, d["truth"][0], d["lengths"], roll_pitch=d["roll_pitch"], segment=d["segment"]
    )
    _, angle = errors(res.zeta_rpy, d["truth"])
    yaw_error = np.abs((res.zeta_rpy[:, 5] - d["truth"][:, 5] + np.pi) % (2 * np.pi) - np.pi)
    assert not res.ok[angle > 90].any()
    assert np.count_nonzero(yaw_error > np.radians(135)) == 0  # kept off the yaw + 180 branch
    assert (~res.ok).mean() > 0.9  # flagged: ill-determined yaw
    reasons = list(res.failures.values())
    assert sum("ill-determined" in why for why in reasons) > 0.9 * len(reasons)
