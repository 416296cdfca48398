"""Meshcat scene of a cable robot: platform, cables B_i -> A_i, pulleys, coloured points.

Every function takes a ``meshcat.Visualizer`` (or a sub-path of one) and draws one part of the
scene under a fixed path (``/cdpr/platform``, ``/cdpr/cables``, ...), so a part can be redrawn
without touching the others. Positions are in metres (world frame, z up).
"""

from __future__ import annotations

import logging

import numpy as np

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.model.robot import as_pose
from cdpr_pin.viewer.colors import ColorScale

log = logging.getLogger(__name__)

ROOT = "cdpr"
PLATFORM_RGB = 0x8FA3B8
CABLE_RGB = 0xE8701A
PULLEY_RGB = 0x303030
#: Drawn radius of pulleys with r_i = 0 (a marker; the model has no wheel) [m].
MIN_PULLEY_RADIUS = 0.04
#: Orientation of the legend panel so that its image reads upright from the -y side.
LEGEND_ROTATION = np.eye(3)


def _g():
    import meshcat.geometry as g

    return g


def homogeneous(R=None, p=None) -> np.ndarray:
    """4x4 transform of rotation R (default identity) and translation p [m] (default 0)."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = p
    return T


def platform_box(robot) -> tuple[np.ndarray, np.ndarray]:
    """(centre in P, size) [m] of a box through the anchors and their mirror about the COG."""
    pts = np.vstack([robot.p_PA, 2.0 * robot.platform.p_PG - robot.p_PA])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    size = np.maximum(hi - lo, 0.02)
    return 0.5 * (lo + hi), size


def _hex(rgba) -> int:
    r, g, b = (round(255 * min(max(float(c), 0.0), 1.0)) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


def _draw_visuals(body, robot) -> bool:
    """The URDF visuals under ``body`` (platform frame); False (logged) when unavailable."""
    from cdpr_pin.viewer.visuals import VisualsUnavailable, platform_visuals

    g = _g()
    try:
        visuals = platform_visuals(robot)
    except VisualsUnavailable as exc:
        log.warning("platform drawn as a box: %s", exc)
        return False
    for k, (visual, T) in enumerate(visuals):
        rgba = visual.rgba or (1.0, 1.0, 1.0, 1.0)
        color = _hex(visual.rgba) if visual.rgba else PLATFORM_RGB
        material = g.MeshLambertMaterial(
            color=color, opacity=rgba[3], transparent=bool(rgba[3] < 1.0)
        )
        node = body[f"visual_{k}"]
        node.set_object(g.TriangularMeshGeometry(visual.vertices, visual.faces), material)
        node.set_transform(T)
    return True


def draw_platform(vis, robot, zeta) -> None:
    """The platform's URDF visuals (else a box through the anchors) at pose zeta, and anchors."""
    g = _g()
    zeta = as_pose(zeta)
    R = robot.orientation.matrix(zeta[3:])
    node = vis[f"{ROOT}/platform"]
    node["body"].delete()
    if not _draw_visuals(node["body"], robot):
        centre, size = platform_box(robot)
        box = node["body/box"]
        box.set_object(g.Box(size.tolist()), g.MeshLambertMaterial(color=PLATFORM_RGB))
        box.set_transform(homogeneous(p=centre))
    node.set_transform(homogeneous(R, zeta[:3]))
    for i, a in enumerate(robot.p_PA):
        node[f"anchor_{i}"].set_object(g.Sphere(0.012), g.MeshLambertMaterial(color=CABLE_RGB))
        node[f"anchor_{i}"].set_transform(homogeneous(p=a))


def _segments(starts, ends) -> np.ndarray:
    """(3, 2n) float32 vertex array of n segments for LineSegments."""
    return np.stack([starts, ends], axis=1).reshape(-1, 3).T.astype(np.float32)


def draw_cables(vis, robot, zeta) -> None:
    """Straight cable parts from the exit points B_i to the anchors A_i (Eq. 2.12)."""
    g = _g()
    ik = robot.inverse_kinematics(as_pose(zeta))
    exits = ik.geometry.exit_points(robot.pulleys.p_WD, robot.pulleys.radius)
    vis[f"{ROOT}/cables"].set_object(
        g.LineSegments(
            g.PointsGeometry(_segments(exits, ik.p_WA)),
            g.LineBasicMaterial(color=CABLE_RGB, linewidth=3),
        )
    )


def _circle(centre, e1, e2, radius, count=48) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False)
    pts = centre + radius * (np.cos(a)[:, None] * e1 + np.sin(a)[:, None] * e2)
    return pts.T.astype(np.float32)


def draw_pulleys(vis, robot, zeta) -> None:
    """Each pulley as a circle in its plane (normal w_i) and its swivel axis z_i through D_i."""
    g = _g()
    pul = robot.pulleys
    geom = robot.inverse_kinematics(as_pose(zeta)).geometry
    axis_half = 0.12
    axes = _segments(
        pul.p_WD - axis_half * pul.R_WD[:, :, 2], pul.p_WD + axis_half * pul.R_WD[:, :, 2]
    )
    vis[f"{ROOT}/pulleys/axes"].set_object(
        g.LineSegments(g.PointsGeometry(axes), g.LineBasicMaterial(color=PULLEY_RGB, linewidth=2))
    )
    for i in range(pul.n_cables):
        r = float(pul.radius[i])
        shown = max(r, MIN_PULLEY_RADIUS)
        u, z = geom.u[i], pul.R_WD[i, :, 2]
        centre = pul.p_WD[i] + (r if r > 0 else 0.0) * u
        loop = _circle(centre, u, z, shown)
        vis[f"{ROOT}/pulleys/wheel_{i}"].set_object(
            g.LineLoop(g.PointsGeometry(loop), g.LineBasicMaterial(color=PULLEY_RGB, linewidth=2))
        )
        vis[f"{ROOT}/pulleys/D_{i}"].set_object(
            g.Sphere(0.015), g.MeshLambertMaterial(color=PULLEY_RGB)
        )
        vis[f"{ROOT}/pulleys/D_{i}"].set_transform(homogeneous(p=pul.p_WD[i]))


def draw_points(vis, points, values, scale: ColorScale, size: float = 0.035) -> None:
    """Workspace points (N, 3) [m] coloured by ``values`` (N,) on ``scale``."""
    g = _g()
    points = np.asarray(points, dtype=float)
    values = np.asarray(values, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ConfigurationError(f"points must have shape (N, 3), got {points.shape}")
    if values.shape != (len(points),):
        raise ConfigurationError(f"values must have shape ({len(points)},), got {values.shape}")
    vis[f"{ROOT}/points"].set_object(
        g.PointCloud(points.T.astype(np.float32), scale.rgb(values).T.astype(np.float32), size=size)
    )


def draw_legend(vis, scale: ColorScale, centre, height: float = 1.2) -> None:
    """The colour bar as a textured upright panel at ``centre`` [m], facing -y."""
    g = _g()
    png = scale.legend_png()
    width = height * 300 / 640
    texture = g.ImageTexture(image=g.PngImage(png))
    vis[f"{ROOT}/legend"].set_object(
        g.Box([width, 0.002, height]), g.MeshBasicMaterial(map=texture, color=0xFFFFFF)
    )
    vis[f"{ROOT}/legend"].set_transform(homogeneous(LEGEND_ROTATION, np.asarray(centre, float)))


def scene_bounds(robot, zeta, points=None) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned bounds (lo, hi) [m] of the pulleys, the platform and the points."""
    pts = [robot.pulleys.p_WD, np.asarray(zeta, dtype=float)[None, :3]]
    if points is not None and len(points):
        pts.append(np.asarray(points, dtype=float))
    allp = np.vstack(pts)
    return allp.min(axis=0), allp.max(axis=0)


def set_camera(vis, lo, hi) -> None:
    """Centre the scene on the orbit target and put the camera in front (-y), above.

    Meshcat's orbit controls look at the origin, so the ``/cdpr`` root is shifted by minus
    the centre of the bounds (display only; the drawn geometry is in world coordinates).
    """
    centre = 0.5 * (lo + hi)
    extent = float(np.max(hi - lo))
    vis[ROOT].set_transform(homogeneous(p=-centre))
    # the camera's parent frame is y-up (three.js): [x, y_up, z_towards_viewer]
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [0.2 * extent, 0.25 * extent, 0.8 * extent]
    )
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
