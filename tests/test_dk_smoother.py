"""The fixed-interval DK smoother (cdpr_pin.dk.smoother, issue 16): on measurements simulated
along the real IRMA4U swing (the Vicon poses of tests/data/freemotion02_reduced.csv)."""

from pathlib import Path

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin.dk import DKError, blocktri, direct_kinematics_smooth
from cdpr_pin.dk.smoother import HARDWARE_STD
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.kinematics import cables
from cdpr_pin.kinematics.spatial import rpy_matrix

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def swing():
    """The robot and a real trajectory (400 rows, 100 Hz) with its exact measurements."""
    data = np.loadtxt(DATA / "freemotion02_reduced.csv", delimiter=",", comments="#", skiprows=12)
    robot = cdpr_pin.load_grab_json(DATA / "irma4u_robot.json", far_side_wrap=True)
    return robot, data[:, 0], data[:, 12:18]


def exact(robot, zeta):
    """Lengths, swivel and roll/pitch (N, ...) of RPY poses zeta (N, 6)."""
    R = np.array([rpy_matrix(z[3:]) for z in zeta])
    p_WA = zeta[:, None, :3] + np.einsum("kij,nj->kni", R, robot.p_PA)
    pul = robot.pulleys
    g = cables.geometry(p_WA, pul.p_WD, pul.R_WD, pul.radius)
    return {"lengths": g.lengths, "swivel": g.swivel, "roll_pitch": zeta[:, 3:5].copy()}


def noisy(meas, seed, scale=1.0):
    rng = np.random.default_rng(seed)
    return {k: v + scale * HARDWARE_STD[k] * rng.standard_normal(v.shape) for k, v in meas.items()}


def errors(zeta, truth):
    e = zeta - truth
    e[:, 3:] = (e[:, 3:] + np.pi) % (2 * np.pi) - np.pi
    return e


def test_smoother_beats_per_sample_and_its_std_covers_the_error(swing):
    robot, t, truth = swing
    meas = noisy(exact(robot, truth), seed=1)
    res = direct_kinematics_smooth(robot, truth[0], **meas, t=t)
    assert res.converged.all() and res.ok.mean() > 0.98, res.segment_status
    e, e0 = errors(res.zeta_rpy, truth), errors(res.per_sample.zeta_rpy, truth)
    pos, pos0 = np.linalg.norm(e[:, :3], axis=1), np.linalg.norm(e0[:, :3], axis=1)
    ang, ang0 = np.linalg.norm(e[:, 3:], axis=1), np.linalg.norm(e0[:, 3:], axis=1)
    assert np.median(pos) < 0.7 * np.median(pos0)
    assert np.median(ang) < 0.7 * np.median(ang0)
    coverage = np.mean(np.abs(e) <= 2.0 * res.std, axis=0)  # Gaussian: 0.95
    assert np.all(coverage > 0.88), coverage
    assert np.all(res.std < 2.0 * np.std(e0, axis=0))  # not vacuous: tighter than per-sample


def test_noise_free_measurements_are_recovered(swing):
    robot, t, truth = swing
    tight = {"lengths": 1e-7, "swivel": 1e-7, "roll_pitch": 1e-7}
    res = direct_kinematics_smooth(
        robot, truth[0] + 0.003, **exact(robot, truth), weights=tight, t=t
    )
    assert res.ok.all()
    e = errors(res.zeta_rpy, truth)
    assert np.max(np.abs(e[:, :3])) < 1e-6 and np.max(np.abs(e[:, 3:])) < 1e-5


def test_segments_restart_and_are_not_smoothed_across(swing):
    """Two swings about different centres (the winches moved by 5 cm in x between them): each
    segment is smoothed on its own; one segment across the jump smears it."""
    robot, t, truth = swing
    moved = truth.copy()
    moved[200:, 0] += 0.05
    meas = noisy(exact(robot, moved), seed=2)
    segment = np.r_[np.zeros(200, int), np.ones(200, int)]
    guesses = np.array([moved[0], moved[200]])
    res = direct_kinematics_smooth(robot, guesses, **meas, t=t, segment=segment)
    assert res.restarts == (0, 200) and res.ok.mean() > 0.98
    err = np.linalg.norm(errors(res.zeta_rpy, moved)[:, :3], axis=1)
    assert err[198:202].max() < 4.0 * np.median(err)
    flat = direct_kinematics_smooth(robot, moved[0], **meas, t=t, process_std=res.process_std,
                                    max_offset=(0.1, 1.0))  # fmt: skip
    err_flat = np.linalg.norm(errors(flat.zeta_rpy, moved)[:, :3], axis=1)
    assert err_flat[198:202].max() > max(2.5 * err[198:202].max(), 0.008)  # smeared: 12 mm


def test_a_segment_that_does_not_converge_is_flagged(swing):
    robot, t, truth = swing
    meas = noisy(exact(robot, truth), seed=3)
    res = direct_kinematics_smooth(robot, truth[0], **meas, t=t, process_std=[0.5] * 6,
                                   max_iterations=1)  # fmt: skip
    assert not res.converged.any() and not res.ok.any()
    assert "not converged after 1 iterations" in res.segment_status[0]
    with pytest.raises(DKError, match="not converged"):
        res.raise_if_failed()


def test_heading_with_drifting_bias(swing):
    """A yaw sensor with an unknown offset and a slow drift (an inclinometer's or AHRS's yaw):
    the bias is estimated along the log and the yaw improves."""
    robot, t, truth = swing
    meas = noisy(exact(robot, truth), seed=4)
    rng = np.random.default_rng(5)
    drift = 0.3 + np.radians(0.5) * (t - t[0]) / (t[-1] - t[0])
    heading = truth[:, 5] + drift + np.radians(0.1) * rng.standard_normal(len(t))
    plain = direct_kinematics_smooth(robot, truth[0], **meas, t=t)
    res = direct_kinematics_smooth(robot, truth[0], **meas, t=t, heading=heading)
    yaw, yaw0 = (np.abs(errors(r.zeta_rpy, truth)[:, 5]) for r in (res, plain))
    assert np.median(yaw) < 0.7 * np.median(yaw0)
    assert np.median(np.abs(res.heading_bias - drift)) < np.radians(0.2)


def test_drifting_inclinometer_bias(swing):
    """Roll/pitch with a slow drift (the real inclinometer's roll error wanders by +-0.5 deg
    over the log): with ``tilt_bias`` the drift is estimated from the geometry (lengths and
    swivel angles) and the roll improves."""
    robot, t, truth = swing
    meas = noisy(exact(robot, truth), seed=8)
    rng = np.random.default_rng(9)
    s = (t - t[0]) / (t[-1] - t[0])
    drift = np.radians(0.6) * np.c_[np.sin(np.pi * s), s - 0.5]
    meas["roll_pitch"] = exact(robot, truth)["roll_pitch"] + drift
    meas["roll_pitch"] += np.radians(0.1) * rng.standard_normal(drift.shape)
    plain = direct_kinematics_smooth(robot, truth[0], **meas, t=t, tilt_bias="off")
    res = direct_kinematics_smooth(robot, truth[0], **meas, t=t, tilt_bias=True)
    assert res.converged.all()
    roll, roll0 = (np.abs(errors(r.zeta_rpy, truth)[:, 3]) for r in (res, plain))
    assert np.median(roll) < 0.6 * np.median(roll0)
    assert np.median(np.abs(res.tilt_bias - drift)) < np.radians(0.15)
    with pytest.raises(ConfigurationError, match="tilt_bias"):
        direct_kinematics_smooth(robot, truth[0], meas["lengths"], meas["swivel"], t=t,
                                 tilt_bias=True)  # fmt: skip


def test_compliance_estimated_from_tensions(swing):
    """Cable stretch ``c (tau - mean tau)`` hidden in the measured lengths: the compliance is
    estimated from the log (no truth) and the positions improve."""
    robot, t, truth = swing
    meas = exact(robot, truth)
    rng = np.random.default_rng(6)
    tau = 50.0 + 40.0 * np.sin(2 * np.pi * 0.7 * t[:, None] + rng.uniform(0, 6, 4))
    c = np.array([2.5e-5, 3.0e-5, 2.6e-5, 1.8e-5])
    meas["lengths"] = meas["lengths"] - c * (tau - tau.mean(axis=0))
    meas = noisy(meas, seed=7, scale=0.3)
    res = direct_kinematics_smooth(robot, truth[0], **meas, t=t, tensions=tau,
                                   compliance="estimate")  # fmt: skip
    plain = direct_kinematics_smooth(robot, truth[0], **meas, t=t)
    assert np.all(np.abs(res.compliance - c) < 0.1 * c), res.compliance
    assert np.all(np.abs(res.compliance - c) < 3.0 * res.compliance_std)
    pos = [np.median(np.linalg.norm(errors(r.zeta_rpy, truth)[:, :3], axis=1))
           for r in (res, plain)]  # fmt: skip
    assert pos[0] < 0.8 * pos[1]


def test_block_tridiagonal_solve_and_selected_inverse():
    rng = np.random.default_rng(0)
    K, d = 6, 5
    M = rng.standard_normal((K * d, K * d))
    band = np.abs(np.subtract.outer(np.arange(K * d) // d, np.arange(K * d) // d)) <= 1
    H = (M @ M.T) * band + K * d * np.eye(K * d)
    A = np.array([H[k * d : (k + 1) * d, k * d : (k + 1) * d] for k in range(K)])
    B = np.array([H[k * d : (k + 1) * d, (k + 1) * d : (k + 2) * d] for k in range(K - 1)])
    g = rng.standard_normal((K, d))
    x = np.linalg.solve(H, g.ravel()).reshape(K, d)
    f = blocktri.factor(A, B)
    np.testing.assert_allclose(blocktri.solve(f, g), x, atol=1e-12)
    np.testing.assert_allclose(blocktri.banded_solve(A, B, g), x, atol=1e-12)
    Sigma, C = blocktri.selected_inverse(f)
    Hi = np.linalg.inv(H)
    for k in range(K - 1):
        np.testing.assert_allclose(Sigma[k], Hi[k * d : (k + 1) * d, k * d : (k + 1) * d],
                                   atol=1e-12)  # fmt: skip
        np.testing.assert_allclose(C[k], Hi[k * d : (k + 1) * d, (k + 1) * d : (k + 2) * d],
                                   atol=1e-12)  # fmt: skip


def test_bad_input_is_refused(swing):
    robot, t, truth = swing
    meas = exact(robot, truth[:10])
    with pytest.raises(ConfigurationError, match="t:"):
        direct_kinematics_smooth(robot, truth[0], **meas, t=t[:9])
    with pytest.raises(ConfigurationError, match="increase"):
        direct_kinematics_smooth(robot, truth[0], **meas, t=t[:10][::-1])
    with pytest.raises(ConfigurationError, match="tensions"):
        direct_kinematics_smooth(robot, truth[0], **meas, t=t[:10], compliance=2e-5)
    with pytest.raises(ConfigurationError, match="order"):
        direct_kinematics_smooth(robot, truth[0], **meas, t=t[:10], order=3)


@pytest.mark.filterwarnings("ignore::cdpr_pin.warnings.PulleyFrameWarning")  # far-side wrap
def test_cli_smooth_on_the_real_excerpt(tmp_path, capsys):
    """``cdpr dk LOG --smooth --json`` on the 400 real rows (absolute swivel, lengths held
    constant): every segment converges, the poses are closer to Vicon than per sample."""
    from cdpr_pin.app.cli import main
    from cdpr_pin.experiments.logs import MeasurementLog, write_log

    data = np.loadtxt(DATA / "freemotion02_reduced.csv", delimiter=",", comments="#", skiprows=12)
    n = len(data)
    log = MeasurementLog(t=data[:, 0], segment=data[:, 1].astype(int), swivel=data[:, 2:6],
                         length_changes=np.zeros((n, 4)), roll_pitch=data[:, 10:12])  # fmt: skip
    path = write_log(tmp_path / "log.csv", log)
    robot = str(DATA / "irma4u_robot.json")
    l0 = [str(v) for v in data[0, 6:10]]
    base = ["dk", str(path), "--robot-json", robot, "--initial-lengths", *l0,
            "--guess", *(str(v) for v in data[0, 12:18])]  # fmt: skip
    capsys.readouterr()
    code = main([*base, "--smooth", "--json", "--out", str(tmp_path / "poses.csv")])
    out = capsys.readouterr()
    payload = __import__("json").loads(out.out)
    assert code in (0, 3) and payload["smoothed"] and payload["n_not_converged"] == 0
    assert all(s["status"] == "converged" for s in payload["segments"])
    table = np.genfromtxt(tmp_path / "poses.csv", delimiter=",", names=True)
    assert "sd_y_m" in table.dtype.names
    xyz = np.c_[table["x_m"], table["y_m"], table["z_m"]]
    err = np.linalg.norm(xyz - data[:, 12:15], axis=1)
    code0 = main([*base, "--json", "--std", "0.5e-3", "0.0028", "0.007"])
    per = __import__("json").loads(capsys.readouterr().out)
    xyz0 = np.c_[per["poses"]["x_m"], per["poses"]["y_m"], per["poses"]["z_m"]]
    err0 = np.linalg.norm(xyz0 - data[:, 12:15], axis=1)
    assert code0 in (0, 3) and np.median(err) < np.median(err0)
    assert payload["choices"]["compliance"] == "off (auto: no tensions)"
    assert payload["choices"]["tilt_bias"].startswith("on (auto")  # the real drift is seen
    assert main([*base, "--smooth", "--tilt-bias"]) in (0, 3)
    human = capsys.readouterr().out
    assert "smoothed" in human and "converged (" in human
    assert "tilt bias: on (requested)" in human and "uncertainty: correlated" in human
    assert main([*base, "--smooth", "--tilt-bias", "off", "--uncertainty", "white",
                 "--compliance", "off", "--json"]) in (0, 3)  # fmt: skip
    off = __import__("json").loads(capsys.readouterr().out)
    assert off["choices"]["tilt_bias"] == "off (requested)"
    assert off["choices"]["uncertainty"] == "white sensor noise"


def test_auto_choices_follow_the_sensors(swing):
    """Defaults: the tilt bias is tried with swivel angles (kept only when it drifts), skipped
    without them; the compliance is estimated with tensions, skipped without (or on a short
    log); every choice is reported with its reason."""
    robot, t, truth = swing
    meas = noisy(exact(robot, truth), seed=10)
    res = direct_kinematics_smooth(robot, truth[0], **meas, t=t)  # white noise: no drift
    assert res.tilt_bias is None and res.compliance is None
    assert res.choices["tilt_bias"].startswith("off (auto: tried, no drift")
    assert res.choices["compliance"] == "off (auto: no tensions)"
    no_swivel = direct_kinematics_smooth(robot, truth[0], meas["lengths"],
                                         roll_pitch=meas["roll_pitch"], t=t)  # fmt: skip
    assert "no swivel angles" in no_swivel.choices["tilt_bias"]
    rng = np.random.default_rng(11)
    tau = 50.0 + 40.0 * np.sin(2 * np.pi * 0.7 * t[:, None] + rng.uniform(0, 6, 4))
    with_tau = direct_kinematics_smooth(robot, truth[0], **meas, t=t, tensions=tau)
    assert with_tau.compliance is not None and "estimated (auto" in with_tau.choices["compliance"]
    assert np.all(np.abs(with_tau.compliance) < 3.0 * with_tau.compliance_std + 2e-6)  # none
    short = {k: v[:30] for k, v in meas.items()}
    few = direct_kinematics_smooth(robot, truth[0], **short, t=t[:30], tensions=tau[:30])
    assert "fewer than" in few.choices["compliance"] and few.compliance is None
    assert "shorter than" in few.choices["tilt_bias"] and few.tilt_bias is None
    flat = direct_kinematics_smooth(robot, truth[0], **meas, t=t, tensions=np.full((400, 4), 50.0))
    assert "not observable" in flat.choices["compliance"]
    off = direct_kinematics_smooth(robot, truth[0], **meas, t=t, tensions=tau, compliance="off",
                                   tilt_bias="off", uncertainty="white")  # fmt: skip
    assert off.compliance is None and off.choices["tilt_bias"] == "off (requested)"
    assert off.variance_inflation is None
    with pytest.raises(ConfigurationError, match="tilt_bias"):
        direct_kinematics_smooth(robot, truth[0], **meas, t=t, tilt_bias="maybe")
    with pytest.raises(ConfigurationError, match="noise"):
        direct_kinematics_smooth(robot, truth[0], **meas, t=t, noise="estimate")


def test_auto_tilt_bias_kept_when_the_inclinometer_drifts(swing):
    robot, t, truth = swing
    meas = noisy(exact(robot, truth), seed=8)
    s = (t - t[0]) / (t[-1] - t[0])
    drift = np.radians(0.6) * np.c_[np.sin(np.pi * s), s - 0.5]
    meas["roll_pitch"] = exact(robot, truth)["roll_pitch"] + drift
    res = direct_kinematics_smooth(robot, truth[0], **meas, t=t)
    assert res.tilt_bias is not None and "drift rms" in res.choices["tilt_bias"]
    assert np.median(np.abs(res.tilt_bias - drift)) < np.radians(0.15)


@pytest.mark.filterwarnings("ignore::cdpr_pin.warnings.PulleyFrameWarning")  # far-side wrap
def test_auto_choices_do_not_hurt_a_simulated_log():
    """A simulated log of the runner (thesis robot, no drift, no stretch): the defaults give
    the errors of the plain smoother (the tilt bias tried and dropped), 2-sd coverage about
    0.95 in position."""
    from dataclasses import replace

    from cdpr_pin.dk.problem import DEFAULT_STD
    from cdpr_pin.dk.series import log_measurements, segment_guesses
    from cdpr_pin.experiments.runner import load_config, run_experiment
    from cdpr_pin.kinematics.orientation import convert_pose

    robot = cdpr_pin.thesis_robot()
    config = load_config("B")
    config = replace(config, samples_per_swing=np.full(config.n_segments, 80))
    log, truth = run_experiment(robot, config, seed=3, encoders="absolute")
    meas = log_measurements(log, truth.segment_lengths[0], truth.swivel_0, None)
    guesses = segment_guesses(robot, log, meas["lengths"], None)
    zeta = convert_pose(truth.zeta, truth.orientation, "rpy")
    kw = {"t": log.t, "segment": log.segment, "weights": DEFAULT_STD}  # the simulated noise
    auto = direct_kinematics_smooth(robot, guesses, **meas, **kw)
    plain = direct_kinematics_smooth(robot, guesses, **meas, **kw, tilt_bias="off",
                                     uncertainty="white")  # fmt: skip
    assert auto.converged.all() and "no drift" in auto.choices["tilt_bias"]
    e, e0 = errors(auto.zeta_rpy, zeta), errors(plain.zeta_rpy, zeta)
    pos, pos0 = (np.median(np.linalg.norm(x[:, :3], axis=1)) for x in (e, e0))
    assert pos <= 1.05 * pos0
    cover = np.mean(np.abs(e) <= 2.0 * auto.std, axis=0)
    assert np.all(cover[:3] > 0.85) and np.mean(cover[:3]) > 0.9, cover


def swing4_defaults():
    """The smoother with its defaults on tests/data/freemotion02_swing4.csv: (result, errors
    (N, 6) against Vicon)."""
    from cdpr_pin.experiments.logs import read_log

    log = read_log(DATA / "freemotion02_swing4.csv")
    truth = np.loadtxt(DATA / "freemotion02_swing4_vicon.csv", delimiter=",", comments="#")
    np.testing.assert_allclose(truth[:, 0], log.t)
    l0 = [1.898500, 1.885422, 1.735147, 1.749783]  # the sidecar's reference l0
    robot = cdpr_pin.load_grab_json(DATA / "irma4u_robot.json", far_side_wrap=True)
    res = direct_kinematics_smooth(robot, truth[0, 1:7], np.tile(l0, (log.n_samples, 1)),
                                   log.swivel, log.roll_pitch, t=log.t, tensions=log.tensions,
                                   heading=truth[:, 7])  # fmt: skip
    return res, errors(res.zeta_rpy, truth[:, 1:7])


@pytest.mark.filterwarnings("ignore::cdpr_pin.warnings.PulleyFrameWarning")  # far-side wrap
def test_defaults_meet_the_target_on_real_data():
    """Issue 16 on the real excerpt tests/data/freemotion02_swing4.csv (FreeMotion02, every 4th
    row, 25 Hz; lengths held by the winches; load cells; the inclinometer's yaw as heading)
    against Vicon, with defaults only: the tilt bias and the compliance are estimated, every
    sample converges, median <= 1.5 mm / 0.6 deg (1.08 mm / 0.41 deg), the 2-sd intervals
    cover 0.92-0.98 per coordinate."""
    res, e = swing4_defaults()
    assert res.converged.all() and res.ok.mean() > 0.97
    assert res.tilt_bias is not None and res.compliance is not None, res.choices
    assert np.median(np.linalg.norm(e[:, :3], axis=1)) <= 1.5e-3
    assert np.median(np.linalg.norm(e[:, 3:], axis=1)) <= np.radians(0.6)
    cover = np.mean(np.abs(e) <= 2.0 * res.std, axis=0)
    assert np.all(cover > 0.9), cover
    assert np.all(np.median(res.std[:, :3], axis=0) < 2e-3)  # not vacuous (1.7, 1.1, 0.7 mm)
    assert np.all(np.median(res.std[:, 3:], axis=0) < np.radians(0.6))
