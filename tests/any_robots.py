"""Test helper: the embedded robots of any cable count, also before the core accepts n >= 6.

:func:`load` builds a robot from ``urdf/<name>/pulleys.yaml`` with ``cdpr_pin.load_robot``; where
that refuses n >= 6 cables (the core's "1 to 5 cables" check), it builds the same robot as a
:class:`Robot` subclass whose construction skips that single check (all six coordinates
controlled, none free). Everything the modules under test use (kinematics, batches, statics
wrenches) is written for any n already. ``CORE_ANY_N`` tells whether the core does it itself;
tests that need the real change are marked ``NEEDS_CORE``.
"""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_pin.exceptions import RobotDescriptionError
from cdpr_pin.kinematics import orientation
from cdpr_pin.model import coordinates
from cdpr_pin.model.description import load_yaml, parse_robot_spec
from cdpr_pin.model.loader import load_robot
from cdpr_pin.model.platform import Platform
from cdpr_pin.model.robot import Robot, as_pose
from cdpr_pin.resources import robots_dir

#: Robots added for issue 13 (n = 3, 8, 6) and the package's own ones.
NEW_ROBOTS = ("grab3", "ipanema8", "robocrane6")
ALL_ROBOTS = ("thesis", "offset", "solo12", *NEW_ROBOTS)


def _core_any_n() -> bool:
    try:
        coordinates.resolve_controlled(None, 8, "rpy")
    except RobotDescriptionError:
        return False
    return True


CORE_ANY_N = _core_any_n()
NEEDS_CORE = pytest.mark.xfail(
    not CORE_ANY_N, strict=True, reason="needs n>=6 core (coordinates.resolve_controlled)"
)


class AnyRobot(Robot):
    """A :class:`Robot` with n >= 6 cables built without the core's cable-count check."""

    def __init__(self, platform, pulleys, orientation_name="rpy", controlled=None, **kwargs):
        if pulleys.n_cables < 6:
            super().__init__(platform, pulleys, orientation_name, controlled, **kwargs)
            return
        if controlled is not None and tuple(sorted(controlled)) != tuple(range(6)):
            raise RobotDescriptionError("a robot with n >= 6 cables controls all six coordinates")
        self.urdf_path = kwargs.get("urdf_path")
        self.platform = platform
        self.pulleys = pulleys
        self.name = kwargs.get("name", "robot")
        self.orientation = orientation.get(orientation_name)
        self.controlled = tuple(range(6))
        self.free = ()
        home = kwargs.get("home_pose")
        self.home_pose = as_pose(home if home is not None else [0, 0, -1.0, 0, 0, 0])
        limits = kwargs.get("tension_limits")
        self.tension_limits = tuple(limits) if limits else (0.0, np.inf)

    @property
    def n_free(self) -> int:
        return max(0, 6 - self.n_cables)


def yaml_path(name: str):
    return robots_dir() / name / "pulleys.yaml"


def load_yaml_robot(path, orientation_name=None) -> Robot:
    """``cdpr_pin.load_robot(None, path)``, or the :class:`AnyRobot` equivalent for n >= 6."""
    try:
        return load_robot(None, path, orientation=orientation_name)
    except RobotDescriptionError as exc:
        if "1 to 5 cables" not in str(exc):
            raise
    spec = parse_robot_spec(load_yaml(path), path.parent)
    platform = Platform.from_urdf(spec.urdf, spec.pulleys.anchors, spec.gravity)
    return AnyRobot(
        platform,
        spec.pulleys,
        orientation_name or spec.orientation,
        name=spec.name,
        home_pose=spec.home_pose,
        tension_limits=spec.tension_limits,
        urdf_path=spec.urdf,
    )


def load(name: str, orientation_name=None) -> Robot:
    """An embedded robot (the package's or one of :data:`NEW_ROBOTS`) by folder name."""
    return load_yaml_robot(yaml_path(name), orientation_name)
