"""Loading robots: any URDF + pulley YAML, and the embedded robots shipped in the wheel."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from cdpr_pin.exceptions import RobotDescriptionError
from cdpr_pin.model import coordinates
from cdpr_pin.model.description import name_source, read_robot_spec
from cdpr_pin.model.platform import Platform
from cdpr_pin.model.pulley_check import check_pulleys
from cdpr_pin.model.robot import Robot
from cdpr_pin.model.validation import (
    check_platform_inertia,
    check_scale,
    check_urdf_inertials,
)
from cdpr_pin.resources import robots_dir

EMBEDDED = {
    "thesis": "thesis/pulleys.yaml",  # Tables 3.1-3.2 of the thesis, r_i = 0
    "offset": "offset/pulleys.yaml",  # pulley radii > 0, anchors off the COG
    "solo12": "solo12/pulleys.yaml",  # example-robot-data quadruped, legs locked
    "go1": "go1/pulleys.yaml",  # example-robot-data Unitree Go1, legs locked
    "grab3": "grab3/pulleys.yaml",  # Bologna GRAB, 3 cables, r > 0 (cdpr_matlab numbers)
    "robocrane6": "robocrane6/pulleys.yaml",  # CASPR NIST RoboCrane, 6 cables, suspended
    "ipanema8": "ipanema8/pulleys.yaml",  # CASPR IPAnema 1, 8 cables, fully constrained
}


def embedded_names() -> tuple[str, ...]:
    return tuple(EMBEDDED)


def embedded_paths(name: str) -> tuple[Path | None, Path]:
    """(URDF, pulley YAML) paths of an embedded robot."""
    if name not in EMBEDDED:
        raise RobotDescriptionError(f"unknown embedded robot {name!r}; have {embedded_names()}")
    yaml_path = robots_dir() / EMBEDDED[name]
    return read_robot_spec(yaml_path).urdf, yaml_path


def load_robot(
    urdf_path: str | Path | None = None,
    pulleys_yaml_path: str | Path | None = None,
    orientation: str | None = None,
    controlled: Sequence[int | str] | None = None,
    home_pose: NDArray[np.float64] | None = None,
    *,
    check_frames: bool = True,
) -> Robot:
    """Build a :class:`Robot` from a platform URDF and a pulley YAML.

    ``urdf_path`` may be None when the YAML names its URDF (``urdf:``, relative to the
    YAML file). ``orientation``, ``controlled`` and ``home_pose`` override the YAML settings.
    The URDF inertials are checked (physical inertias) and so is the scale of the robot
    (metres, see :func:`cdpr_pin.model.validation.check_scale`). With ``check_frames`` the
    pulley frames are checked at the home pose (:func:`~cdpr_pin.model.pulley_check.
    check_pulleys`): a :class:`~cdpr_pin.warnings.PulleyFrameWarning` for a frame that is
    probably entered with a wrong sign; cables with ``far_side_wrap: true`` in the YAML wrap
    the far side by design (a note, no warning). Importers pass ``check_frames=False`` for
    the provisional robot they build to compute a home pose.
    """
    if pulleys_yaml_path is None:
        raise RobotDescriptionError("a pulley YAML file is required")
    yaml_path = Path(pulleys_yaml_path)
    spec = read_robot_spec(yaml_path)
    urdf = Path(urdf_path) if urdf_path is not None else spec.urdf
    if urdf is None:
        raise RobotDescriptionError(f"{yaml_path}: no URDF given and none named in the YAML")
    if not urdf.is_file():
        raise RobotDescriptionError(f"{yaml_path}: URDF file not found: {urdf}")
    check_urdf_inertials(urdf)
    try:
        platform = Platform.from_urdf(urdf, spec.pulleys.anchors, spec.gravity, spec.locked_joints)
    except RobotDescriptionError as exc:
        name_source(exc, f"{yaml_path} with {urdf.name}")
        raise
    try:
        if controlled is None and spec.controlled is not None:
            # resolve names in the YAML's own parametrization, then keep the indices
            controlled = coordinates.resolve_controlled(
                spec.controlled, spec.pulleys.n_cables, spec.orientation
            )
        robot = Robot(
            platform,
            spec.pulleys,
            orientation or spec.orientation,
            controlled=controlled,
            name=spec.name,
            home_pose=spec.home_pose if home_pose is None else home_pose,
            tension_limits=spec.tension_limits,
            urdf_path=urdf,
        )
    except RobotDescriptionError as exc:
        name_source(exc, str(yaml_path))
        raise
    check_platform_inertia(robot.platform, str(urdf))
    check_scale(robot, str(yaml_path))
    if check_frames:
        check_pulleys(robot, far_side_wrap=spec.pulleys.far_side_wrap)
    return robot


def embedded_robot(name: str = "thesis", orientation: str | None = None) -> Robot:
    """One of the robots shipped with the package (see :func:`embedded_names`)."""
    urdf, yaml_path = embedded_paths(name)
    return load_robot(urdf, yaml_path, orientation=orientation)


def thesis_robot(orientation: str = "rpy") -> Robot:
    """The 4-cable robot of the thesis (Tables 3.1, 3.2): r_i = 0, m = 1 kg, P = COG."""
    return embedded_robot("thesis", orientation=orientation)
