"""Meshcat scene of a cable robot: platform, cables B_i -> A_i, pulleys and their frames,
coloured workspace points.

Every function takes a ``meshcat.Visualizer`` (or a sub-path of one) and draws one part of the
scene under a fixed path (``/cdpr/platform``, ``/cdpr/cables``, ...), so a part can be redrawn
without touching the others. Positions are in metres (world frame, z up). The points are
semi-transparent and do not hide what lies behind them (no depth writes), so the platform
inside the cloud stays visible.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.model.robot import as_pose
from cdpr_pin.viewer.colors import ColorScale

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


log = logging.getLogger(__name__)

ROOT = "cdpr"
PLATFORM_RGB = 0x8FA3B8
CABLE_RGB = 0xE8701A
PULLEY_RGB = 0x303030
#: Colours of the pulley frame axes x_i, y_i, z_i (red, green, blue as in Meshcat's triads).
AXIS_RGB = (0xE02020, 0x20A020, 0x2040E0)
#: Drawn radius of pulleys with r_i = 0 (a marker; the model has no wheel) [m].
MIN_PULLEY_RADIUS = 0.04
POINT_OPACITY = 0.35


def _g() -> Any:
    from cdpr_pin.viewer.recorder import import_meshcat

    import_meshcat()
    import meshcat.geometry as g

    return g


def homogeneous(
    R: NDArray[np.float64] | None = None, p: NDArray[np.float64] | None = None
) -> np.ndarray:
    """4x4 transform of rotation R (default identity) and translation p [m] (default 0)."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = p
    return T


def platform_box(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """(centre in P, size) [m] of a box through the anchors and their mirror about the COG."""
    pts = np.vstack([robot.p_PA, 2.0 * robot.platform.p_PG - robot.p_PA])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    size = np.maximum(hi - lo, 0.02)
    return 0.5 * (lo + hi), size


def _hex(rgba: Any) -> int:
    r, g, b = (round(255 * min(max(float(c), 0.0), 1.0)) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


def _draw_visuals(body: Any, robot: Robot) -> bool:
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


def draw_platform(vis: Any, robot: Robot, zeta: ArrayLike) -> None:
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


def _segments(starts: Any, ends: Any) -> np.ndarray:
    """(3, 2n) float32 vertex array of n segments for LineSegments."""
    return np.stack([starts, ends], axis=1).reshape(-1, 3).T.astype(np.float32)


def draw_cables(vis: Any, robot: Robot, zeta: ArrayLike) -> None:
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


def _ring(
    centre: Any, e1: Any, e2: Any, radius: Any, width: Any, count: int = 48
) -> tuple[Any, ...]:
    """Flat annulus (vertices (2 count, 3), faces) in the plane of e1, e2."""
    a = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False)
    rim = np.cos(a)[:, None] * e1 + np.sin(a)[:, None] * e2
    vertices = np.vstack([centre + radius * rim, centre + (radius - width) * rim])
    k = np.arange(count)
    k1 = (k + 1) % count
    faces = np.vstack(
        [np.column_stack([k, k1, k + count]), np.column_stack([k1, k1 + count, k + count])]
    )
    return vertices.astype(np.float32), faces.astype(np.uint32)


def pulley_span(robot: Robot) -> float:
    """Largest extent of the pulley points [m] (sets the size of markers and axes)."""
    return max(float(np.max(np.ptp(robot.pulleys.p_WD, axis=0))), 0.2)


def draw_pulleys(vis: Any, robot: Robot, zeta: ArrayLike) -> None:
    """Each pulley as a ring in its plane (spanned by u_i and z_i) and a sphere at D_i."""
    g = _g()
    pul = robot.pulleys
    geom = robot.inverse_kinematics(as_pose(zeta)).geometry
    marker = 0.006 * pulley_span(robot)
    for i in range(pul.n_cables):
        r = float(pul.radius[i])
        shown = max(r, MIN_PULLEY_RADIUS)
        u, z = geom.u[i], pul.R_WD[i, :, 2]
        centre = pul.p_WD[i] + r * u
        vertices, faces = _ring(centre, u, z, shown, 0.25 * shown)
        vis[f"{ROOT}/pulleys/wheel_{i}"].set_object(
            g.TriangularMeshGeometry(vertices, faces),
            g.MeshBasicMaterial(color=PULLEY_RGB, side=2),
        )
        vis[f"{ROOT}/pulleys/D_{i}"].set_object(
            g.Sphere(max(marker, 0.012)), g.MeshBasicMaterial(color=PULLEY_RGB)
        )
        vis[f"{ROOT}/pulleys/D_{i}"].set_transform(homogeneous(p=pul.p_WD[i]))


def _axis_transform(origin: Any, direction: Any, length: Any) -> np.ndarray:
    """Pose of a meshcat Cylinder (axis y, centred) from ``origin`` along ``direction``."""
    y = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    return homogeneous(np.column_stack([x, y, np.cross(x, y)]), origin + 0.5 * length * y)


def frame_axis_length(robot: Robot) -> float:
    """Drawn length of the pulley frame axes [m]: 8 % of the pulley span."""
    return 0.08 * pulley_span(robot)


def draw_pulley_frames(vis: Any, robot: Robot) -> None:
    """The pulley frames: x_i, y_i, z_i (columns of ``R_WD``) from D_i, red, green, blue."""
    g = _g()
    pul = robot.pulleys
    length = frame_axis_length(robot)
    radius = 0.02 * length
    for i in range(pul.n_cables):
        for k, name in enumerate("xyz"):
            node = vis[f"{ROOT}/pulleys/frame_{i}/{name}"]
            node.set_object(g.Cylinder(length, radius), g.MeshBasicMaterial(color=AXIS_RGB[k]))
            node.set_transform(_axis_transform(pul.p_WD[i], pul.R_WD[i, :, k], length))


class _TransparentPoints:
    """``PointsMaterial`` with per-vertex colours, opacity and no depth writes."""

    def __init__(self, size: float, opacity: float) -> None:
        import uuid

        self.uuid = str(uuid.uuid1())
        self.size, self.opacity = size, opacity

    def lower_in_object(self, object_data: Any) -> Any:
        object_data.setdefault("materials", []).append(self.lower(object_data))
        return self.uuid

    def lower(self, object_data: Any) -> dict[str, Any]:
        return {
            "uuid": self.uuid,
            "type": "PointsMaterial",
            "color": 0xFFFFFF,
            "size": self.size,
            "vertexColors": 2,
            "transparent": True,
            "opacity": self.opacity,
            "depthWrite": False,
        }


def draw_points(
    vis: Any, points: ArrayLike, values: ArrayLike, scale: ColorScale, size: float = 0.03
) -> None:
    """Workspace points (N, 3) [m] coloured by ``values`` (N,) on ``scale``, semi-transparent."""
    g = _g()
    points = np.asarray(points, dtype=float)
    values = np.asarray(values, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ConfigurationError(f"points must have shape (N, 3), got {points.shape}")
    if values.shape != (len(points),):
        raise ConfigurationError(f"values must have shape ({len(points)},), got {values.shape}")
    geometry = g.PointsGeometry(points.T.astype(np.float32), scale.rgb(values).T.astype(np.float32))
    vis[f"{ROOT}/points"].set_object(g.Points(geometry, _TransparentPoints(size, POINT_OPACITY)))


def key_points(
    robot: Robot, zeta: ArrayLike, points: NDArray[np.float64] | None = None
) -> np.ndarray:
    """World points [m] the camera must see: pulleys with their frames, platform, points."""
    zeta = as_pose(zeta)
    pul = robot.pulleys
    tips = pul.p_WD[:, None, :] + frame_axis_length(robot) * np.swapaxes(pul.R_WD, 1, 2)
    R = robot.orientation.matrix(zeta[3:])
    centre, size = platform_box(robot)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    box = zeta[:3] + (centre + 0.5 * corners * size) @ R.T
    parts = [pul.p_WD, tips.reshape(-1, 3), box]
    if points is not None and len(points):
        parts.append(np.asarray(points, dtype=float))
    return np.vstack(parts)
