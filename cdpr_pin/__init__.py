"""cdpr_pin: under-actuated cable-driven parallel robots on Pinocchio.

Modelling (thesis Ch. 2), statics and free motion, direct kinematics with redundant
measurements (Ch. 4), initial-pose self-calibration (Ch. 3) and sensitivity analysis.
"""

from .exceptions import CdprError
from .loader import embedded_names, embedded_robot, load_robot, thesis_robot
from .robot import Robot

__version__ = "0.1.0"

# Functions and submodules loaded on first use (keeps `import cdpr_pin` light).
_LAZY_FUNCTIONS = {
    "direct_kinematics": "cdpr_pin.dk",
    "load_grab_json": "cdpr_pin.grab_json",
}
_LAZY_MODULES = (
    "statics",
    "sensitivity",
    "calibration",
    "simulation",
    "sensors",
    "logs",
    "orientation",
    "viewer",
    "experiments",
    "truth",
)


def __getattr__(name):
    import importlib

    if name in _LAZY_FUNCTIONS:
        return getattr(importlib.import_module(_LAZY_FUNCTIONS[name]), name)
    if name in _LAZY_MODULES:
        return importlib.import_module(f"cdpr_pin.{name}")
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
