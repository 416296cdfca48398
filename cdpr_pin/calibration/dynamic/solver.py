"""Levenberg-Marquardt with Schur-complement steps over per-swing blocks and globals.

The Jacobian is block-arrow: the rows of swing k depend on its own block (initial state,
length change) and on the globals (l0, sigma0, mass properties, damping). The normal
equations are formed per swing (``H_kk``, ``H_kg``) and the blocks are eliminated,
``S = H_gg - sum_k H_gk H_kk^-1 H_kg`` (at most 19 x 19), so a step costs K small dense
solves (the kinematic methods' :func:`~cdpr_pin.calibration.solvers.solve_schur` eliminates
sparse per-sample pose blocks instead). Marquardt scaling ``mu diag(H)``. After an accepted
step the model re-centres the swing charts (a retraction: the block unknowns are
increments). ``S^-1`` at the solution is the Gaussian covariance of the globals.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.dynamic.residuals import DynamicModel, Estimate, Linearization
from cdpr_pin.exceptions import CdprError

if TYPE_CHECKING:
    from collections.abc import Callable

MU_START, MU_MAX = 1e-4, 1e10


@dataclass(frozen=True)
class NormalEquations:
    """``J^T J`` and ``J^T r`` in block form (prior rows included)."""

    Hbb: np.ndarray  # (K, nb, nb)
    Hbg: np.ndarray  # (K, nb, ng)
    Hgg: np.ndarray  # (ng, ng)
    gb: np.ndarray  # (K, nb)
    gg: np.ndarray  # (ng,)


def normal_equations(model: DynamicModel, lin: Linearization) -> NormalEquations:
    """Block normal equations of a linearization (module docstring)."""
    Hbb = np.einsum("kmi,kmj->kij", lin.Jb, lin.Jb)
    Hbg = np.einsum("kmi,kmj->kij", lin.Jb, lin.Jg)
    Hgg = np.einsum("kmi,kmj->ij", lin.Jg, lin.Jg) + lin.J_prior_g.T @ lin.J_prior_g
    gb = np.einsum("kmi,km->ki", lin.Jb, lin.r)
    gg = np.einsum("kmi,km->i", lin.Jg, lin.r) + lin.J_prior_g.T @ lin.r_prior_g
    f = model.layout.n_free
    if Hbb.shape[1] > 2 * f:
        sd = model.noise.length_change_sd
        idx = np.arange(2 * f, Hbb.shape[1])
        Hbb[1:, idx, idx] += 1.0 / sd**2
        gb[1:, 2 * f :] += lin.r_prior_b[1:] / sd
        Hbb[0, idx, idx] = 1.0  # swing 0 has no length change: its delta columns are unused
    return NormalEquations(Hbb, Hbg, Hgg, gb, gg)


def schur_step(ne: NormalEquations, mu: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Damped Gauss-Newton step: block steps (K, nb), global steps (ng,) and the reduced
    matrix ``S`` (ng, ng)."""
    Hbb = ne.Hbb + mu * np.einsum("kii->ki", ne.Hbb)[:, :, None] * np.eye(ne.Hbb.shape[1])
    Hgg = ne.Hgg + mu * np.diag(np.diag(ne.Hgg))
    X = np.linalg.solve(Hbb, np.concatenate([ne.Hbg, ne.gb[..., None]], axis=-1))
    HiHbg, Higb = X[..., :-1], X[..., -1]
    S = Hgg - np.einsum("kbi,kbj->ij", ne.Hbg, HiHbg)
    dg = np.linalg.solve(S, -ne.gg + np.einsum("kbi,kb->i", ne.Hbg, Higb))
    db = -Higb - np.einsum("kbi,i->kb", HiHbg, dg)
    return db, dg, S


def reduced_information(ne: NormalEquations) -> np.ndarray:
    """Fisher information of the globals with the blocks eliminated (``S`` at mu = 0)."""
    return schur_step(ne, 0.0)[2]


@dataclass(frozen=True)
class SolveResult:
    """Outcome of :func:`solve`: the final point, its linearization and normal equations."""

    estimate: Estimate
    lin: Linearization
    ne: NormalEquations
    cost: float
    iterations: int
    converged: bool
    status: str


def solve(
    model: DynamicModel,
    est: Estimate,
    window: float | None = None,
    max_iterations: int = 30,
    ftol: float = 1e-10,
    atol: float = 0.0,
    xtol: float = 1e-12,
    progress: Callable[[int, float], object] | None = None,
) -> SolveResult:
    """Minimize the cost over blocks and globals from ``est`` on the time ``window`` [s].

    Converged when an accepted step lowers the cost by less than ``max(ftol cost, atol)``
    (``atol`` in chi-square / 2 units: 1e-3 means the data cannot tell the points apart) or
    the step is below ``xtol``. ``progress(iteration, cost)`` after every step.
    """
    lin = model.linearize(est, window)
    cost, mu = lin.cost, MU_START
    if not np.isfinite(cost):
        ne = normal_equations(model, lin)
        return SolveResult(est, lin, ne, cost, 0, False, "non-finite residuals at the start")
    it, status, converged = 0, "maximum number of iterations reached", False
    for it in range(1, max_iterations + 1):
        ne = normal_equations(model, lin)
        while True:
            try:
                db, dg, _ = schur_step(ne, mu)
                trial, u = model.apply(est, db, dg)
                new_cost, x0, _ = model.cost(trial, window, u)
            except (CdprError, np.linalg.LinAlgError):
                new_cost = np.inf
            if np.isfinite(new_cost) and new_cost <= cost:
                break
            mu *= 8.0
            if mu > MU_MAX:
                return SolveResult(est, lin, ne, cost, it, False, "no step lowers the cost")
        step = float(np.sqrt((db**2).sum() + (dg**2).sum()))
        decrease, previous = cost - new_cost, est
        est = model.recentre(trial, x0)
        try:
            lin = model.linearize(est, window)
        except (CdprError, np.linalg.LinAlgError) as exc:
            ne = normal_equations(model, lin)
            return SolveResult(previous, lin, ne, cost, it, False, f"linearization failed: {exc}")
        cost, mu = lin.cost, max(mu / 4.0, 1e-9)
        if progress is not None:
            progress(it, cost)
        if decrease <= max(ftol * cost, atol) or step <= xtol:
            converged = True
            status = "step below xtol" if step <= xtol else "cost change below tolerance"
            break
    return SolveResult(est, lin, normal_equations(model, lin), cost, it, converged, status)
