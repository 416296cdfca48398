"""The one locator of the files the package ships or relies on at run time.

- the embedded robots (URDF + pulley YAML): the repository's top-level ``urdf/``, shipped
  inside the wheel as ``cdpr_pin/urdf``;
- robots shipped in the Bologna cdpr_matlab JSON format (``urdf/NAME/robot.json``, e.g.
  ``irma4u``);
- the experiment configurations (``cdpr_pin/experiments/configs/*.yaml``);
- the study specs (``cdpr_pin/studies/specs/*.yaml``);
- the ``robots`` folder of the installed ``example-robot-data`` (URDF files only).
"""

from __future__ import annotations

import sys
from importlib import resources
from pathlib import Path

from cdpr_pin.exceptions import RobotDescriptionError

_PACKAGE = Path(str(resources.files("cdpr_pin")))


def robots_dir() -> Path:
    """Folder of the embedded robots (inside the installed package, or the repository)."""
    for candidate in (_PACKAGE / "urdf", _PACKAGE.parent / "urdf"):
        if candidate.is_dir():
            return candidate
    raise RobotDescriptionError("embedded robot files not found (broken installation?)")


def bologna_robot_json(name: str) -> Path:
    """Path of a shipped robot in the Bologna cdpr_matlab JSON format (``"irma4u"``)."""
    path = robots_dir() / name / "robot.json"
    if not path.is_file():
        known = sorted(p.parent.name for p in robots_dir().glob("*/robot.json"))
        raise RobotDescriptionError(f"no shipped robot JSON {name!r}; shipped: {known}")
    return path


def experiment_configs_dir() -> Path:
    """Folder of the shipped experiment configurations (P0, A-D)."""
    return _PACKAGE / "experiments" / "configs"


def study_specs_dir() -> Path:
    """Folder of the shipped study specs (e.g. ``calibration_study.yaml``)."""
    return _PACKAGE / "studies" / "specs"


def example_robot_data_dir() -> Path:
    """The ``robots`` folder of the installed ``example-robot-data`` (URDF files only)."""
    for entry in sys.path:
        hit = Path(entry) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if hit.is_dir():
            return hit
    raise RobotDescriptionError("example-robot-data not found: pip install example-robot-data")
