"""Direct kinematics with redundant measurements (thesis Ch. 4).

Modules: :mod:`~cdpr_pin.dk.problem` (measurement model), :mod:`~cdpr_pin.dk.solver` (the one
solver loop, :class:`DKSolver`), :mod:`~cdpr_pin.dk.checks` (consistency, ambiguity),
:mod:`~cdpr_pin.dk.series` (warm-started series and logs), :mod:`~cdpr_pin.dk.batch` (the same
steps vectorized over independent samples), :mod:`~cdpr_pin.dk.result` (results),
:mod:`~cdpr_pin.dk.smoother` (fixed-interval smoothing of a whole log,
:func:`direct_kinematics_smooth`).
"""

from cdpr_pin.dk.batch import direct_kinematics_batch
from cdpr_pin.dk.result import DKError, DKResult, DKSeriesResult
from cdpr_pin.dk.series import direct_kinematics_log, direct_kinematics_series, log_measurements
from cdpr_pin.dk.smooth_result import DKSmoothResult
from cdpr_pin.dk.smoother import direct_kinematics_smooth
from cdpr_pin.dk.solver import DKSolver, SolverOptions, direct_kinematics

__all__ = [
    "DKError",
    "DKResult",
    "DKSeriesResult",
    "DKSmoothResult",
    "DKSolver",
    "SolverOptions",
    "direct_kinematics",
    "direct_kinematics_batch",
    "direct_kinematics_log",
    "direct_kinematics_series",
    "direct_kinematics_smooth",
    "log_measurements",
]
