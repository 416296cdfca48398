"""Statics of under-actuated cable robots: geometrico-static problems, stability, natural
frequencies and the static workspace (see docs/statics.md)."""

from cdpr_pin.statics.direct import direct_geometrico_static
from cdpr_pin.statics.equilibrium import DEFAULT_TENSION_LIMITS, Equilibrium, resolve_tension_limits
from cdpr_pin.statics.inverse import inverse_geometrico_static
from cdpr_pin.statics.stability import is_stable, reduced_stiffness
from cdpr_pin.statics.vibrations import natural_frequencies, normal_modes, reduced_mass_matrix
from cdpr_pin.statics.workspace import (
    Workspace,
    default_box,
    random_equilibria,
    static_workspace,
    workspace_grid,
)

__all__ = [
    "DEFAULT_TENSION_LIMITS",
    "Equilibrium",
    "Workspace",
    "default_box",
    "direct_geometrico_static",
    "inverse_geometrico_static",
    "is_stable",
    "natural_frequencies",
    "normal_modes",
    "random_equilibria",
    "reduced_mass_matrix",
    "reduced_stiffness",
    "resolve_tension_limits",
    "static_workspace",
    "workspace_grid",
]
