"""Meshcat viewer: headless server on localhost, standalone HTML, screenshot in Chromium."""

from __future__ import annotations

import base64
import copy
import logging
import re
import shutil
import subprocess
import urllib.request

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin import viewer
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.model.description import load_yaml
from cdpr_pin.model.loader import embedded_paths
from cdpr_pin.viewer import scene, visuals

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def scene_commands(html):
    """(type, path) of the meshcat commands embedded in a static HTML page."""
    import umsgpack

    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    commands = [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]
    return [(c["type"], c["path"]) for c in commands]


def scene_objects(html):
    """{path: set_object command} and {path: 4x4 transform} of a static HTML page."""
    import umsgpack

    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    objects, transforms = {}, {}
    for command in (umsgpack.unpackb(base64.b64decode(b)) for b in blobs):
        if command["type"] == "set_object":
            objects[command["path"]] = command["object"]
        elif command["type"] == "set_transform":
            transforms[command["path"]] = np.reshape(command["matrix"], (4, 4)).T
    return objects, transforms


def mesh_vertices(obj):
    """(N, 3) vertices of a TriangularMeshGeometry set_object payload."""
    position = obj["geometries"][0]["data"]["attributes"]["position"]
    return np.frombuffer(position["array"].data, dtype=np.float32).reshape(-1, 3)


def platform_meshes(robot, zeta, session):
    """{path: (vertices, world transform, colour)} of the platform's mesh objects."""
    viewer.show(robot, zeta, viewer=session)
    objects, transforms = scene_objects(session.static_html())
    root = "/meshcat/cdpr/platform"
    out = {}
    for path, obj in objects.items():
        if path.startswith(f"{root}/body/") and obj["geometries"][0]["type"] == "BufferGeometry":
            T = transforms[root] @ transforms.get(path, np.eye(4))
            out[path] = (mesh_vertices(obj), T, obj["materials"][0]["color"])
    return out


def grid_points():
    x, y, z = np.meshgrid(
        np.linspace(-1.2, 1.2, 7), np.linspace(-0.8, 0.8, 5), np.linspace(-1.8, -0.4, 6)
    )
    return np.column_stack([x.ravel(), y.ravel(), z.ravel()])


@pytest.fixture(scope="module")
def session():
    v = viewer.Viewer()
    yield v
    v.close()
    assert v.server_process.poll() is not None


def test_server_serves_the_page_on_localhost(session):
    assert session.url.startswith("http://127.0.0.1:")
    with urllib.request.urlopen(session.url, timeout=10) as response:
        assert response.status == 200
        assert b"<html" in response.read().lower()


def test_show_draws_every_part_and_exports_standalone_html(session, robot_rpy, tmp_path):
    pts = grid_points()
    values = np.linspace(1.0, 6.0, len(pts))
    values[3] = np.nan
    viewer.show(robot_rpy, robot_rpy.home_pose, pts, values, label="S [mm/mm]", viewer=session)
    html = session.save_html(tmp_path / "scene.html").read_text()
    objects = {path for kind, path in scene_commands(html) if kind == "set_object"}
    for part in (
        "platform/body/visual_0",
        "cables",
        "pulleys/axes",
        "pulleys/wheel_3",
        "points",
        "legend",
    ):
        assert f"/meshcat/cdpr/{part}" in objects, (part, objects)
    assert 'src="http' not in html  # three.js and the scene are inlined: works offline
    assert len(html) > 100_000


def test_bad_input(session, robot_rpy):
    with pytest.raises(ConfigurationError):
        viewer.show(robot_rpy, robot_rpy.home_pose, points=grid_points(), viewer=session)
    with pytest.raises(ConfigurationError):
        viewer.show(robot_rpy, robot_rpy.home_pose, grid_points(), np.ones(3), viewer=session)
    with pytest.raises(ConfigurationError):
        viewer.ColorScale.of([np.nan, np.nan])


def test_color_scale():
    scale = viewer.ColorScale.of([2.0, 4.0, np.nan], "x")
    rgb = scale.rgb([2.0, 4.0, np.nan, 10.0])
    from matplotlib import colormaps

    np.testing.assert_allclose(rgb[0], colormaps["viridis"](0.0)[:3])
    np.testing.assert_allclose(rgb[1], colormaps["viridis"](1.0)[:3])
    np.testing.assert_allclose(rgb[2], scale.nan_rgb)
    np.testing.assert_allclose(rgb[3], rgb[1])  # clipped
    assert scale.legend_png().startswith(b"\x89PNG")
    flat = viewer.ColorScale.of([3.0, 3.0])
    assert flat.vmin < 3.0 < flat.vmax


def test_platform_box_spans_the_anchors(robot_rpy):
    centre, size = scene.platform_box(robot_rpy)
    rel = np.abs(robot_rpy.p_PA - centre)
    assert np.all(rel <= size / 2 + 1e-12)


def test_thesis_platform_is_its_urdf_box_at_the_pose(session):
    robot = cdpr_pin.thesis_robot()
    zeta = np.array([0.1, -0.2, -1.1, 0.1, -0.2, 0.3])
    meshes = platform_meshes(robot, zeta, session)
    assert list(meshes) == ["/meshcat/cdpr/platform/body/visual_0"]
    vertices, T, colour = meshes["/meshcat/cdpr/platform/body/visual_0"]
    np.testing.assert_allclose(np.ptp(vertices, axis=0), [0.2, 0.3, 0.3], atol=1e-6)
    np.testing.assert_allclose(vertices.mean(axis=0), 0.0, atol=1e-6)  # centred on P = COG
    np.testing.assert_allclose(T[:3, :3], robot.orientation.matrix(zeta[3:]), atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], zeta[:3], atol=1e-12)
    assert colour == scene._hex((0.6, 0.65, 0.7))  # URDF material "steel"


def test_solo12_visuals_with_the_legs_folded(session):
    robot = cdpr_pin.embedded_robot("solo12")
    meshes = platform_meshes(robot, robot.home_pose, session)
    assert len(meshes) >= 9  # base, 4 shoulders, 4 upper legs, 4 lower legs, feet
    # link transforms = yourdfpy forward kinematics at the YAML's locked joint values
    import yourdfpy

    urdf = yourdfpy.URDF.load(str(robot.urdf_path), build_scene_graph=True, load_meshes=False)
    locked = load_yaml(embedded_paths("solo12")[1])["locked_joints"]
    urdf.update_cfg({name: locked.get(name, 0.0) for name in urdf.actuated_joint_names})
    pairs = visuals.platform_visuals(robot)
    for visual, T_P in pairs:
        expected = urdf.get_transform(visual.link, urdf.base_link) @ visual.origin
        np.testing.assert_allclose(T_P, expected, atol=1e-9)
    # folded (HFE +-0.8, KFE -+1.6): knees swing out, feet at z = -0.22 m instead of -0.32 m
    feet = np.array([T[:3, 3] for v, T in pairs if v.link.endswith("_FOOT")])
    knees = np.array([T[:3, 3] for v, T in pairs if v.link.endswith("_LOWER_LEG")])
    assert len(feet) == 4 and np.all(np.abs(feet[:, 2] + 0.223) < 0.005)
    assert np.all(np.abs(knees[:, 0]) < 0.1)
    # placed with the platform pose
    T_root = meshes["/meshcat/cdpr/platform/body/visual_0"][1]
    np.testing.assert_allclose(T_root[:3, 3], robot.home_pose[:3], atol=1e-12)


def _thesis_variant(tmp_path, edit):
    """The thesis robot loaded from an edited copy of its URDF."""
    urdf, yaml_path = embedded_paths("thesis")
    path = tmp_path / "platform.urdf"
    text = urdf.read_text()
    path.write_text(edit(text))
    assert path.read_text() != text
    return cdpr_pin.load_robot(path, yaml_path)


@pytest.mark.parametrize("case", ["no urdf", "no visual", "missing mesh"])
def test_platform_falls_back_to_the_box(session, tmp_path, caplog, case):
    box = '<box size="0.2 0.3 0.3"/>'
    if case == "no urdf":
        robot = copy.copy(cdpr_pin.thesis_robot())
        robot.urdf_path = None
    elif case == "no visual":
        robot = _thesis_variant(
            tmp_path, lambda t: t[: t.index("<visual>")] + t[t.index("</visual>") + 9 :]
        )
    else:
        missing = '<mesh filename="package://nowhere/missing.stl"/>'
        robot = _thesis_variant(tmp_path, lambda t: t.replace(box, missing))
    with caplog.at_level(logging.WARNING, logger="cdpr_pin.viewer.scene"):
        meshes = platform_meshes(robot, robot.home_pose, session)
    assert meshes == {}
    objects, _ = scene_objects(session.static_html())
    assert objects["/meshcat/cdpr/platform/body/box"]["geometries"][0]["type"] == "BoxGeometry"
    assert not any("visual_" in p for p in objects)
    assert "platform drawn as a box" in caplog.text


def screenshot(html_path, png_path, tmp_path):
    cmd = [
        CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
        "--no-first-run", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", f"--user-data-dir={tmp_path / 'chrome-profile'}",
        f"--screenshot={png_path}", "--window-size=1024,768", "--virtual-time-budget=5000",
        f"file://{html_path}",
    ]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, timeout=90)
    from matplotlib.image import imread

    return (imread(str(png_path))[..., :3] * 255).astype(int)


def foreground(image):
    """Pixels that differ from the background gradient (median colour of their row)."""
    body = image[30:]  # skip meshcat's "Open Controls" bar
    background = np.median(body, axis=1, keepdims=True)
    mask = np.abs(body - background).max(axis=-1) > 30
    return body[mask]


@pytest.mark.browser
@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (apt-get install chromium)")
def test_scene_is_drawn_in_headless_chromium(tmp_path):
    robot = cdpr_pin.thesis_robot()
    pts = grid_points()
    viewer.export_html(
        robot, robot.home_pose, tmp_path / "scene.html", pts, pts[:, 2], label="z [m]"
    )
    drawn = foreground(screenshot(tmp_path / "scene.html", tmp_path / "scene.png", tmp_path))
    with viewer.Viewer() as empty:  # negative control: same page, nothing drawn
        scene.set_camera(empty.vis, np.zeros(3), np.ones(3))
        empty.save_html(tmp_path / "empty.html")
    blank = foreground(screenshot(tmp_path / "empty.html", tmp_path / "empty.png", tmp_path))
    n_pixels = 738 * 1024
    assert len(blank) < 0.001 * n_pixels
    assert len(drawn) > 0.01 * n_pixels
    colours = np.unique(drawn // 16, axis=0)
    assert len(colours) > 20  # points of many colours, cables, platform, legend
