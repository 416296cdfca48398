"""Meshcat viewer: in-memory scenes, standalone HTML, URDF visuals, camera fit."""

from __future__ import annotations

import base64
import copy
import logging
import re

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin import viewer
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.model.description import load_yaml
from cdpr_pin.model.loader import embedded_paths
from cdpr_pin.viewer import camera, scene, visuals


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


def platform_meshes(robot, zeta):
    """{path: (vertices, world transform, colour)} of the platform's mesh objects."""
    objects, transforms = scene_objects(viewer.draw(robot, zeta).html())
    root = "/meshcat/cdpr/platform"
    out = {}
    for path, obj in objects.items():
        if path.startswith(f"{root}/body/") and obj["geometries"][0]["type"] == "BufferGeometry":
            T = transforms[root] @ transforms.get(path, np.eye(4))  # world (before the view)
            out[path] = (mesh_vertices(obj), T, obj["materials"][0]["color"])
    return out


def grid_points():
    x, y, z = np.meshgrid(
        np.linspace(-1.2, 1.2, 7), np.linspace(-0.8, 0.8, 5), np.linspace(-1.8, -0.4, 6)
    )
    return np.column_stack([x.ravel(), y.ravel(), z.ravel()])


def test_export_draws_every_part_as_standalone_html_without_a_server(
    robot_rpy, tmp_path, monkeypatch
):
    def no_server(*args, **kwargs):
        raise AssertionError("export_html must not start a Meshcat server")

    monkeypatch.setattr("cdpr_pin.viewer.session.start_server", no_server)
    pts = grid_points()
    values = np.linspace(1.0, 6.0, len(pts))
    values[3] = np.nan
    path = viewer.export_html(
        robot_rpy, robot_rpy.home_pose, tmp_path / "scene.html", pts, values, r"$S$ [mm/mm]"
    )
    html = path.read_text()
    objects = {path for kind, path in scene_commands(html) if kind == "set_object"}
    parts = ["platform/body/visual_0", "cables", "points"]
    parts += [f"pulleys/{what}_{i}" for what in ("wheel", "D") for i in range(4)]
    parts += [f"pulleys/frame_{i}/{axis}" for i in range(4) for axis in "xyz"]
    for part in parts:
        assert f"/meshcat/cdpr/{part}" in objects, (part, objects)
    assert "legend" not in " ".join(objects)  # the colour bar is 2-D HTML, not a 3-D panel
    assert 'id="cdpr-overlay"' in html and 'alt="colour bar" src="data:image/png;base64,' in html
    assert 'src="http' not in html  # three.js and the scene are inlined: works offline
    assert len(html) > 100_000


def test_points_are_semi_transparent_and_do_not_hide_the_platform():
    robot = cdpr_pin.thesis_robot()
    objects, _ = scene_objects(viewer.draw(robot, robot.home_pose, grid_points(),
                                           grid_points()[:, 0]).html())  # fmt: skip
    material = objects["/meshcat/cdpr/points"]["materials"][0]
    assert material["transparent"] and material["opacity"] < 0.5
    assert material["depthWrite"] is False


def test_pulley_frames_are_the_columns_of_R_WD(robot_rpy):
    objects, transforms = scene_objects(viewer.draw(robot_rpy, robot_rpy.home_pose).html())
    length = scene.frame_axis_length(robot_rpy)
    for i in range(robot_rpy.n_cables):
        for k, axis in enumerate("xyz"):
            path = f"/meshcat/cdpr/pulleys/frame_{i}/{axis}"
            assert objects[path]["geometries"][0]["height"] == pytest.approx(length)
            T = transforms[path]  # cylinder axis = its local y, centred half-way
            np.testing.assert_allclose(T[:3, 1], robot_rpy.pulleys.R_WD[i, :, k], atol=1e-12)
            np.testing.assert_allclose(
                T[:3, 3], robot_rpy.pulleys.p_WD[i] + 0.5 * length * T[:3, 1], atol=1e-12
            )
            assert objects[path]["materials"][0]["color"] == scene.AXIS_RGB[k]


def test_bad_input(robot_rpy):
    with pytest.raises(ConfigurationError):
        viewer.draw(robot_rpy, robot_rpy.home_pose, points=grid_points())
    with pytest.raises(ConfigurationError):
        viewer.draw(robot_rpy, robot_rpy.home_pose, grid_points(), np.ones(3))
    with pytest.raises(ConfigurationError):
        viewer.ColorScale.of([np.nan, np.nan])


@pytest.mark.parametrize("legend", [False, True])
def test_camera_fit_holds_every_key_point(robot_rpy, legend):
    pts = grid_points()
    key = scene.key_points(robot_rpy, robot_rpy.home_pose, pts)
    view = camera.fit(key, legend=legend)
    box = camera.NDC_BOX_LEGEND if legend else camera.NDC_BOX
    ndc = view.ndc(key)
    assert np.all(ndc[:, 0] >= box["x"][0] - 1e-6) and np.all(ndc[:, 0] <= box["x"][1] + 1e-6)
    assert np.all(ndc[:, 1] >= box["y"][0] - 1e-6) and np.all(ndc[:, 1] <= box["y"][1] + 1e-6)
    # the closest such view: one axis is filled, or the camera is at its smallest distance
    filled = max(np.ptp(ndc[:, 0]) / np.diff(box["x"])[0], np.ptp(ndc[:, 1]) / np.diff(box["y"])[0])
    distance = np.linalg.norm(view.position - view.target)
    closest = camera.MIN_DISTANCE * camera.bounding_radius(key)
    assert filled > 0.99 or distance == pytest.approx(closest, rel=1e-6)
    assert filled > 0.7
    assert np.all((key - view.position) @ view.basis()[2] > 0)  # all in front of the camera
    pixels = camera.project(view, key, 1024, 768)
    assert np.all((pixels >= 0) & (pixels <= [1024, 768]))


def test_camera_is_applied_around_the_target():
    robot = cdpr_pin.thesis_robot()
    recorder = viewer.draw(robot, robot.home_pose)
    html = recorder.html()
    _, transforms = scene_objects(html)
    view = camera.fit(scene.key_points(robot, robot.home_pose))
    np.testing.assert_allclose(transforms["/meshcat/cdpr"][:3, 3], -view.target, atol=1e-9)
    import umsgpack

    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    props = [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]
    position = next(p["value"] for p in props if p.get("property") == "position")
    offset = view.position - view.target  # rotated camera frame = [x, z, -y] of the world
    np.testing.assert_allclose(position, [offset[0], offset[2], -offset[1]], atol=1e-9)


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


def test_thesis_platform_is_its_urdf_box_at_the_pose():
    robot = cdpr_pin.thesis_robot()
    zeta = np.array([0.1, -0.2, -1.1, 0.1, -0.2, 0.3])
    meshes = platform_meshes(robot, zeta)
    assert list(meshes) == ["/meshcat/cdpr/platform/body/visual_0"]
    vertices, T, colour = meshes["/meshcat/cdpr/platform/body/visual_0"]
    np.testing.assert_allclose(np.ptp(vertices, axis=0), [0.2, 0.3, 0.3], atol=1e-6)
    np.testing.assert_allclose(vertices.mean(axis=0), 0.0, atol=1e-6)  # centred on P = COG
    np.testing.assert_allclose(T[:3, :3], robot.orientation.matrix(zeta[3:]), atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], zeta[:3], atol=1e-12)
    assert colour == scene._hex((0.6, 0.65, 0.7))  # URDF material "steel"


def test_solo12_visuals_with_the_legs_folded():
    robot = cdpr_pin.embedded_robot("solo12")
    meshes = platform_meshes(robot, robot.home_pose)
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
def test_platform_falls_back_to_the_box(tmp_path, caplog, case):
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
        meshes = platform_meshes(robot, robot.home_pose)
    assert meshes == {}
    objects, _ = scene_objects(viewer.draw(robot, robot.home_pose).html())
    assert objects["/meshcat/cdpr/platform/body/box"]["geometries"][0]["type"] == "BoxGeometry"
    assert not any("visual_" in p for p in objects)
    assert "platform drawn as a box" in caplog.text
