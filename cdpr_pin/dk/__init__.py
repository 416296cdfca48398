"""Direct kinematics with redundant measurements (thesis Ch. 4): one pose, a series of
samples (warm-started), a log, or an independent batch."""

from cdpr_pin.dk.batch import (
    DKSeriesResult,
    direct_kinematics_batch,
    direct_kinematics_log,
    direct_kinematics_series,
)
from cdpr_pin.dk.result import DKResult
from cdpr_pin.dk.solver import DKSolver, direct_kinematics

__all__ = [
    "DKResult",
    "DKSeriesResult",
    "DKSolver",
    "direct_kinematics",
    "direct_kinematics_batch",
    "direct_kinematics_log",
    "direct_kinematics_series",
]
