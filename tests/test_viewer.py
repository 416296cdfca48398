"""Meshcat viewer: headless server on localhost, standalone HTML, screenshot in Chromium."""

from __future__ import annotations

import base64
import re
import shutil
import subprocess
import urllib.request

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin import viewer
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.viewer import scene

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def scene_commands(html):
    """(type, path) of the meshcat commands embedded in a static HTML page."""
    import umsgpack

    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    commands = [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]
    return [(c["type"], c["path"]) for c in commands]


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
    for part in ("platform/body", "cables", "pulleys/axes", "pulleys/wheel_3", "points", "legend"):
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
