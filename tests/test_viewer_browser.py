"""Headless-Chromium screenshots of the Meshcat scene: the thesis robot, Go1 hung from four
cables (urdf/go1) and a 3-cable robot on the thesis platform. Every pulley and the platform
must be inside the frame: drawn pixels (pulley and axis colours, platform) near their
projections through the fitted camera (cdpr_pin.viewer.camera)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin import statics, viewer
from cdpr_pin.model.loader import embedded_paths
from cdpr_pin.resources import robots_dir
from cdpr_pin.viewer import camera, scene
from cdpr_pin.viewer.screenshot import HEIGHT, WIDTH, chromium_path, screenshot

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(chromium_path() is None, reason="chromium not installed"),
]
DATA = Path(__file__).parent / "data"


def robot_named(name):
    if name == "go1":
        return cdpr_pin.load_robot(None, robots_dir() / "go1" / "pulleys.yaml")
    if name == "three_cable":
        return cdpr_pin.load_robot(embedded_paths("thesis")[0], DATA / "three_cable_pulleys.yaml")
    return cdpr_pin.embedded_robot(name)


def read_png(path) -> np.ndarray:
    from matplotlib.image import imread

    return (imread(str(path))[..., :3] * 255).astype(int)


def workspace_scene(robot):
    """(pose, points, values) of a small static workspace coloured by the minimum tension."""
    shape = (7, 5, 5, 1)[: robot.n_cables]
    ws = statics.static_workspace(robot, statics.workspace_grid(robot, shape=shape))
    assert ws.feasible.sum() > 10
    centre = statics.default_box(robot).mean(axis=1)
    zeta = statics.inverse_geometrico_static(robot, centre).zeta
    return zeta, ws.zeta[ws.feasible, :3], ws.tensions[ws.feasible].min(axis=1)


@pytest.fixture(scope="module")
def background(tmp_path_factory):
    """Screenshot of an empty scene (Meshcat's background only): the negative control."""
    tmp = tmp_path_factory.mktemp("empty")
    recorder = viewer.SceneRecorder()
    camera.apply(viewer.session._visualizer(recorder), camera.fit(np.eye(3)))
    (tmp / "empty.html").write_text(recorder.html())
    return read_png(screenshot(tmp / "empty.html", tmp / "empty.png"))


def near(mask, pixel, radius) -> int:
    """Number of True pixels of ``mask`` within ``radius`` px of ``pixel`` (column, row)."""
    rows, cols = np.ogrid[: mask.shape[0], : mask.shape[1]]
    disc = (cols - pixel[0]) ** 2 + (rows - pixel[1]) ** 2 <= radius**2
    return int(np.count_nonzero(mask & disc))


def colour_mask(image, rgb, tol=60) -> np.ndarray:
    target = np.array([(rgb >> 16) & 255, (rgb >> 8) & 255, rgb & 255])
    return np.abs(image - target).max(axis=-1) <= tol


@pytest.mark.parametrize("name", ["thesis", "go1", "three_cable"])
def test_pulleys_and_platform_are_drawn_inside_the_frame(name, tmp_path, background):
    robot = robot_named(name)
    zeta, pts, values = workspace_scene(robot)
    html = viewer.export_html(robot, zeta, tmp_path / "scene.html", pts, values, r"$\tau$ [N]")
    image = read_png(screenshot(html, tmp_path / "scene.png"))
    assert image.shape == (HEIGHT, WIDTH, 3)
    drawn = np.abs(image - background).max(axis=-1) > 40
    assert drawn.mean() > 0.02  # platform, cables, points, legend
    view = camera.fit(scene.key_points(robot, zeta, pts), legend=True)
    pulleys = camera.project(view, robot.pulleys.p_WD, WIDTH, HEIGHT)
    assert np.all((pulleys > 20) & (pulleys < [WIDTH - 20, HEIGHT - 20])), pulleys
    marks = colour_mask(image, scene.PULLEY_RGB, 40)
    for k in scene.AXIS_RGB:
        marks |= colour_mask(image, k)
    for i, pixel in enumerate(pulleys):
        assert near(drawn, pixel, 12) >= 8, (name, i, pixel)
        assert near(marks, pixel, 12) >= 4, (name, i, pixel)  # pulley or its frame axes
    platform = camera.project(view, zeta[None, :3], WIDTH, HEIGHT)[0]
    assert near(drawn, platform, 10) >= 150, platform  # solid platform, not a few points
    legend = drawn[40:400, WIDTH - 200 : WIDTH - 20]  # the HTML colour bar, top right
    assert legend.mean() > 0.3
    blank = np.abs(background - np.median(background, axis=1, keepdims=True)).max(axis=-1) > 30
    assert blank[40:].mean() < 0.001  # the control is empty (below the controls bar)
