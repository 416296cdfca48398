"""Free-motion simulation of the platform with locked winches (thesis Sec. 3.1).

- :mod:`.dynamics`: KKT dynamics with Pinocchio's mass matrix and bias forces.
- :mod:`.integrator`: RKMK4 on SE(3) with projection onto the cable constraints.
- :mod:`.excitation`: swing start (equilibrium lengths, free-direction excitation).
- :mod:`.frequencies`: dominant frequencies of the simulated swing.
"""

from cdpr_pin.simulation.dynamics import LockedCableDynamics
from cdpr_pin.simulation.excitation import InitialState, initial_state
from cdpr_pin.simulation.frequencies import dominant_frequencies
from cdpr_pin.simulation.integrator import Trajectory, simulate


def swing(robot, zeta_center, duration, free_velocity=None, free_offset=None, **options):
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
