"""Dynamics-aware self-calibration ``ml_dynamic`` (thesis Sec. 5.2, issue 17).

The kinematic methods fit a free pose to every sample; this one constrains every swing's
trajectory by the locked-cable free-motion equations, so the unknowns are l0 (and sigma0),
each swing's initial state and the platform's mass properties (COG, inertia, damping).
Entry point :func:`calibrate_dynamic`; design in docs/dynamic_calibration.md, measurements in
docs/dynamic_calibration_results.md.

Modules (one concept each): ``body`` (mass matrix and bias forces from the mass
properties), ``dynamics`` (KKT free motion), ``integrate`` (RK4 with tangents),
``chart`` (minimal coordinates on the constraint manifold), ``sensors``,
``problem`` (options, data, layout), ``residuals`` (residuals and the
tangent-equation Jacobian), ``solver`` (Schur Levenberg-Marquardt), ``start``
(kinematic start), ``validation`` (adequacy, swing frequencies), ``result``,
``method`` (the pipeline) and ``bounds`` (Cramer-Rao bounds, simulated truths).
"""

from cdpr_pin.calibration.dynamic.method import calibrate_dynamic
from cdpr_pin.calibration.dynamic.problem import ESTIMABLE, DynamicOptions
from cdpr_pin.calibration.dynamic.result import DynamicCalibrationResult
from cdpr_pin.calibration.dynamic.validation import Adequacy, SegmentModes

__all__ = [
    "ESTIMABLE",
    "Adequacy",
    "DynamicCalibrationResult",
    "DynamicOptions",
    "SegmentModes",
    "calibrate_dynamic",
]
