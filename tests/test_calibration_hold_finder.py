"""Static holds in a continuous log (issue 16): the hold finder cuts one-segment logs with
transit, stale AHRS values, NaN and irregular time stamps into holds; the calibration of
the cut log is that of the per-hold log; free swings are not turned into holds."""

from __future__ import annotations

import dataclasses
import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin.app.cli import main
from cdpr_pin.calibration import CalibrationOptions, calibrate
from cdpr_pin.calibration.hold_finder import find_holds, resolve
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.experiments.continuous_holds import continuous_log
from cdpr_pin.experiments.logs import LogWarning, read_log, write_log
from cdpr_pin.experiments.static_holds import simulate_static_holds

DATA = Path(__file__).parent / "data"
ROBOT_JSON = DATA / "irma4u_robot.json"


@pytest.fixture(scope="module")
def irma4u():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the documented pulley-frame warning of this JSON
        return cdpr_pin.load_grab_json(ROBOT_JSON)


@pytest.fixture(scope="module")
def holds8(irma4u):
    log, truth = simulate_static_holds(irma4u, 8, 6, seed=3, travel=5.0)
    cont, ref, rows = continuous_log(log, seed=1, lead_in_s=2.0)
    return cont, ref, rows, truth


def _first(x):
    x = np.asarray(x, dtype=float)
    return x[np.argmax(np.isfinite(x), axis=0), np.arange(x.shape[1])]


def test_continuous_log_has_what_a_lab_log_has(holds8):
    cont, ref, rows, _ = holds8
    assert len(cont.segments) == 1 and cont.n_samples > 5 * ref.n_samples
    assert np.isnan(cont.lengths).any() and np.isnan(cont.tensions).any()
    assert np.isnan(cont.yaw).any()
    steps = np.diff(cont.t)
    assert steps.max() / steps.min() > 1.5  # irregular time stamps
    repeated = np.all(cont.roll_pitch[1:] == cont.roll_pitch[:-1], axis=1)
    assert repeated.sum() > 50  # the AHRS repeats its values between fresh samples
    np.testing.assert_array_equal(cont.t[rows], ref.t)


def test_finder_recovers_the_hold_rows(holds8):
    cont, ref, rows, _ = holds8
    cut = find_holds(cont, "auto")
    assert cut.applied and cut.holds == 8
    np.testing.assert_array_equal(cut.rows, rows)  # transit and stale AHRS rows dropped
    np.testing.assert_array_equal(cut.label, ref.segment)
    assert cut.stale_rows == 24 and cut.transit_rows > 150
    assert cut.rows_dropped == cont.n_samples - ref.n_samples
    assert "8 holds" in cut.describe()
    # segment ids of the setpoints, each with the transit towards it: cut the same way
    setpoint = np.maximum(np.searchsorted(rows, np.arange(cont.n_samples)), 0)
    setpoint = ref.segment[np.minimum(setpoint, len(rows) - 1)]
    by_setpoint = dataclasses.replace(cont, segment=setpoint)
    log, cut3, static = resolve(by_setpoint, "auto")
    assert static and cut3.applied and np.array_equal(cut3.rows, rows)
    log, cut2, static = resolve(cont, "auto")
    assert cut2.length_shift is not None and cut2.rows_dropped == cut.rows_dropped
    assert static and log.n_samples == ref.n_samples and len(log.segments) == 8
    np.testing.assert_array_equal(log.swivel_increments[0], 0.0)


def test_continuous_log_calibrates_like_the_per_hold_log(holds8):
    cont, ref, rows, truth = holds8
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res_ref = calibrate(cdpr_pin_robot(), ref)
        res = calibrate(cdpr_pin_robot(), cont)
    assert res.ok and res_ref.ok, (res.status, res_ref.status)
    assert res.extra["holds"]["applied"] and res.extra["holds"]["holds"] == 8
    # l0 refers to the first row of the continuous log (a lead-in transit before hold 1)
    shift = _first(cont.lengths) - _first(cont.lengths[rows])
    assert np.abs(shift).max() > 0.04
    l0 = res.initial_lengths - shift
    assert np.all(np.abs(l0 - res_ref.initial_lengths) <= 0.1 * res_ref.std)
    err = np.abs(l0 - truth.initial_lengths)
    assert np.all(err <= 2.0 * res.std) and err.max() < 5e-3
    # sigma0 at the first row too: the lead-in started 5 deg away from hold 1
    d_sigma = np.angle(np.exp(1j * (res.sigma0 - res_ref.sigma0)))
    np.testing.assert_allclose(d_sigma, math.radians(5.0), atol=0.1 * res_ref.sigma0_std.max())
    np.testing.assert_array_equal(res.extra["hold_rows"], rows)


def cdpr_pin_robot():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return cdpr_pin.load_grab_json(ROBOT_JSON)


def test_cli_cuts_a_continuous_log(holds8, tmp_path, capsys):
    cont, _, rows, _ = holds8
    path = write_log(tmp_path / "continuous.csv", cont)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        status = main(["calibrate", str(path), "--robot-json", str(ROBOT_JSON), "--json"])
    payload = json.loads(capsys.readouterr().out)
    assert status == 0
    assert payload["holds"]["holds"] == 8 and payload["holds"]["rows_kept"] == len(rows)
    with pytest.raises(SystemExit):
        main(["calibrate", str(path), "--robot-json", str(ROBOT_JSON), "--holds", "maybe"])


def test_hold_modes(holds8):
    cont, ref, _, _ = holds8
    log, cut, static = resolve(cont, "off")
    assert log is cont and not static and not cut.applied
    log, cut, static = resolve(cont, "segments")  # one segment that moves: not static
    assert log is cont and not static and not cut.applied
    log, cut, static = resolve(ref, "auto")  # per-hold segments: as given
    assert log is ref and static and not cut.applied and cut.holds == 8
    with pytest.raises(ConfigurationError):
        CalibrationOptions(holds="maybe")
    with pytest.raises(ConfigurationError):
        resolve(cont, "sometimes")


def test_a_real_free_swing_is_not_cut_into_holds():
    swing = read_log(DATA / "freemotion02_swing4.csv")  # 25 Hz, no per-row lengths
    for mode in ("auto", "find"):
        log, cut, static = resolve(swing, mode)
        assert log is swing and not cut.applied and not static, cut.describe()
    head = read_log(DATA / "freemotion02_head.csv")  # a rest, then a swing; locked winches
    log, cut, static = resolve(head, "auto")
    assert log is head and not cut.applied and not static
    # twice the same (rest + swing): two rests at the same lengths are not holds
    twice = dataclasses.replace(
        head, t=np.concatenate([head.t, head.t + head.t[-1] - head.t[0] + 1.0]),
        **{f: np.concatenate([getattr(head, f)] * 2) for f in ("segment", "swivel", "lengths",
                                                                "roll_pitch")},
        line_numbers=None,
    )  # fmt: skip
    log, cut, static = resolve(twice, "auto")
    assert cut.holds == 2 and not cut.applied and not static
    assert "lengths do not change" in cut.reason


def test_mixed_log_swinging_segment_is_free_motion(holds8):
    _, ref, _, _ = holds8
    # a swing after the holds: hold 8's readings with swivel and roll/pitch oscillating
    last = ref.segments[-1][-1]
    k = np.arange(1, 121)
    wave = np.sin(2 * np.pi * k / 15.0)[:, None]
    swing = dict(
        t=ref.t[last] + 5.0 + 0.1 * k, segment=np.full(len(k), 8),
        swivel_increments=ref.swivel_increments[last] + math.radians(8.0) * wave,
        lengths=np.tile(ref.lengths[last], (len(k), 1)),
        tensions=np.tile(ref.tensions[last], (len(k), 1)),
        roll_pitch=ref.roll_pitch[last] + math.radians(6.0) * wave,
        yaw=np.full(len(k), ref.yaw[last]),
    )  # fmt: skip
    both = dataclasses.replace(
        ref, **{f: np.concatenate([getattr(ref, f), v]) for f, v in swing.items()}
    )
    log, cut, static = resolve(both, "auto")
    assert log is both and not static and not cut.applied
    assert "swing" in cut.reason
    log, cut, static = resolve(both, "find")  # asked for: the holds only
    assert static and cut.applied and cut.holds == 8 and log.n_samples == ref.n_samples


def test_holds_without_transit_in_one_segment(irma4u):
    log, _ = simulate_static_holds(irma4u, 8, 10, seed=2, travel=5.0)
    one = dataclasses.replace(log, segment=np.zeros(log.n_samples, dtype=int))
    cut = find_holds(one, "auto")  # a drift step within a hold does not split it
    assert cut.applied and cut.holds == 8
    np.testing.assert_array_equal(cut.label, log.segment)


def test_smooth_transit_at_50_hz(irma4u):
    log, _ = simulate_static_holds(irma4u, 8, 100, seed=2, travel=8.0, rate=50.0)
    cont, _, rows = continuous_log(log, seed=2, rate=50.0, smooth=True, stale_every=5)
    cut = find_holds(cont, "auto")  # transits that start and stop at rest
    assert cut.applied and cut.holds == 8
    assert set(rows) <= set(cut.rows)
    assert len(cut.rows) - len(rows) < 0.05 * len(rows)  # near-rest transit rows only


def test_continuous_log_leaves_its_input_alone(irma4u):
    log, _ = simulate_static_holds(irma4u, 2, 3, seed=0, travel=5.0)
    before = log.lengths.copy()
    continuous_log(log, seed=0, nan_fraction=0.5)
    np.testing.assert_array_equal(log.lengths, before)


def test_empty_ahrs_cells_are_dropped_rows(holds8, tmp_path):
    cont, ref, _, _ = holds8
    stale = np.flatnonzero(np.all(cont.roll_pitch[1:] == cont.roll_pitch[:-1], axis=1)) + 1
    path = write_log(tmp_path / "continuous.csv", cont)
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    cols = [header.index("roll"), header.index("pitch")]
    for r in stale:  # the AHRS gave nothing at these rows
        cells = lines[r + 1].split(",")
        for c in cols:
            cells[c] = ""
        lines[r + 1] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.warns(LogWarning, match=f"{len(stale)} rows without a roll/pitch"):
        log = read_log(path)
    assert log.n_samples == cont.n_samples - len(stale)
    cut = find_holds(log, "auto")
    assert cut.applied and cut.holds == 8 and cut.stale_rows == 0
    np.testing.assert_array_equal(log.t[cut.rows], ref.t)
