"""The embedded robots of issue 13 (grab3: n = 3, robocrane6: n = 6, ipanema8: n = 8):
provenance, fidelity to their sources, a usable home pose, and IK + Jacobians against finite
differences and against the Pinocchio path."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from any_robots import NEW_ROBOTS, load, yaml_path
from fd import jacobian

from cdpr_pin import statics
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.model.loader import load_robot
from cdpr_pin.resources import robots_dir

H = 1e-6  # central-difference step [m, rad]


def random_poses(robot, rng, count, spread=(0.2, 0.2, 0.15, 0.15, 0.15, 0.2)):
    return robot.home_pose + rng.uniform(-1.0, 1.0, (count, 6)) * np.asarray(spread)


@pytest.mark.parametrize("name", NEW_ROBOTS)
def test_files_state_their_source(name):
    for f in ("platform.urdf", "pulleys.yaml"):
        text = (robots_dir() / name / f).read_text()
        assert "Source:" in text and ("cdpr_matlab" in text or "CASPR" in text)
        assert "commit" in text or "commits" in text
    if name != "grab3":  # BSD-3-Clause: the notice travels with the derived files
        assert "Darwin Lau" in (robots_dir() / name / "LICENSE.CASPR").read_text()


@pytest.mark.parametrize("name", ["ipanema8", "robocrane6"])
def test_caspr_robots_are_what_the_importer_writes(tmp_path, name):
    """urdf/<name> == cdpr_pin.importers.caspr.convert of tests/data/caspr (byte for byte)."""
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "analysis" / "build_embedded_robots.py"
    spec = importlib.util.spec_from_file_location("build_embedded_robots", path)
    builder = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(builder)
    builder.build_caspr(name, tmp_path)
    for f in ("platform.urdf", "pulleys.yaml", "LICENSE.CASPR"):
        assert (tmp_path / name / f).read_text() == (robots_dir() / name / f).read_text(), f


def test_grab_numbers():
    robot = load("grab3")
    assert robot.n_cables == 3 and robot.orientation.name == "tait_bryan"
    assert robot.controlled == (0, 1, 2)
    np.testing.assert_allclose(robot.pulleys.radius, [0.017042763, 0.023407121, 0.015270180])
    R = robot.pulleys.R_WD
    np.testing.assert_allclose(np.swapaxes(R, 1, 2) @ R, np.tile(np.eye(3), (3, 1, 1)), atol=1e-9)
    g = robot.platform.gravity
    assert np.linalg.norm(g) == pytest.approx(9.80665, rel=1e-12)
    assert np.degrees(np.arccos(-g[2] / np.linalg.norm(g))) == pytest.approx(0.98, abs=0.005)
    assert robot.platform.mass == pytest.approx(8.0064)


def test_grab_home_pose_is_a_feasible_stable_equilibrium():
    robot = load("grab3")
    home = robot.home_pose
    eq = statics.inverse_geometrico_static(robot, home[list(robot.controlled)], guess=home)
    assert eq.converged and eq.stable and eq.feasible
    np.testing.assert_allclose(eq.zeta, home, atol=1e-9)
    np.testing.assert_allclose(eq.tensions, [37.86, 39.62, 39.51], atol=0.005)  # YAML header
    lengths = robot.inverse_kinematics(home).lengths
    direct = statics.direct_geometrico_static(robot, lengths, guess=home + 0.01)
    assert direct.feasible and direct.length_residual < 1e-10
    np.testing.assert_allclose(direct.zeta, home, atol=1e-7)


def test_grab_home_is_inside_its_static_workspace():
    robot = load("grab3")
    c = robot.home_pose[list(robot.controlled)]
    grid = statics.workspace_grid(robot, np.column_stack([c - 0.2, c + 0.2]), (3, 3, 3))
    assert statics.static_workspace(robot, grid).feasible.all()


@pytest.mark.parametrize("name", ["robocrane6", "ipanema8"])
def test_fully_constrained_robots(name):
    robot = load(name)
    assert robot.n_cables == {"robocrane6": 6, "ipanema8": 8}[name]
    assert robot.controlled == (0, 1, 2, 3, 4, 5) and robot.free == () and robot.n_free == 0
    height = {"robocrane6": 1.5, "ipanema8": 1.0}[name]  # CASPR q_initial
    np.testing.assert_allclose(robot.home_pose, [0, 0, height, 0, 0, 0])
    _, jac = robot.kinematics(robot.home_pose)
    assert np.linalg.matrix_rank(jac.lengths) == 6


@pytest.mark.parametrize("name", ["robocrane6", "ipanema8"])
def test_the_package_loader_builds_them(name):
    robot = load_robot(None, yaml_path(name))
    assert robot.n_cables >= 6 and robot.free == ()


def _fd_jacobian(robot, zeta, variable):
    return jacobian(lambda z: getattr(robot.inverse_kinematics(z), variable), zeta, h=H)


@pytest.mark.parametrize("name", NEW_ROBOTS)
def test_ik_and_jacobians_against_finite_differences(name, rng):
    robot = load(name)
    zetas = random_poses(robot, rng, 4)
    ik_b, jac_b = robot.kinematics_batch(zetas)
    for k, zeta in enumerate(zetas):
        ik, jac = robot.kinematics(zeta)  # Pinocchio anchors and anchor Jacobians
        for variable in ("lengths", "swivel", "tangency"):
            fd = _fd_jacobian(robot, zeta, variable)
            np.testing.assert_allclose(getattr(jac, variable), fd, atol=2e-7)
            np.testing.assert_allclose(getattr(jac_b, variable)[k], fd, atol=2e-7)  # closed forms
            value = getattr(ik, variable)
            np.testing.assert_allclose(getattr(ik_b, variable)[k], value, atol=1e-12)
        # lengths against the points: straight part + wrapped arc r (pi - psi), Eq. 2.23
        g = ik.geometry
        r = robot.pulleys.radius
        B = g.exit_points(robot.pulleys.p_WD, r)
        straight = np.linalg.norm(ik.p_WA - B, axis=1)
        np.testing.assert_allclose(ik.lengths, straight + r * (np.pi - ik.tangency), atol=1e-12)


def test_inverse_problem_of_a_fully_constrained_robot():
    """With n >= 6 the whole pose is given: the inverse problem is a tension distribution."""
    from cdpr_pin.statics.tensions import pose_equilibrium

    robot = load_robot(None, yaml_path("ipanema8"))
    eq = statics.inverse_geometrico_static(robot, robot.home_pose, tension_limits=(10.0, 720.0))
    ref = pose_equilibrium(robot, robot.home_pose, tension_limits=(10.0, 720.0))
    assert eq.converged and eq.stable and eq.feasible
    np.testing.assert_allclose(eq.tensions, ref.tensions, rtol=1e-12)
    with pytest.raises(ConfigurationError, match="whole pose"):
        statics.inverse_geometrico_static(robot, robot.home_pose[:3])
    with pytest.raises(ConfigurationError, match="whole pose"):
        statics.inverse_geometrico_static(robot, ["a"] * 6)
