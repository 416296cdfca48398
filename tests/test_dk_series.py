"""DK over logs: the docs/cli.md session, segment restarts, warm-start refresh, branch check."""

import json

import numpy as np
import pytest

import cdpr_pin
import cdpr_pin.reporting  # imported before capsys: its progress binds sys.stderr
from cdpr_pin.app.cli import main
from cdpr_pin.dk import direct_kinematics_log, direct_kinematics_series
from cdpr_pin.experiments.logs import read_log
from cdpr_pin.experiments.truth import read_truth
from cdpr_pin.kinematics.spatial import rotation_angle, rpy_matrix


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """``cdpr simulate C|D --out runs/X --seed 1`` (docs/cli.md), once per module."""
    root = tmp_path_factory.mktemp("runs")
    runs = {}
    for config in ("C", "D"):
        assert main(["simulate", config, "--out", str(root / config), "--seed", "1"]) == 0
        runs[config] = root / config
    return runs


@pytest.mark.parametrize("config", ["C", "D"])
def test_docs_cli_session_has_no_failed_sample(simulated, tmp_path, capsys, config):
    """docs/cli.md: ``cdpr simulate D --out runs/D; cdpr dk runs/D/log.csv --initial-lengths
    ...`` (true l0 from truth.json): every sample ok, poses within the noise of the truth."""
    run = simulated[config]
    truth = read_truth(run / "truth.json")
    l0 = [str(v) for v in truth.initial_lengths]
    out = tmp_path / "poses.csv"
    capsys.readouterr()
    code = main(["dk", str(run / "log.csv"), "--initial-lengths", *l0, "--out", str(out), "--json"])
    payload = json.loads(capsys.readouterr().out)
    assert code == 0 and payload["n_failed"] == 0, payload["failures"][:3]
    assert payload["n_restarts"] == len(np.unique(truth.segment))  # one per segment
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    err = np.linalg.norm(table[:, 1:4] - truth.zeta[:, :3], axis=1)
    angle = [
        rotation_angle(rpy_matrix(a), rpy_matrix(b))
        for a, b in zip(table[:, 4:7], truth.zeta[:, 3:])
    ]
    assert np.median(err) < 0.01 and np.max(err) < 0.05  # 4 mm length noise
    assert np.degrees(np.max(angle)) < 10.0


def test_without_restarts_the_session_fails(simulated):
    """What the restarts fix (issue 10): one warm-started series over several segments crosses
    to the next swing centre (> max_offset) and fails; with restarts nothing fails."""
    robot = cdpr_pin.embedded_robot("thesis")
    log, truth = read_log(simulated["D"] / "log.csv"), read_truth(simulated["D"] / "truth.json")
    log = log.subset(np.flatnonzero(log.segment < 3))
    lengths = truth.initial_lengths + log.length_changes
    kw = dict(max_offset=(0.05, 0.3))
    flat = direct_kinematics_series(
        robot, robot.home_pose, lengths=lengths, roll_pitch=log.roll_pitch, **kw
    )
    per_segment = direct_kinematics_log(
        robot, log, truth.initial_lengths, sensors=("lengths", "roll_pitch"), **kw
    )
    assert per_segment.n_failed == 0 and per_segment.restarts == (0, 200, 400)
    assert flat.n_failed > 100 and len(flat.failures) == flat.n_failed  # a reason per sample
    assert all("far from the guess" in why or "diverging" in why for why in flat.failures.values())


def test_failed_sample_is_retried_from_the_segment_guess():
    """A jump between samples larger than max_offset: the sample fails from the warm start
    (the previous pose) and is retried from the segment's guess, which recovers it."""
    robot = cdpr_pin.embedded_robot("thesis")
    zetas = np.tile(robot.home_pose, (6, 1))
    zetas[3:, 0] += 0.3  # jump between samples 2 and 3
    ik = robot.inverse_kinematics_batch(zetas)
    guess = robot.home_pose + np.r_[0.15, 0, 0, 0, 0, 0]  # the segment's centre
    kw = dict(lengths=ik.lengths, roll_pitch=zetas[:, 3:5], max_offset=(0.2, 0.3))
    res = direct_kinematics_series(robot, guess, **kw)
    assert res.ok.all(), res.failures
    np.testing.assert_allclose(res.zeta, zetas, atol=1e-9)
    assert res.restarts == (0, 3)  # sample 3 retried from the segment guess


def test_bounds_keep_the_solver_on_its_branch():
    """Bounds on a coordinate: the iterates stay inside, and a solution beyond is flagged."""
    robot = cdpr_pin.embedded_robot("thesis")
    zeta = robot.home_pose + np.r_[0.05, 0.02, -0.1, 0.03, -0.02, 0.0]
    ik = robot.inverse_kinematics(zeta)
    guess = zeta + np.r_[0, 0, 0, 0, 0, 0.5]
    res = cdpr_pin.direct_kinematics(
        robot, guess, ik.lengths, roll_pitch=zeta[3:5], bounds={"yaw": (0.3, 0.7)}
    )
    assert not res.ok and not res.converged and "bound" in res.status
    assert 0.3 <= res.zeta_rpy[5] <= 0.7
    free = cdpr_pin.direct_kinematics(robot, guess, ik.lengths, roll_pitch=zeta[3:5])
    assert free.ok and abs(free.zeta[5] - zeta[5]) < 1e-9


def test_branch_window_flags_a_yaw_drift():
    """The series keeps yaw within branch_window of the segment's first guess: samples of a
    platform turned by more than that are flagged (not silently accepted)."""
    robot = cdpr_pin.embedded_robot("thesis")
    zetas = np.tile(robot.home_pose, (31, 1))
    zetas[:, 5] = np.linspace(0.0, np.radians(60), 31)  # 2 deg per sample
    ik = robot.inverse_kinematics_batch(zetas)
    kw = dict(lengths=ik.lengths, roll_pitch=zetas[:, 3:5])
    res = direct_kinematics_series(robot, zetas[0], **kw, branch_window=np.radians(45))
    inside = zetas[:, 5] < np.radians(45)
    assert res.ok[inside].all() and not res.ok[~inside].any()
    assert all("bound" in res.failures[k] for k in np.flatnonzero(~inside))
    wide = direct_kinematics_series(robot, zetas[0], **kw, branch_window=None)
    assert wide.ok.all()
    np.testing.assert_allclose(wide.zeta, zetas, atol=1e-9)
