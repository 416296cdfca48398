"""Report units of the indices and accuracy bounds (mm/mm, deg/mm, mm/deg, deg/deg, mm, deg).

The API is SI; only printed reports and figures use these. ``REPORT[measured][field]`` is
``(unit, factor)``: report value = SI value * factor.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

MM = 1000.0  # mm per m
DEG = 180.0 / np.pi  # deg per rad

_COMMON = {
    "position_tilt": ("mm/deg", MM / DEG),
    "yaw_tilt": ("deg/deg", 1.0),
    "position_error": ("mm", MM),
    "yaw_error": ("deg", DEG),
    "condition": ("-", 1.0),
}
REPORT = {
    "lengths": {"position": ("mm/mm", 1.0), "yaw": ("deg/mm", DEG / MM), **_COMMON},
    "swivel": {"position": ("mm/deg", MM / DEG), "yaw": ("deg/deg", 1.0), **_COMMON},
}
SYMBOLS = {
    "lengths": {
        "position": "S^{p,l}",
        "yaw": "S^{psi,l}",
        "position_tilt": "S^{p,zeta_f}",
        "yaw_tilt": "S^{psi,zeta_f}",
    },
    "swivel": {
        "position": "S^{p,sigma}",
        "yaw": "S^{psi,sigma}",
        "position_tilt": "S^{p,zeta_f}",
        "yaw_tilt": "S^{psi,zeta_f}",
    },
}
TEX = {
    "position": r"$S^{p,%s}_{\infty,2}$",
    "yaw": r"$S^{\psi,%s}_{\infty,2}$",
    "position_tilt": r"$S^{p,\zeta_f}_{\infty,2}$",
    "yaw_tilt": r"$S^{\psi,\zeta_f}_{\infty,2}$",
    "position_error": r"$\|\mathrm{d}\mathbf{p}_{\max}\|_2$",
    "yaw_error": r"$|\mathrm{d}\psi_{\max}|$",
    "condition": r"cond $J_c$",
}


def report_unit(measured: str, field: str) -> str:
    return REPORT[measured][field][0]


def to_report(measured: str, field: str, values: ArrayLike) -> NDArray[np.float64]:
    """SI values of ``field`` in report units."""
    return np.asarray(values, dtype=float) * REPORT[measured][field][1]


def label(measured: str, field: str) -> str:
    """Axis/colour-bar label with symbol and unit, e.g. ``$S^{p,l}_{inf,2}$ [mm/mm]``."""
    tex = TEX[field]
    if "%s" in tex:
        tex = tex % ("l" if measured == "lengths" else r"\sigma")
    return f"{tex} [{report_unit(measured, field)}]"
