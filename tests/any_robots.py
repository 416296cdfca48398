"""Test helper: the embedded robots of any cable count (3, 4, 6 and 8 cables), loaded from
``urdf/<name>/pulleys.yaml`` with ``cdpr_pin.load_robot``."""

from __future__ import annotations

from cdpr_pin.model.loader import embedded_names, load_robot
from cdpr_pin.model.robot import Robot
from cdpr_pin.resources import robots_dir

#: Robots added for issue 13 (n = 3, 8, 6) and the package's own ones.
NEW_ROBOTS = ("grab3", "ipanema8", "robocrane6")
ALL_ROBOTS = ("thesis", "offset", "solo12", *NEW_ROBOTS)
assert set(ALL_ROBOTS) <= set(embedded_names())


def yaml_path(name: str):
    return robots_dir() / name / "pulleys.yaml"


def load_yaml_robot(path, orientation_name=None) -> Robot:
    """``cdpr_pin.load_robot(None, path)`` (the YAML names its URDF)."""
    return load_robot(None, path, orientation=orientation_name)


def load(name: str, orientation_name=None) -> Robot:
    """An embedded robot by folder name."""
    return load_yaml_robot(yaml_path(name), orientation_name)
