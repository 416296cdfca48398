"""The thesis's three self-calibration algorithms as published (Ch. 3).

1. ``incremental_swivel`` (Sec. 3.1, Eqs. 3.3-3.12): unknowns all poses, sigma^0, l^0.
2. ``absolute_swivel`` (Sec. 3.2, Eqs. 3.14-3.20): unknowns all poses, l^0.
3. ``swivel_inclinometer`` (Sec. 3.3, Eqs. 3.23-3.37): unknowns position and yaw of all
   poses (roll, pitch = inclinometer readings), sigma^0, l^0.

All use the velocity equations G_k (switchable), the measured length changes between
segments as exact, and SciPy's TRF with the sparse analytic Jacobian. Residuals are
weighted by the sensor noise: the length equations carry the length-change error, so their
standard deviation is that of dl (e / sqrt(3)).

Thesis corrections (see docs/calibration.md): the counting "n(3 lambda - N) equations"
holds for one segment only; with S segments the G_k stencils must not straddle a segment
change, so there are n(2 lambda) + n(lambda - S N) equations. Eq. 3.1 with several
segments needs the length change of each segment in Eq. 3.2 (``l(zeta_k) = l^0 + dl_s``),
which the thesis uses but does not write.
"""

from __future__ import annotations

from cdpr_pin.calibration.problem import Formulation, NoiseModel

THESIS_METHODS = ("incremental_swivel", "absolute_swivel", "swivel_inclinometer")


def formulation(
    method: str, noise: NoiseModel, velocity_equations: bool = True, order: int = 7
) -> Formulation:
    """The :class:`Formulation` of one published algorithm."""
    common = dict(
        length_changes="exact",
        velocity_equations=velocity_equations,
        order=order,
        noise=noise,
        length_sd=noise.length_change_sd,
    )
    if method == "incremental_swivel":
        return Formulation(swivel="incremental", **common)
    if method == "absolute_swivel":
        return Formulation(swivel="absolute", **common)
    if method == "swivel_inclinometer":
        return Formulation(swivel="incremental", fixed_roll_pitch=True, **common)
    raise KeyError(method)
