"""Fixed-step RK4 sampling of the free motion; the tangent equations ride along.

Samples are ``t_j = t_0 + j dt`` with ``substeps`` classical RK4 steps per sample. Applied to
complex-step states (:mod:`cdpr_pin.kinematics.complex_step`) the RK4 step *is* RK4 applied to
the augmented system ``[x; dx/dp]``: Runge-Kutta methods commute with differentiation, so the
imaginary parts are the exact derivatives of the discrete trajectory (the variational
equations integrated by the same scheme), consistent with the residuals to round-off.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from cdpr_pin.calibration.dynamic.dynamics import FreeMotion


class Samples(NamedTuple):
    """States (B, S, 13) and body accelerations (B, S, 6) at the S sample times."""

    x: np.ndarray
    v_dot: np.ndarray


def sample(
    rhs: FreeMotion, x0: np.ndarray, n_samples: int, dt: float, substeps: int = 1
) -> Samples:
    """Integrate from ``x0`` (B, 13) and return the states at ``n_samples`` sample times
    ``dt`` [s] apart."""
    h = dt / substeps
    x = np.array(x0)
    X = np.empty((x.shape[0], n_samples, 13), dtype=x.dtype)
    A = np.empty((x.shape[0], n_samples, 6), dtype=x.dtype)
    for j in range(n_samples):
        k1, a1 = rhs.rate(x)
        X[:, j], A[:, j] = x, a1
        if j == n_samples - 1:
            break
        for s in range(substeps):
            if s:
                k1 = rhs.rate(x)[0]
            k2 = rhs.rate(x + 0.5 * h * k1)[0]
            k3 = rhs.rate(x + 0.5 * h * k2)[0]
            k4 = rhs.rate(x + h * k3)[0]
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return Samples(X, A)
