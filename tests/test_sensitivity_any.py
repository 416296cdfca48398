"""Generalized sensitivity indices (any split of unknown and measured coordinates, any n)
against brute force: finite differences of the exact direct kinematics (cdpr_pin's DK, or an
independent Newton where the DK has no such sensor), on 3-, 4-, 5-, 6- and 8-cable robots;
and the thesis's 4-cable indices unchanged."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import yaml
from any_robots import load, load_yaml_robot, yaml_path
from fd import directional

import cdpr_pin
from cdpr_pin import sensitivity
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.kinematics.orientation import get as get_parametrization
from cdpr_pin.sensitivity.linearization import measurement_jacobian
from cdpr_pin.sensitivity.norms import norm_inf_2
from cdpr_pin.statics import wrench_workspace

RPY = get_parametrization("rpy")
H = 1e-6  # finite-difference step [m or rad]


def to_robot(robot, zeta_rpy):
    """An RPY pose in the robot's parametrization."""
    out = np.array(zeta_rpy, dtype=float)
    out[3:] = robot.orientation.from_matrix(RPY.matrix(zeta_rpy[3:]))
    return out


def measure(robot, zeta_rpy, measured):
    return getattr(robot.inverse_kinematics(to_robot(robot, zeta_rpy)), measured)


def package_dk(robot, measured, angles):
    """Exact DK with cdpr_pin.direct_kinematics: cable variables + roll/pitch (fixed) or the
    cable variables alone (all six unknown); returns RPY poses."""

    def solve(values, angle_values, guess_rpy):
        kwargs = {measured: values}
        if angles == (3, 4):
            kwargs["roll_pitch"] = angle_values
        # step_tol 1e-9: on main, least-squares problems (n > unknowns, residual ~1e-6 m)
        # can stall just above the default 1e-12 at rounding level
        res = cdpr_pin.direct_kinematics(robot, to_robot(robot, guess_rpy), step_tol=1e-9, **kwargs)
        assert res.converged, res.status
        return sensitivity.rpy_poses(robot, res.zeta)

    return solve


def newton_dk(robot, measured, angles):
    """Exact DK by Newton on the unknowns with the measured angles fixed and finite-difference
    Jacobians of robot.inverse_kinematics (independent of the closed forms); least squares
    (Gauss-Newton) when there are more measurements than unknowns."""
    unknown = [i for i in range(6) if i not in angles]

    def solve(values, angle_values, guess_rpy):
        zeta = np.array(guess_rpy, dtype=float)
        zeta[list(angles)] = angle_values
        for _ in range(40):
            r = measure(robot, zeta, measured) - values
            J = np.empty((len(r), len(unknown)))
            for k, c in enumerate(unknown):
                dz = np.zeros(6)
                dz[c] = 1e-7
                plus = measure(robot, zeta + dz, measured)
                J[:, k] = (plus - measure(robot, zeta - dz, measured)) / 2e-7
            step = np.linalg.lstsq(J, -r, rcond=None)[0]
            zeta[unknown] += step
            if np.abs(step).max() < 1e-14:
                return zeta
        raise AssertionError("test Newton did not converge")

    return solve


def brute_force(robot, zeta_rpy, measured, angles, dk):
    """(M, N) columns by central differences of the DK, and the four indices as the maxima
    over the error-cube vertices of displacement / error (position 2-norm, angle 2-norm)."""
    unknown = [i for i in range(6) if i not in angles]
    values = measure(robot, zeta_rpy, measured)
    angle_values = zeta_rpy[list(angles)]
    n, k = len(values), len(angles)
    h_cable = 1e-8 if measured == "swivel" else H  # yaw moves ~1e3 x the swivel error

    def cable(e):  # d zeta_c / d theta along e
        return directional(lambda v: dk(v, angle_values, zeta_rpy), values, e, h_cable)[unknown]

    def angle(e):  # d zeta_c / d zeta_f along e
        return directional(lambda a: dk(values, a, zeta_rpy), angle_values, e, H)[unknown]

    def maxima(derivative, m):  # s and -s give the same value: first sign +1
        if m == 0:
            return 0.0, 0.0
        signs = itertools.product((-1.0, 1.0), repeat=m - 1)
        d = np.array([derivative(np.array((1.0, *c))) for c in signs])
        return np.linalg.norm(d[:, :3], axis=1).max(), np.linalg.norm(d[:, 3:], axis=1).max()

    M = np.column_stack([cable(np.eye(n)[j]) for j in range(n)])
    N = np.column_stack([angle(np.eye(k)[j]) for j in range(k)]) if k else None
    return M, N, (*maxima(cable, n), *maxima(angle, k))


def five_cable_robot(tmp_path):
    """ipanema8 with its cables 6-8 removed: 5 cables, over-determined with roll and pitch."""
    data = yaml.safe_load(yaml_path("ipanema8").read_text())
    data["cables"] = data["cables"][:5]
    data["urdf"] = str(yaml_path("ipanema8").parent / "platform.urdf")
    path = tmp_path / "five.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_yaml_robot(path)


def _random_rpy(robot, rng, spread=(0.15, 0.15, 0.1, 0.1, 0.1, 0.15)):
    return sensitivity.rpy_poses(robot, robot.home_pose) + rng.uniform(-1, 1, 6) * spread


CASES = [  # robot, measured cable variable, measured RPY angles, exact DK
    ("grab3", "lengths", (3, 4, 5), newton_dk),  # 3 cables + IMU (no DK yaw sensor yet)
    ("thesis", "lengths", (3, 4), package_dk),  # the thesis's split
    ("offset", "lengths", (3, 4), package_dk),
    ("thesis", "swivel", (3, 4), package_dk),
    ("five", "lengths", (3, 4), package_dk),  # least squares: 5 lengths, 4 unknowns
    ("robocrane6", "lengths", (), package_dk),  # lengths alone, square
    ("ipanema8", "lengths", (), package_dk),  # lengths alone, least squares
    ("ipanema8", "swivel", (), package_dk),
    ("ipanema8", "lengths", (3, 4, 5), newton_dk),  # an IMU on a redundant robot
]


@pytest.mark.parametrize(("name", "measured", "angles", "dk"), CASES)
def test_indices_equal_finite_differences_of_the_exact_dk(
    name, measured, angles, dk, rng, tmp_path
):
    robot = five_cable_robot(tmp_path) if name == "five" else load(name)
    for _ in range(2):
        zeta_rpy = _random_rpy(robot, rng)
        idx = sensitivity.indices(robot, to_robot(robot, zeta_rpy), measured, angles)
        M, N, brute = brute_force(robot, zeta_rpy, measured, angles, dk(robot, measured, angles))
        np.testing.assert_allclose(idx.M, M, rtol=1e-5, atol=1e-6 * np.abs(M).max())
        if angles:
            np.testing.assert_allclose(idx.N, N, rtol=1e-5, atol=1e-6 * max(np.abs(N).max(), 1e-3))
        got = (idx.position, idx.yaw, idx.position_tilt, idx.yaw_tilt)
        np.testing.assert_allclose(got, brute, rtol=1e-5, atol=1e-9)
        names = ("x", "y", "z", "roll", "pitch", "yaw")
        assert idx.unknown == tuple(names[i] for i in range(6) if i not in angles)


def test_thesis_split_is_the_default_and_unchanged(rng):
    """Default on 4 cables: roll and pitch measured, M = J_c^-1 with J_c = J[:, (x, y, z, yaw)]
    (Eq. 4.8), exactly as before the generalization."""
    robot = cdpr_pin.thesis_robot()
    for _ in range(3):
        zeta = robot.home_pose + rng.uniform(-0.2, 0.2, 6)
        idx = sensitivity.indices(robot, zeta)
        J = measurement_jacobian(robot, zeta)
        M = np.linalg.inv(J[:, [0, 1, 2, 5]])
        N = -M @ J[:, [3, 4]]
        assert idx.measured_angles == ("roll", "pitch") and idx.M.shape == (4, 4)
        np.testing.assert_array_equal(idx.M, M)
        expected = (norm_inf_2(M[:3]), norm_inf_2(M[3:]), norm_inf_2(N[:3]), norm_inf_2(N[3:]))
        assert (idx.position, idx.yaw, idx.position_tilt, idx.yaw_tilt) == expected
        same = sensitivity.indices(robot, zeta, measured_angles=("pitch", 3))
        assert same.as_dict() == idx.as_dict()


def test_default_splits_and_refusals():
    grab = load("grab3")
    with pytest.raises(ConfigurationError, match=r"at least 4 cables.*IMU"):
        sensitivity.indices(grab, grab.home_pose)  # roll/pitch alone leave 4 unknowns
    idx = sensitivity.indices(grab, grab.home_pose, measured_angles=("roll", "pitch", "yaw"))
    assert idx.unknown == ("x", "y", "z") and idx.yaw == 0.0 and idx.yaw_tilt == 0.0
    assert idx.M.shape == (3, 3) and idx.N.shape == (3, 3) and idx.position_tilt > 0
    robot = load("ipanema8")
    idx = sensitivity.indices(robot, robot.home_pose)  # n >= 6: lengths alone
    assert idx.measured_angles == () and idx.M.shape == (6, 8) and idx.N.shape == (6, 0)
    assert idx.position_tilt == 0.0 and idx.yaw_tilt == 0.0
    assert idx.orientation == idx.yaw and idx.position_free == idx.position_tilt
    for bad in (("roll", "roll"), ("x",), (2,), (True,)):
        with pytest.raises(ConfigurationError, match="measured_angles"):
            sensitivity.indices(robot, robot.home_pose, measured_angles=bad)


def test_batch_and_map_equal_the_single_pose_values(rng):
    """Lengths alone over wrench-feasible poses of the 8-cable robot, and an IMU on 3 cables."""
    robot = load("ipanema8")
    box = wrench_workspace.default_pose_box(robot)
    grid = wrench_workspace.pose_grid(box, (3, 3, 3, 1, 1, 1))
    ws = wrench_workspace.wrench_feasible(robot, grid, None, (1.0, 720.0))
    smap = sensitivity.sensitivity_map(robot, ws.feasible_points(), measurement_bound=0.01)
    assert len(smap) == ws.feasible.sum() > 10 and smap.measured_angles == ()
    for k, zeta in enumerate(smap.zeta):
        idx = sensitivity.indices(robot, zeta)
        assert smap.position[k] == pytest.approx(idx.position, rel=1e-9)
        assert smap.yaw[k] == pytest.approx(idx.yaw, rel=1e-9)
        pos, yaw = sensitivity.max_errors(robot, zeta, measurement_bound=0.01)
        assert smap.position_error[k] == pytest.approx(pos, rel=1e-9)
        assert smap.yaw_error[k] == pytest.approx(yaw, rel=1e-9)
    grab = load("grab3")
    zetas = grab.home_pose + rng.uniform(-0.1, 0.1, (5, 6))
    imu = ("roll", "pitch", "yaw")
    batch = sensitivity.indices_batch(grab, zetas, measured_angles=imu)
    for k, zeta in enumerate(zetas):
        single = sensitivity.indices(grab, zeta, measured_angles=imu)
        assert batch.position[k] == pytest.approx(single.position, rel=1e-9)


def test_exact_accuracy_any_split(rng):
    """Exact worst case over the joint error box = vertex enumeration, for n = 8 (no angle) and
    n = 3 with an IMU."""
    for name, angles in (("ipanema8", None), ("grab3", ("roll", "pitch", "yaw"))):
        robot = load(name)
        zeta = robot.home_pose + rng.uniform(-0.05, 0.05, 6)
        dl, da = 0.004, np.radians(0.2)
        idx = sensitivity.indices(robot, zeta, measured_angles=angles)
        pos, yaw = sensitivity.exact_accuracy(idx, dl, da)
        m, k = idx.M.shape[1], idx.N.shape[1]
        verts = np.array(list(itertools.product((-1.0, 1.0), repeat=m + k)))
        errs = verts[:, :m] * dl @ idx.M.T + verts[:, m:] * da @ idx.N.T
        assert pos == pytest.approx(np.linalg.norm(errs[:, :3], axis=1).max(), rel=1e-12)
        assert yaw == pytest.approx(np.linalg.norm(errs[:, 3:], axis=1).max(), rel=1e-12, abs=0)
        summed, _ = sensitivity.max_errors(
            robot, zeta, measurement_bound=dl, tilt_bound=da, measured_angles=angles
        )
        assert pos <= summed * (1 + 1e-12)
