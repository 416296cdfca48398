"""Free-motion integration with SciPy's adaptive DOP853 (order 8) and dense output.

The state ``y = [p, quaternion, v_b]`` (13,) is integrated by :func:`scipy.integrate.solve_ivp`
(``method="DOP853"``, quaternion normalized in the right-hand side), window by window (one
second of samples by default). At the log rate the dense output is evaluated and, vectorized
over the samples of a window, projected back onto the cable constraints (mass-weighted
Gauss-Newton, :meth:`LockedCableDynamics.project_batch`), then the tensions and body
accelerations are computed (:meth:`LockedCableDynamics.accelerations_batch`). The next window
starts from the last projected sample. Far fewer right-hand-side calls than a fixed 1 ms
RKMK4 step at a smaller energy drift (see benchmarks/bench_simulation.py).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from cdpr_pin.exceptions import ConvergenceError

if TYPE_CHECKING:
    from cdpr_pin.reporting import ProgressCallback
    from cdpr_pin.simulation.dynamics import LockedCableDynamics


#: Samples are projected onto the constraints to this length residual [m] (one Gauss-Newton
#: step from the integrator's ~1e-13 m drift reaches rounding).
PROJECTION_TOL = 1e-15


def integrate(
    dyn: LockedCableDynamics,
    q: NDArray[np.float64],
    v: NDArray[np.float64],
    n_steps: int,
    dt: float,
    min_tension: float,
    tol_length: float,
    progress: ProgressCallback | None = None,
    rtol: float = 1e-10,
    atol: float = 1e-14,
    window: int = 1000,
) -> tuple[Any, ...]:
    """Samples ``k = 0 .. n_steps`` at ``t = k dt`` of the motion from (q, v) (on the
    constraint manifold): ``(Q, V, A, tau, lengths, slack, projections, nfev)``; the arrays
    stop at the first sample with a tension below ``min_tension`` (``slack = (t, cable)``)."""
    y = np.concatenate([q, v])
    kept: dict[str, list[Any]] = {"Q": [], "V": [], "A": [], "tau": [], "lengths": []}
    slack, projections, nfev, k0 = None, 0, 0, 0
    while True:
        k1 = min(k0 + window, n_steps)
        Y = y[None].copy()
        if k1 > k0:
            t = dt * np.arange(k0, k1 + 1)
            sol = solve_ivp(lambda _, s: dyn.state_derivative(s), (t[0], t[-1]), y,
                            method="DOP853", rtol=rtol, atol=atol, dense_output=True)  # fmt: skip
            if not sol.success:
                raise ConvergenceError(f"DOP853 failed at t = {t[0]:.4f} s: {sol.message}")
            nfev += sol.nfev
            Y = sol.sol(t).T  # type: ignore[misc]
            Y[0] = y
        Q = Y[:, :7].copy()
        Q[:, 3:] /= np.linalg.norm(Q[:, 3:], axis=1)[:, None]
        projections += int((np.abs(dyn.cables_batch(Q).lengths - dyn.locked_lengths) > tol_length)
                           .any(axis=1).sum())  # fmt: skip
        Q, V, res = dyn.project_batch(Q, Y[:, 7:], tol=min(tol_length, PROJECTION_TOL))
        if res.max() > 100 * tol_length:
            k = int(np.argmax(res))
            raise ConvergenceError(
                f"projection onto the locked lengths failed at t = {(k0 + k) * dt:.4f} s "
                f"(residual {res[k]:.3g} m)",
                {"t": (k0 + k) * dt, "residual": float(res[k]), "q": Q[k]},
            )
        A, tau, cs = dyn.accelerations_batch(Q, V)
        low = np.flatnonzero(tau.min(axis=1) < min_tension)
        stop = len(Q) if low.size == 0 else int(low[0]) + 1
        first = 0 if k0 == 0 else 1  # the window's first sample ends the previous window
        for name, arr in zip(kept, (Q, V, A, tau, cs.lengths)):
            kept[name].append(arr[first:stop])
        if low.size:
            slack = ((k0 + int(low[0])) * dt, int(np.argmin(tau[low[0]])))
        if progress is not None:
            progress(k1, n_steps)
        if slack is not None or k1 == n_steps:
            break
        y, k0 = np.concatenate([Q[-1], V[-1]]), k1
    out = [np.concatenate(kept[name]) for name in kept]
    return (*out, slack, projections, nfev)
