"""cdpr_pin: under-actuated cable-driven parallel robots on Pinocchio.

Modelling (thesis Ch. 2), statics and free motion, direct kinematics with redundant
measurements (Ch. 4), initial-pose self-calibration (Ch. 3) and sensitivity analysis.
"""

from __future__ import annotations

from typing import Any

from cdpr_pin.exceptions import CdprError
from cdpr_pin.model.loader import embedded_names, embedded_robot, load_robot, thesis_robot
from cdpr_pin.model.robot import Robot

__version__ = "0.1.0"

# Functions and submodules loaded on first use (keeps `import cdpr_pin` light).
_LAZY_FUNCTIONS = {
    "direct_kinematics": "cdpr_pin.dk",
    "load_grab_json": "cdpr_pin.importers.grab_json",
}
_LAZY_MODULES = (
    "statics",
    "sensitivity",
    "calibration",
    "simulation",
    "viewer",
    "experiments",
    "dk",
    "kinematics",
    "model",
    "importers",
    "studies",
)
# Module paths of release 0.1, kept one release as aliases of their new homes.
_LEGACY_MODULES = {
    "sensors": "cdpr_pin.experiments.sensors",
    "logs": "cdpr_pin.experiments.logs",
    "truth": "cdpr_pin.experiments.truth",
    "orientation": "cdpr_pin.kinematics.orientation",
}


def __getattr__(name: str) -> Any:
    import importlib

    if name in _LAZY_FUNCTIONS:
        return getattr(importlib.import_module(_LAZY_FUNCTIONS[name]), name)
    if name in _LAZY_MODULES:
        return importlib.import_module(f"cdpr_pin.{name}")
    if name in _LEGACY_MODULES:
        return importlib.import_module(_LEGACY_MODULES[name])
    raise AttributeError(f"module 'cdpr_pin' has no attribute {name!r}")


__all__ = [
    "CdprError",
    "Robot",
    "__version__",
    "direct_kinematics",
    "embedded_names",
    "embedded_robot",
    "load_grab_json",
    "load_robot",
    "thesis_robot",
]
