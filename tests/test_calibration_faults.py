"""Issue 10: injected sensor faults make the calibration loud (status, warning, exit 3).

Every fault of :data:`cdpr_pin.calibration.faults.FAULTS` on a simulated config C log must
end in a result that is not ``ok``, reports the data inconsistent, warns with a
:class:`CalibrationWarning` naming a channel, and makes ``cdpr calibrate`` exit 3; the clean
log must not be flagged. The false-alarm rate over many seeds and both configs is measured by
``analysis/calibration_faults.py`` (docs/calibration_results.md), not here.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin.app import exit_codes
from cdpr_pin.app.cli import main
from cdpr_pin.calibration import CalibrationWarning, calibrate
from cdpr_pin.calibration.faults import FAULTS, inject
from cdpr_pin.exceptions import ConfigurationError, LogFormatError
from cdpr_pin.experiments.logs import write_log
from cdpr_pin.experiments.runner import load_config, run_experiment


def culprit(log, bad) -> set[str]:
    """The channels (and, for dl_i, segments) the fault changed: what must be named."""
    names = set()
    for field, prefix in (("swivel_increments", "dsigma"), ("swivel", "sigma"),
                          ("length_changes", "dl")):  # fmt: skip
        a, b = getattr(log, field), getattr(bad, field)
        if a is not None and b is not None:
            names |= {f"{prefix}_{i + 1}" for i in np.flatnonzero(np.any(a != b, axis=0))}
    ids = list(dict.fromkeys(bad.segment.tolist()))
    if log.length_changes is not None:
        rows = np.any(log.length_changes != bad.length_changes, axis=1)
        if rows.any() and not rows.all():  # one segment's dl_i
            names |= {f"segment {ids.index(k)}" for k in np.unique(bad.segment[rows])}
    if not np.array_equal(log.segment, bad.segment):
        ids = list(dict.fromkeys(bad.segment.tolist()))
        names |= {
            f"segment {ids.index(k)}" for k in np.unique(bad.segment[log.segment != bad.segment])
        }
    return names


@pytest.fixture(scope="module")
def clean():
    robot = cdpr_pin.thesis_robot()
    config = load_config("C")
    config = replace(config, samples_per_swing=np.full(config.n_segments, 80))
    log, truth = run_experiment(robot, config, seed=1)
    return robot, log, truth


def test_unknown_fault():
    with pytest.raises(ConfigurationError, match="unknown fault"):
        inject(None, "melted_cable")


def test_clean_log_is_not_flagged(clean):
    robot, log, truth = clean
    with warnings.catch_warnings():
        warnings.simplefilter("error", CalibrationWarning)
        res = calibrate(robot, log)
    assert res.ok and res.consistent, res.status
    assert res.consistency.chi2_ratio < 2.0
    err = np.abs(res.initial_lengths - truth.initial_lengths)
    assert np.all(err < 3 * res.std), (err, res.std)


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_fault_is_flagged_and_named(clean, fault):
    robot, log, truth = clean
    bad = inject(log, fault, seed=2)
    with pytest.warns(CalibrationWarning) as caught:
        res = calibrate(robot, bad)
    assert not res.ok and not res.consistent
    assert res.status.startswith("data inconsistent") or "data inconsistent" in res.status
    text = " ".join(str(w.message) for w in caught)
    flagged = " ".join(res.consistency.flagged)
    named = [c for c in culprit(log, bad) if c in flagged]
    assert named, (culprit(log, bad), res.consistency.flagged)
    assert all(c in text and c in res.status for c in named)
    if fault == "offset_segment":  # the segment is named too
        row = int(np.flatnonzero(np.any(log.length_changes != bad.length_changes, 1))[0])
        index = list(dict.fromkeys(log.segment.tolist())).index(log.segment[row])
        assert f"segment {index}" in flagged, flagged
    # never ok and wrong: a flagged result is allowed to be off, an ok one is not
    err = np.abs(res.initial_lengths - truth.initial_lengths)
    assert not (res.ok and np.any(err > 3 * res.std))


def test_nonzero_dl_in_segment_0_is_refused(clean, tmp_path, capsys):
    """Raw winch readings instead of changes: no log holds them (dk would read l0 + dl_i)."""
    _, log, _ = clean
    with pytest.raises(LogFormatError, match=r"dl_\d = 0.05 m in the first segment \(0\)"):
        inject(log, "nonzero_first_segment", seed=0)
    path = tmp_path / "raw.csv"
    write_log(path, log)
    text = path.read_text().splitlines()
    header = next(i for i, line in enumerate(text) if line.startswith("t,"))
    cols = text[header].split(",")
    j = cols.index("dl_2")
    for i in range(header + 1, len(text)):
        row = text[i].split(",")
        row[j] = repr(float(row[j]) + 0.05)
        text[i] = ",".join(row)
    path.write_text("\n".join(text) + "\n")
    assert main(["calibrate", str(path)]) == exit_codes.USAGE
    assert "dl_2 = 0.05 m in the first segment" in capsys.readouterr().err


def test_cli_exits_3_on_a_faulty_log(clean, tmp_path, capsys):
    _robot, log, _ = clean
    path = tmp_path / "stuck.csv"
    write_log(path, inject(log, "stuck_swivel", seed=0))
    with pytest.warns(CalibrationWarning):
        code = main(["calibrate", str(path), "--json"])
    assert code == exit_codes.INCONSISTENT
    assert "dsigma_" in capsys.readouterr().out


def test_registered_method_is_called_with_the_documented_arguments(clean, monkeypatch):
    """The hook another subpackage uses (e.g. method="ml_dynamic")."""
    from cdpr_pin import calibration

    robot, log, _ = clean
    seen = {}

    def entry(robot, log, *, initial_lengths, sensors, options, progress):
        seen.update(initial_lengths=initial_lengths, sensors=sensors, options=options)
        return calibrate(robot, log, "ml_inclinometer", sensors=sensors, options=options)

    monkeypatch.setattr(calibration, "_REGISTERED", {})
    calibration.register_method("ml_test", entry)
    assert "ml_test" in calibration.available_methods()
    res = calibrate(robot, log, "ml_test", max_iterations=50)
    assert res.ok and seen["options"].max_iterations == 50 and seen["initial_lengths"] is None
    assert isinstance(seen["sensors"], calibration.SensorModel)
    with pytest.raises(ConfigurationError, match="built in"):
        calibration.register_method("ml_absolute", entry)


def test_cli_exclude_removes_the_faulty_channel(clean, tmp_path, capsys):
    """The remedy the status suggests: the same faulty log without the stuck encoder (and a
    sensors file) is consistent again."""
    from cdpr_pin.calibration.faults import stuck_swivel

    _, log, _ = clean
    path = tmp_path / "stuck.csv"
    write_log(path, stuck_swivel(log, np.random.default_rng(0), cable=1))
    sensors = tmp_path / "sensors.yaml"
    sensors.write_text("swivel: {sd: 0.3 deg}\ninclinometer: {sd: 0.2 deg}\n")
    code = main(["calibrate", str(path), "--exclude", "dsigma_2", "--sensors", str(sensors)])
    out = capsys.readouterr().out
    assert code == exit_codes.OK, out
    assert "noise dsigma_1" in out and "noise dsigma_2" not in out and "weak direction" in out
