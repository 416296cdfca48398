"""The pulley-frame convention (docs/any_robot.md) and its load-time check."""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from any_robots import ALL_ROBOTS, load, yaml_path

from cdpr_pin.exceptions import CdprError, ConfigurationError
from cdpr_pin.kinematics import cables
from cdpr_pin.model.loader import embedded_names, embedded_robot
from cdpr_pin.model.pulley_check import check_pulleys, default_axes, flipped_axis
from cdpr_pin.warnings import CdprWarning, PulleyFrameWarning

ACKNOWLEDGED = {"grab3": ("cable_1", "cable_3")}  # far-side wraps of the source (urdf/grab3)


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_no_warning_on_the_embedded_robots(name):
    robot = load(name)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        report = check_pulleys(robot, far_side_wrap=ACKNOWLEDGED.get(name, ()))
    assert report.ok and report.warnings == ()
    assert report.swivel_deg.shape == (robot.n_cables,)
    assert np.all(report.swivel_deg > -180.0) and np.all(report.swivel_deg <= 180.0)


def test_grab_far_side_cables_are_found_and_can_be_acknowledged():
    robot = load("grab3")
    with pytest.warns(PulleyFrameWarning, match="cable_1.*cable_3"):
        report = check_pulleys(robot)
    assert {f.cable for f in report.warnings} == {"cable_1", "cable_3"}
    assert {f.code for f in report.warnings} == {"large_wrap", "axis_away"}
    np.testing.assert_allclose(report.wrap_deg, [112.8, 90.4, 113.3], atol=0.05)
    assert list(report.side) == [-1, 1, -1]
    quiet = check_pulleys(robot, far_side_wrap=("cable_1", "cable_3"), warn=False)
    assert quiet.ok and {f.code for f in quiet.findings} >= {"large_wrap", "axis_away"}


def test_thesis_axes_pointing_away_are_notes():
    """Table 3.2 as printed has z_2, z_4 pointing away from the workspace; r = 0: harmless."""
    report = check_pulleys(load("thesis"))
    away = {f.cable for f in report.findings if f.code == "axis_away"}
    assert away == {"cable_2", "cable_4"}
    assert all(f.severity == "note" for f in report.findings)


@pytest.mark.parametrize("name", ["offset", "solo12"])
def test_a_flipped_axis_is_warned(name):
    robot = load(name)
    for k in range(robot.n_cables):
        with pytest.warns(PulleyFrameWarning, match="wraps"):
            report = check_pulleys(flipped_axis(robot, k))
        assert {f.code for f in report.warnings} == {"large_wrap", "axis_away"}
        assert {f.cable for f in report.warnings} == {robot.pulleys.names[k]}


def test_flipping_grab_cable_1_removes_its_far_side_wrap():
    report = check_pulleys(flipped_axis(load("grab3"), 0), far_side_wrap=("cable_3",))
    assert report.ok
    assert report.wrap_deg[0] == pytest.approx(180.0 - 112.8, abs=2.0)  # a flip mirrors w


def test_warning_category_is_a_cdpr_warning():
    assert issubclass(PulleyFrameWarning, CdprWarning) and issubclass(CdprWarning, UserWarning)


def test_anchor_near_the_swivel_axis_is_warned():
    robot = load("offset")
    _, p_WA = robot.anchors_batch(robot.home_pose[None])
    z = p_WA[0, 0] - robot.pulleys.p_WD[0]
    z /= np.linalg.norm(z)
    z = z + 0.02 * np.cross(z, [0.0, 0.0, 1.0])  # about 1 deg off the anchor direction
    z /= np.linalg.norm(z)
    x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    R = np.array(robot.pulleys.R_WD)
    R[0] = np.column_stack([x, np.cross(z, x), z])
    other = type(robot)(robot.platform, dataclasses.replace(robot.pulleys, R_WD=R), "rpy")
    with pytest.warns(PulleyFrameWarning, match="swivel axis line"):
        report = check_pulleys(other, robot.home_pose)
    assert report.axis_angle_deg[0] < 5.0


def test_flip_mirrors_the_tangency_angle():
    """psi + psi' = 2 acos(r / |CA|), l' - l = r (psi - psi'), sigma' = -sigma (docstring)."""
    robot = load("offset")
    other = flipped_axis(robot, 0)
    r = robot.pulleys.radius[0]
    for zeta in (robot.home_pose, robot.home_pose + np.array([0.2, -0.1, -0.1, 0.05, 0.02, 0.1])):
        g1 = robot.inverse_kinematics(zeta).geometry
        g2 = other.inverse_kinematics(zeta).geometry
        CA = math.hypot(g1.varrho_u[0] - r, float(g1.varrho[0] @ robot.pulleys.R_WD[0][:, 2]))
        assert g1.tangency[0] + g2.tangency[0] == pytest.approx(2 * math.acos(r / CA), abs=1e-12)
        dl = g2.lengths[0] - g1.lengths[0]
        assert dl == pytest.approx(r * (g1.tangency[0] - g2.tangency[0]), abs=1e-12)
        assert g2.swivel[0] == pytest.approx(-g1.swivel[0], abs=1e-12)
        np.testing.assert_allclose(g1.lengths[1:], g2.lengths[1:], rtol=0, atol=0)


def test_issue_observation_is_offset_cable_1_flipped():
    """Issue 13: cable 1 1708.3 vs 1746.6 mm, tangency 125.5 vs 52.4 deg."""
    robot = load("offset")
    zeta = np.array([-0.16657, 0.230659, -1.100636, 0.0, 0.0, 0.03])
    g1 = robot.inverse_kinematics(zeta)
    g2 = flipped_axis(robot, 0).inverse_kinematics(zeta)
    assert 1e3 * g1.lengths[0] == pytest.approx(1708.3, abs=0.05)
    assert 1e3 * g2.lengths[0] == pytest.approx(1746.6, abs=0.05)
    assert math.degrees(g1.tangency[0]) == pytest.approx(125.5, abs=0.05)
    assert math.degrees(g2.tangency[0]) == pytest.approx(52.4, abs=0.05)


@pytest.mark.parametrize("sigma_true", [0.3, 1.2, -2.0, math.pi])
def test_documented_convention(sigma_true):
    """sigma zero on +x_i, positive towards +y_i, in (-pi, pi]; the cable wraps over the
    +z_i half of the groove (B - C along +z_i by r sin(psi)); t . z_i = -cos(psi)."""
    R, d, r = np.eye(3)[None], np.zeros((1, 3)), np.array([0.05])
    a = np.array([[np.cos(sigma_true), np.sin(sigma_true), 0.4]])
    g = cables.geometry(a, d, R, r)
    assert g.swivel[0] == pytest.approx(math.remainder(sigma_true, 2 * math.pi), abs=1e-12)
    B = g.exit_points(d, r)[0]
    C = d[0] + r[0] * g.u[0]
    assert (B - C)[2] == pytest.approx(r[0] * np.sin(g.tangency[0]), abs=1e-15)
    assert g.t[0, 2] == pytest.approx(-np.cos(g.tangency[0]), abs=1e-15)
    assert np.pi / 2 < g.tangency[0] < np.pi  # A ahead on +z_i: less than a quarter turn


def test_default_axes_follow_the_convention():
    """Frames for point-only sources: right-handed, and no finding but notes at home."""
    for robot_name in ("ipanema8", "robocrane6", "thesis"):
        robot = load(robot_name)
        _, p_WA = robot.anchors_batch(robot.home_pose[None])
        axes = default_axes(robot.pulleys.p_WD, p_WA[0], robot.home_pose[:3])
        eye = np.tile(np.eye(3), (len(axes), 1, 1))
        np.testing.assert_allclose(np.swapaxes(axes, 1, 2) @ axes, eye, atol=1e-12)
        np.testing.assert_allclose(np.linalg.det(axes), 1.0)
        pulleys = dataclasses.replace(robot.pulleys, R_WD=axes, radius=np.full(len(axes), 0.03))
        other = type(robot)(robot.platform, pulleys, robot.orientation.name, name="r>0")
        report = check_pulleys(other, robot.home_pose)
        assert report.ok and np.all(report.side == 1) and np.all(report.wrap_deg < 90.0)


def test_bad_input():
    robot = load("offset")
    with pytest.raises(ConfigurationError, match="unknown cables"):
        check_pulleys(robot, far_side_wrap=("cable_9",))
    with pytest.raises(ConfigurationError):
        check_pulleys(robot, np.zeros(5))
    with pytest.raises(CdprError):
        flipped_axis(robot, 4)


def _figure_script():
    path = Path(__file__).resolve().parents[1] / "analysis" / "pulley_frame_figure.py"
    spec = importlib.util.spec_from_file_location("pulley_frame_figure", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_convention_figure_and_the_check_agree():
    """docs/figures/pulley_frame.png, panels (b) and (c): the documented frame passes the
    check and the flipped one is warned about, with the wraps the figure shows."""
    figure = _figure_script()
    robot = load("offset")
    _, p_WA = robot.anchors_batch(robot.home_pose[None])
    for case, axes in figure.CASES.items():
        shown = figure.cable(axes)
        p_WD, R_WD = np.array(robot.pulleys.p_WD), np.array(robot.pulleys.R_WD)
        radius = np.array(robot.pulleys.radius)
        p_WD[0], R_WD[0], radius[0] = p_WA[0, 0] - figure.VARRHO, axes, figure.R_DRAW
        pulleys = dataclasses.replace(robot.pulleys, p_WD=p_WD, R_WD=R_WD, radius=radius)
        other = type(robot)(robot.platform, pulleys, "rpy", home_pose=robot.home_pose)
        report = check_pulleys(other, warn=False)
        assert report.wrap_deg[0] == pytest.approx(shown["wrap_deg"], abs=1e-9)
        warned = {f.cable for f in report.warnings}
        assert warned == ({"cable_1"} if case == "flipped" else set()), case


def test_load_robot_warns_on_a_flipped_axis(tmp_path):
    """The loader runs the check: the offset robot with z_1 and y_1 flipped in its YAML;
    ``far_side_wrap: true`` acknowledges it."""
    import yaml

    from cdpr_pin.model.loader import load_robot

    data = yaml.safe_load(yaml_path("offset").read_text())
    axes = data["cables"][0]["axes"]
    axes["y"], axes["z"] = [-v for v in axes["y"]], [-v for v in axes["z"]]
    data["urdf"] = str(yaml_path("offset").parent / "platform.urdf")
    path = tmp_path / "flipped.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.warns(PulleyFrameWarning, match="cable_1: wraps"):
        load_robot(None, path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_robot(None, path, check_frames=False)
    data["cables"][0]["far_side_wrap"] = True
    path.write_text(yaml.safe_dump(data))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robot = load_robot(None, path)
    assert robot.pulleys.far_side_wrap == ("cable_1",)
    data["cables"][0]["far_side_wrap"] = "yes"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(CdprError, match=r"cables\[0\]\.far_side_wrap: expected true or false"):
        load_robot(None, path)


@pytest.mark.parametrize("name", embedded_names())
def test_embedded_robots_load_without_warnings(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robot = embedded_robot(name)
    assert robot.name == name
    assert robot.pulleys.far_side_wrap == ACKNOWLEDGED.get(name, ())
