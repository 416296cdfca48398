"""Free-motion simulation of the platform with locked winches (thesis Sec. 3.1).

- :mod:`.dynamics`: KKT dynamics with Pinocchio's mass matrix and bias forces.
- :mod:`.integrator`: RKMK4 on SE(3) with projection onto the cable constraints.
- :mod:`.excitation`: swing start (equilibrium lengths, free-direction excitation).
- :mod:`.frequencies`: dominant frequencies of the simulated swing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from numpy.typing import ArrayLike

from cdpr_pin.simulation.dynamics import LockedCableDynamics
from cdpr_pin.simulation.excitation import InitialState, initial_state
from cdpr_pin.simulation.frequencies import dominant_frequencies
from cdpr_pin.simulation.integrator import Trajectory, simulate

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


def swing(
    robot: Robot,
    zeta_center: ArrayLike,
    duration: float,
    free_velocity: ArrayLike | None = None,
    free_offset: ArrayLike | None = None,
    **options: Any,
) -> Trajectory:
    """Simulate a swing about ``zeta_center`` with its lengths locked (see :func:`simulate`)."""
    start = initial_state(robot, zeta_center, free_velocity, free_offset)
    return simulate(robot, start.q, start.v_body, start.locked_lengths, duration, **options)


__all__ = [
    "InitialState",
    "LockedCableDynamics",
    "Trajectory",
    "dominant_frequencies",
    "initial_state",
    "simulate",
    "swing",
]
