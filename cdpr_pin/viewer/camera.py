"""Meshcat's camera: fit it to the scene, set it, and project points to pixels.

Meshcat's camera is a three.js ``PerspectiveCamera`` (vertical field of view 75 deg) under
``/Cameras/default/rotated``, a frame whose axes are ``[x, z, -y]`` of the world (three.js is
y-up), driven by orbit controls that look at the world origin with z up. :func:`apply`
therefore shifts the drawn scene (``/cdpr``) by minus the view target and puts the camera at
``position - target`` in that rotated frame. :func:`project` is the same pinhole model, so a
test can find the pixel of any world point in a screenshot.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

FOV_Y = np.radians(75.0)  # meshcat's default PerspectiveCamera
ASPECT = 4.0 / 3.0  # width / height the view is fitted for (1024 x 768)
#: Viewing direction (from the target towards the camera): in front (-y), right, above.
DIRECTION = np.array([0.3, -1.0, 0.7])
#: Normalized-device-coordinate box the scene must fill: the top strip holds Meshcat's
#: "Open Controls" bar, the right side the HTML legend (when there is one).
NDC_BOX = {"x": (-0.92, 0.92), "y": (-0.9, 0.84)}
NDC_BOX_LEGEND = {"x": (-0.94, 0.56), "y": (-0.9, 0.84)}
#: Smallest camera distance, in radii of the points' bounding sphere (mild perspective).
MIN_DISTANCE = 1.6


@dataclass(frozen=True)
class CameraView:
    """A pinhole camera in world coordinates [m], z up."""

    position: np.ndarray  # (3,)
    target: np.ndarray  # (3,) orbit centre, drawn at meshcat's origin
    fov_y: float = FOV_Y  # [rad]

    def basis(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(right, up, forward) unit vectors of the camera in world axes."""
        forward = self.target - self.position
        forward = forward / np.linalg.norm(forward)
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right = right / np.linalg.norm(right)
        return right, np.cross(right, forward), forward

    def ndc(self, points: ArrayLike, aspect: float = ASPECT) -> np.ndarray:
        """(N, 2) normalized device coordinates ([-1, 1], y up) of world points (N, 3)."""
        right, up, forward = self.basis()
        rel = np.atleast_2d(np.asarray(points, dtype=float)) - self.position
        depth = rel @ forward
        t = np.tan(0.5 * self.fov_y)
        return np.column_stack([(rel @ right) / (depth * t * aspect), (rel @ up) / (depth * t)])


def project(view: CameraView, points: ArrayLike, width: int, height: int) -> np.ndarray:
    """(N, 2) pixel coordinates (column, row; row 0 at the top) of world points (N, 3)."""
    ndc = view.ndc(points, width / height)
    return np.column_stack([(ndc[:, 0] + 1) * 0.5 * width, (1 - ndc[:, 1]) * 0.5 * height])


def _pan(coord: Any, depth: Any, scale: Any, centre: Any) -> float:
    """Camera shift along one image axis that centres the extreme points on ``centre``.

    A point at camera coordinate ``coord`` and ``depth`` has NDC ``(coord - s) / (depth
    scale)`` after a shift ``s``; the mean NDC of the two extremes is linear in ``s``.
    """
    ndc = coord / (depth * scale)
    i, j = int(np.argmin(ndc)), int(np.argmax(ndc))
    a = coord[i] / depth[i] + coord[j] / depth[j]
    return float((a - 2.0 * scale * centre) / (1.0 / depth[i] + 1.0 / depth[j]))


def _centred(
    points: NDArray[np.float64], target: Any, distance: Any, direction: Any, box: Any, aspect: Any
) -> Any:
    """The view at ``distance`` whose image of ``points`` is centred in ``box``."""
    view = CameraView(target + distance * direction, target)
    t = np.tan(0.5 * view.fov_y)
    for _ in range(8):
        right, up, forward = view.basis()
        rel = points - view.position
        depth = rel @ forward
        sx = _pan(rel @ right, depth, t * aspect, 0.5 * sum(box["x"]))
        sy = _pan(rel @ up, depth, t, 0.5 * sum(box["y"]))
        if abs(sx) + abs(sy) < 1e-9:
            break
        delta = sx * right + sy * up
        view = CameraView(view.position + delta, view.target + delta)
    return view


def _fits(view: Any, points: NDArray[np.float64], box: Any, aspect: Any) -> bool:
    ndc = view.ndc(points, aspect)
    return bool(
        np.ptp(ndc[:, 0]) <= box["x"][1] - box["x"][0]
        and np.ptp(ndc[:, 1]) <= box["y"][1] - box["y"][0]
    )


def bounding_radius(points: NDArray[np.float64]) -> float:
    """Radius [m] of the sphere about the bounding-box centre holding every point (>= 0.1)."""
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    return max(float(np.max(np.linalg.norm(points - centre, axis=1))), 0.1)


def fit(
    points: ArrayLike,
    legend: bool = False,
    direction: ArrayLike = DIRECTION,
    aspect: float = ASPECT,
) -> CameraView:
    """The closest view along ``direction`` whose image holds every point (N, 3) [m].

    The image is fitted into :data:`NDC_BOX` (or :data:`NDC_BOX_LEGEND`, leaving the right
    side free for the HTML legend) for a window of width/height ``aspect``.
    """
    points = np.asarray(points, dtype=float)
    direction = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    box = NDC_BOX_LEGEND if legend else NDC_BOX
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    near, far = MIN_DISTANCE * bounding_radius(points), 20.0 * bounding_radius(points)
    if not _fits(_centred(points, centre, far, direction, box, aspect), points, box, aspect):
        return _centred(points, centre, far, direction, box, aspect)
    for _ in range(40):  # bisection on the distance
        middle = 0.5 * (near + far)
        if _fits(_centred(points, centre, middle, direction, box, aspect), points, box, aspect):
            far = middle
        else:
            near = middle
    return _centred(points, centre, far, direction, box, aspect)


def apply(vis: Any, view: CameraView) -> None:
    """Set Meshcat's camera to ``view`` (shifts ``/cdpr`` by minus the target)."""
    from cdpr_pin.viewer.scene import ROOT, homogeneous

    vis[ROOT].set_transform(homogeneous(p=-view.target))
    offset = view.position - view.target  # world [x, y, z] -> rotated frame [x, z, -y]
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
    )
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
