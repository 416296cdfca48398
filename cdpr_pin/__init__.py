"""cdpr_pin: under-actuated cable-driven parallel robots on Pinocchio.

Modelling (thesis Ch. 2), statics and free motion, direct kinematics with redundant
measurements (Ch. 4), initial-pose self-calibration (Ch. 3) and sensitivity analysis.
"""

from .exceptions import CdprError
from .loader import embedded_names, embedded_robot, load_robot, thesis_robot
from .robot import Robot

__version__ = "0.1.0"

__all__ = [
    "CdprError",
    "Robot",
    "__version__",
    "embedded_names",
    "embedded_robot",
    "load_robot",
    "thesis_robot",
]
