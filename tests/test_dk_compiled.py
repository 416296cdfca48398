"""The optional compiled (numba) DK solve against the pure-Python reference path: the fixed-tilt
rows, the eigen-decomposition and whole solves (same flags, status, iterations, pose, std,
checks) on fuzzed noise-free and noisy samples; no ok-and-wrong result."""

import numpy as np
import pytest
from test_dk_checks import ball
from test_dk_poses import equilibrium_poses

import cdpr_pin
from cdpr_pin.dk import solver
from cdpr_pin.exceptions import SingularPoseError
from cdpr_pin.kinematics.spatial import rotation_angle, rpy_matrix

pytest.importorskip("numba")
from cdpr_pin.dk import compiled
from cdpr_pin.kinematics.compiled import tilt_rows, yaw_rows_into

SENSORS = [("lengths",), ("swivel",), ("lengths", "swivel")]


@pytest.mark.parametrize("name", ["thesis", "offset"])
@pytest.mark.parametrize("sensors", SENSORS)
def test_rows_match_the_fast_kernel(name, sensors):
    robot = cdpr_pin.embedded_robot(name)
    solver_ = solver.DKSolver(robot, sensors=(*sensors, "roll_pitch"))
    rng = np.random.default_rng(3)
    poses = equilibrium_poses(robot, 10)
    poses[:, 3:5] += rng.uniform(-0.1, 0.1, (10, 2))
    ik = robot.inverse_kinematics_batch(poses, check=False)
    for k in range(10):
        meas = {s: getattr(ik, s)[k] + rng.normal(0, 1e-3, robot.n_cables) for s in sensors}
        problem = solver_.problem(**meas, roll_pitch=poses[k, 3:5])
        x = problem.unknowns_of(poses[k]) + rng.normal(0, 0.01, 4)
        T = tilt_rows(problem.tilt_array, *poses[k, 3:5])
        M = np.empty((problem.n_measurements, 5))
        empty = np.zeros(0)
        ok = yaw_rows_into(x, T, meas.get("lengths", empty), meas.get("swivel", empty),
                           "lengths" in sensors, "swivel" in sensors, M)  # fmt: skip
        assert ok
        np.testing.assert_allclose(M, problem.weighted_stacked(x.tolist()), rtol=1e-12,
                                   atol=1e-9)  # fmt: skip


def test_eigh_matches_lapack():
    rng = np.random.default_rng(0)
    for cond in (1.0, 1e3, 1e7):
        J = rng.normal(size=(8, 4)) @ np.diag([1.0, 2.0, 5.0, cond])
        A = J.T @ J
        lam, V = compiled._eigh(A)
        ref = np.linalg.eigvalsh(A)
        np.testing.assert_allclose(lam, ref, rtol=1e-9 * cond)
        np.testing.assert_allclose(V @ np.diag(lam) @ V.T, A, rtol=1e-12, atol=1e-12 * ref[-1])
        np.testing.assert_allclose(V.T @ V, np.eye(4), atol=1e-12)


def _solve_both(robot, guess, meas, monkeypatch, **options):
    out = []
    for use in (True, False):
        monkeypatch.setattr(solver, "COMPILED", use)
        try:
            out.append(solver.direct_kinematics(robot, guess, **meas, **options))
        except SingularPoseError as exc:
            out.append(exc)
    return out


@pytest.mark.parametrize("name", ["thesis", "offset"])
@pytest.mark.parametrize("sensors", SENSORS)
@pytest.mark.parametrize("noise", [0.0, 1.0])
def test_compiled_solve_matches_python(name, sensors, noise, monkeypatch):
    """Guesses up to 0.3 m / 30 deg away (the fuzz of test_dk_checks), noise-free and with the
    default sensor noise: the compiled and the Python solves agree on every field; no compiled
    result is ok and wrong (noise-free)."""
    robot = cdpr_pin.embedded_robot(name)
    rng = np.random.default_rng(len(sensors) + int(noise))
    count = 60
    poses = equilibrium_poses(robot, 40)[rng.integers(0, 40, count)]
    poses[:, 3:5] += rng.uniform(-0.1, 0.1, (count, 2))
    guesses = poses.copy()
    guesses[:, :3] += ball(rng, count, 0.3)
    guesses[:, 3:] += ball(rng, count, np.radians(30))
    ik = robot.inverse_kinematics_batch(poses, check=False)
    sd = {"lengths": 4e-3 / np.sqrt(3.0), "swivel": np.radians(0.5) / np.sqrt(3.0)}
    n_ok = 0
    for k in range(count):
        meas = {"roll_pitch": poses[k, 3:5]}
        for s in sensors:
            meas[s] = getattr(ik, s)[k] + noise * rng.normal(0, sd[s], robot.n_cables)
        fast, ref = _solve_both(robot, guesses[k], meas, monkeypatch)
        if isinstance(ref, Exception):
            assert type(fast) is type(ref)
            continue
        flags = ("ok", "converged", "singular", "ambiguous", "consistent")
        assert [getattr(fast, f) for f in flags] == [getattr(ref, f) for f in flags], (
            fast.status,
            ref.status,
        )
        assert fast.iterations == ref.iterations
        assert fast.status.split("(")[0] == ref.status.split("(")[0]
        np.testing.assert_allclose(fast.zeta, ref.zeta, atol=1e-9)
        np.testing.assert_allclose(fast.std, ref.std, rtol=1e-6)
        np.testing.assert_allclose(fast.weighted_residual, ref.weighted_residual, atol=1e-7)
        sv = ref.singular_values  # the smallest at the rounding floor sqrt(eps) s_max
        np.testing.assert_allclose(fast.singular_values, sv, rtol=1e-7, atol=1e-7 * sv[0])
        assert fast.root_distance == pytest.approx(ref.root_distance, rel=1e-6)
        if fast.ok:
            n_ok += 1
            if noise == 0.0:
                dp = np.linalg.norm(fast.zeta[:3] - poses[k, :3])
                da = rotation_angle(rpy_matrix(fast.zeta[3:]), rpy_matrix(poses[k, 3:]))
                assert dp <= 1e-6 and da <= 1e-6
    if not (name == "offset" and "swivel" not in sensors) and sensors != ("swivel",):
        assert n_ok > 0.2 * count


def test_warm_started_trajectory_and_options(monkeypatch):
    """A warm-started trajectory with a prepared solver, and non-default options (trust
    region, iteration limit, no probe): same results on both paths."""
    robot = cdpr_pin.embedded_robot("thesis")
    poses = equilibrium_poses(robot, 30)
    ik = robot.inverse_kinematics_batch(poses, check=False)
    yaw = float(np.median(poses[:, 5]))
    for options in ({}, {"max_step": (0.02, 0.05), "max_iterations": 3}, {"probe": False},
                    {"bounds": {"yaw": (yaw - 0.02, yaw + 0.02), "x": (-0.05, 0.05)}}):  # fmt: skip
        results = []
        for use in (True, False):
            monkeypatch.setattr(solver, "COMPILED", use)
            dk = solver.DKSolver(robot, **options)
            results.append([dk.solve(poses[k - 1], lengths=ik.lengths[k],
                                     roll_pitch=poses[k, 3:5]) for k in range(1, 30)])  # fmt: skip
        for fast, ref in zip(*results):
            assert (fast.ok, fast.status, fast.iterations) == (ref.ok, ref.status, ref.iterations)
            np.testing.assert_allclose(fast.zeta, ref.zeta, atol=1e-10)


def test_singular_guess_raises(monkeypatch):
    robot = cdpr_pin.embedded_robot("thesis")
    pose = robot.home_pose.copy()
    ik = robot.inverse_kinematics_batch(pose[None], check=False)
    guess = pose.copy()
    guess[:3] = robot.pulleys.p_WD[0] - robot.p_PA[0]  # anchor 1 on its swivel axis
    monkeypatch.setattr(solver, "COMPILED", True)
    with pytest.raises(SingularPoseError):
        solver.direct_kinematics(robot, guess, lengths=ik.lengths[0], roll_pitch=[0.0, 0.0])


def test_series_matches_python(monkeypatch):
    """The series (warm start, yaw branch bounds) gives the same results on both paths."""
    from cdpr_pin.dk.series import direct_kinematics_series

    robot = cdpr_pin.embedded_robot("offset")
    poses = equilibrium_poses(robot, 40)
    ik = robot.inverse_kinematics_batch(poses, check=False)
    rng = np.random.default_rng(5)
    lengths = ik.lengths + rng.normal(0, 1e-3, ik.lengths.shape)
    out = []
    for use in (True, False):
        monkeypatch.setattr(solver, "COMPILED", use)
        out.append(direct_kinematics_series(robot, poses[0], lengths=lengths,
                                            roll_pitch=poses[:, 3:5]))  # fmt: skip
    fast, ref = out
    np.testing.assert_array_equal(fast.ok, ref.ok)
    np.testing.assert_array_equal(fast.iterations, ref.iterations)
    assert fast.status == ref.status
    np.testing.assert_allclose(fast.zeta, ref.zeta, atol=1e-9)
