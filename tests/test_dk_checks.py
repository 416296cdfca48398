"""Never silently wrong: consistency (chi-square) and ambiguity checks, fuzzed solves, fast
failure (issue 10)."""

import time

import numpy as np
import pytest
from test_dk_poses import equilibrium_poses

import cdpr_pin
from cdpr_pin.dk import DKError, checks, direct_kinematics
from cdpr_pin.dk.problem import DKProblem
from cdpr_pin.kinematics.spatial import rotation_angle, rpy_matrix


def ball(rng, count, radius):
    """Points uniformly inside a 3-ball of ``radius``."""
    d = rng.normal(size=(count, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d * radius * rng.uniform(0, 1, (count, 1)) ** (1 / 3)


def fuzz(robot, sensors, count, seed=0, position=0.3, angle=0.5235987755982988, weights=None):
    """Noise-free solves from guesses up to ``position`` / ``angle`` away; returns the counts
    (solves, ok, ok and wrong) and the largest time of one solve."""
    rng = np.random.default_rng(seed)
    poses = equilibrium_poses(robot, 40)[rng.integers(0, 40, count)]
    poses[:, 3:5] += rng.uniform(-0.1, 0.1, (count, 2))  # off-equilibrium roll/pitch
    guesses = poses.copy()
    guesses[:, :3] += ball(rng, count, position)
    guesses[:, 3:] += ball(rng, count, angle)
    ik = robot.inverse_kinematics_batch(poses, check=False)
    n_ok = n_wrong = 0
    worst = 0.0
    for k in range(count):
        meas = {"roll_pitch": poses[k, 3:5]}
        if "lengths" in sensors:
            meas["lengths"] = ik.lengths[k]
        if "swivel" in sensors:
            meas["swivel"] = ik.swivel[k]
        t0 = time.perf_counter()
        try:
            res = direct_kinematics(robot, guesses[k], **meas, weights=weights, time_budget=0.05)
        except cdpr_pin.exceptions.SingularPoseError:  # a guess on a singular pose
            continue
        worst = max(worst, time.perf_counter() - t0)
        if res.ok:
            n_ok += 1
            dp = np.linalg.norm(res.zeta[:3] - poses[k, :3])
            da = rotation_angle(rpy_matrix(res.zeta[3:]), rpy_matrix(poses[k, 3:]))
            n_wrong += bool(dp > 1e-6 or da > 1e-6)
    return count, n_ok, n_wrong, worst


@pytest.mark.parametrize("name", ["thesis", "offset"])
@pytest.mark.parametrize("sensors", [("lengths",), ("lengths", "swivel")])
def test_fuzz_no_ok_and_wrong(name, sensors):
    """1,000 solves in all (250 per case; benchmarks/bench_dk_fuzz.py runs 10,000): guesses up
    to 0.3 m / 30 deg away, noise-free data, default sensor sd's: no result is ok and wrong;
    the time budget is honoured (a solve never takes much more than its 50 ms). (With 100x
    more precise lengths the offset robot's yaw is determined, and a guess 20 deg off can sit
    nearer another exact root 22 deg from the truth: no check can tell them apart.)"""
    robot = cdpr_pin.embedded_robot(name)
    count, n_ok, n_wrong, worst = fuzz(robot, sensors, 250, len(sensors))
    assert n_wrong == 0
    if name == "offset" and sensors == ("lengths",):  # yaw sd 16-49 deg: all flagged
        assert n_ok == 0
    else:
        assert n_ok > 0.3 * count  # the checks do not reject everything
    assert worst < 0.5


def test_one_faulty_cable_is_rejected_with_its_channel():
    """Issue 10: lengths + swivel + roll/pitch with one cable 0.2 m off used to be ok=True,
    124 mm / 37 deg wrong. Now the chi-square test rejects it and names the cable."""
    robot = cdpr_pin.embedded_robot("thesis")
    zeta = equilibrium_poses(robot, 1)[0]
    ik = robot.inverse_kinematics(zeta)
    lengths = ik.lengths + np.r_[0, 0, 0.2, 0]
    res = direct_kinematics(robot, zeta, lengths, ik.swivel, zeta[3:5])
    assert res.converged and not res.ok and not res.consistent
    assert "without l_3 the data are consistent" in res.status and "faulty sensor" in res.status
    assert res.chi2 > checks.chi2_threshold(res.dof, 1e-6)
    clean = direct_kinematics(robot, zeta, ik.lengths, ik.swivel, zeta[3:5])
    assert clean.ok and clean.consistent
    J = res.jacobian  # std scaled by the misfit: never overconfident
    first_order = np.sqrt(np.diag(np.linalg.inv(J.T @ J)))
    np.testing.assert_allclose(res.std, first_order * np.sqrt(res.chi2 / res.dof), rtol=1e-9)
    with pytest.raises(DKError, match="inconsistent") as info:
        direct_kinematics(robot, zeta, lengths, ik.swivel, zeta[3:5], raise_on_failure=True)
    assert info.value.diagnostics is not None and not info.value.diagnostics.consistent
    assert isinstance(info.value, cdpr_pin.exceptions.ConvergenceError)


def test_consistent_noise_passes_the_chi_square_test():
    """Data within the assumed noise: chi2 / dof near 1, no rejection in 200 noisy solves."""
    robot = cdpr_pin.embedded_robot("thesis")
    rng = np.random.default_rng(2)
    poses = equilibrium_poses(robot, 40)
    rejected, chi2 = 0, []
    for zeta in poses[rng.integers(0, 40, 200)]:
        ik = robot.inverse_kinematics(zeta)
        std = cdpr_pin.dk.problem.DEFAULT_STD
        res = direct_kinematics(
            robot,
            zeta,
            ik.lengths + rng.normal(0, std["lengths"], 4),
            ik.swivel + rng.normal(0, std["swivel"], 4),
            zeta[3:5],
        )
        assert res.converged
        rejected += not res.consistent
        chi2.append(res.chi2 / res.dof)
    assert rejected == 0
    assert 0.7 < np.mean(chi2) < 1.3


def test_standardized_residuals_have_unit_variance():
    """``r_w,i / sqrt(1 - h_ii)``: the sd of every channel over noisy solves is 1."""
    robot = cdpr_pin.embedded_robot("thesis")
    zeta = equilibrium_poses(robot, 1)[0]
    ik = robot.inverse_kinematics(zeta)
    rng = np.random.default_rng(4)
    std = cdpr_pin.dk.problem.DEFAULT_STD
    z = []
    for _ in range(400):
        res = direct_kinematics(
            robot,
            zeta,
            ik.lengths + rng.normal(0, std["lengths"], 4),
            ik.swivel + rng.normal(0, std["swivel"], 4),
            zeta[3:5],
        )
        z.append(res.standardized_residuals)
    np.testing.assert_allclose(np.std(z, axis=0), 1.0, atol=0.12)


def test_nearby_second_root_is_flagged():
    """Thesis robot, swivel + roll/pitch: poses with another exact solution a few degrees of
    yaw away (docs/direct_kinematics.md) are flagged as not locally unique."""
    robot = cdpr_pin.embedded_robot("thesis")
    flagged = 0
    for zeta in equilibrium_poses(robot, 40):
        ik = robot.inverse_kinematics(zeta)
        res = direct_kinematics(robot, zeta, swivel=ik.swivel, roll_pitch=zeta[3:5])
        assert res.converged
        if res.ambiguous:
            flagged += 1
            assert "not locally unique" in res.status or "ill-determined" in res.status
        else:
            assert np.isinf(res.root_distance) or res.root_distance > 3
    assert flagged > 0


def test_diverging_solve_stops_fast_with_a_reason():
    """Lengths in millimetres (wrong units): the solve stops within a few iterations."""
    robot = cdpr_pin.embedded_robot("thesis")
    zeta = robot.home_pose
    ik = robot.inverse_kinematics(zeta)
    t0 = time.perf_counter()
    res = direct_kinematics(robot, zeta, ik.lengths * 1000.0, roll_pitch=zeta[3:5])
    assert time.perf_counter() - t0 < 0.5
    assert not res.ok and not res.converged
    assert "diverging" in res.status or "far from the guess" in res.status
    assert res.iterations <= 20


@pytest.mark.parametrize("name", ["thesis", "offset"])
def test_curvature_bound_bounds_the_probe_secant(name):
    """The bound that lets the probe skip its extra evaluation holds: ``||J_w(x + w) v -
    J_w(x) v|| <= curvature_bound(x, v, w)`` for random poses, unit directions ``v`` and
    segments ``w`` up to the probe's size; it is finite (the segment stays off the swivel axes
    and pulley circles) at most poses, and within a small factor of the secant."""
    robot = cdpr_pin.embedded_robot(name)
    rng = np.random.default_rng(7)
    poses = equilibrium_poses(robot, 40)
    ik = robot.inverse_kinematics_batch(poses, check=False)
    worst, tight = 0.0, 0
    for k, zeta in enumerate(poses):
        problem = DKProblem(robot, ik.lengths[k], ik.swivel[k], zeta[3:5])  # x, y, z, yaw
        x = problem.unknowns_of(zeta).tolist()
        for _ in range(5):
            v = rng.normal(size=4)
            v /= np.linalg.norm(v)
            w = rng.normal(size=4) * rng.uniform(0.001, 0.03)
            bound = problem.curvature_bound(
                x, (np.linalg.norm(v[:3]), abs(v[3])), (np.linalg.norm(w[:3]), abs(w[3]))
            )
            J0 = problem.weighted_stacked(x)[:, :-1]
            J1 = problem.weighted_stacked((np.array(x) + w).tolist())[:, :-1]
            secant = np.linalg.norm((J1 - J0) @ v)
            assert secant <= bound, (k, secant, bound)
            worst = max(worst, secant / bound)
            tight += bound < 1e6
    assert worst > 0.3  # a tight bound (0.65-0.7 here), not a vacuous one
    assert tight > 0.9 * len(poses) * 5


def test_shortcuts_do_not_change_results(monkeypatch):
    """The probe's skipped evaluation (curvature bound) and the chi-square shortcut of the
    consistency check give the same results as the full checks, on fuzzed noisy and
    noise-free solves (thesis and offset robots, lengths, swivel, both)."""
    rng = np.random.default_rng(3)
    cases = 0
    for name in ("thesis", "offset"):
        robot = cdpr_pin.embedded_robot(name)
        poses = equilibrium_poses(robot, 40)
        for sensors in (("lengths",), ("swivel",), ("lengths", "swivel")):
            for k in range(25):
                zeta = poses[k].copy()
                zeta[3:5] += rng.uniform(-0.1, 0.1, 2)
                ik = robot.inverse_kinematics(zeta)
                noise = rng.uniform(0, 3) * 1e-3 * rng.normal(size=robot.n_cables)
                meas = {s: getattr(ik, s) + noise for s in sensors}
                guess = zeta + np.r_[rng.normal(0, 0.05, 3), rng.normal(0, 0.1, 3)]
                out = []
                for shortcut in (True, False):
                    with monkeypatch.context() as m:
                        if not shortcut:  # no bound proves anything: the full checks run
                            m.setattr(DKProblem, "curvature_bound", lambda *a: np.inf)
                            m.setattr(checks, "consistent_by_norm", lambda *a: False)
                        res = direct_kinematics(robot, guess, roll_pitch=zeta[3:5], **meas)
                    out.append((res.ok, res.status, res.root_distance, res.zeta.tolist()))
                assert out[0] == out[1], (name, sensors, k, out)
                cases += not out[0][0] or np.isfinite(out[0][2])
    assert cases > 10  # some solves are flagged: the shortcuts are exercised both ways
