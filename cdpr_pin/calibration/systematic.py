"""Systematic uncertainty of the globals from errors no resampling can see (consider
parameters).

A pulley point or an anchor off by a millimetre, or a load cell with a small bias or scale
error, biases every sample of a static-hold log the same way: the holds are few and the
error is common to all of them, so neither the misfit scale nor the jackknife over holds
sees it (on simulated IRMA4U holds with 1 mm pulley errors the reported sd was 3-9 times
smaller than the l0 error). These errors ``c`` are *consider* parameters: not estimated
(estimating 24 geometry corrections from 8 holds converges slowly and does not make l0
better), but with a prior sd each, their first-order effect on the estimate is

.. math:: \\delta g = -S^{-1} S_{gc}\\, c, \\qquad C_{sys} = K P K^T,\\quad K = S^{-1} S_{gc},

with ``S`` the reduced information of the globals (poses profiled out, :mod:`.schur`),
``S_gc = sum_k B~_k^T C~_k`` the reduced cross information of the consider columns ``C_k``
(weighted, with the pose directions projected out like ``B~_k``) and ``P = diag(sd^2)``.
``C_sys`` is added to the reported covariance.

Columns: pulley points (world) and anchors (platform axes) in the length and swivel rows
(first order, :meth:`~.model.Problem.evaluate` with the geometry blocks) and, with the
equilibrium rows, through the cable directions ``dt = (I - t t^T) dA / |rho|`` and the
moment arms of ``W = weight - sum tau_i [t_i; a'_i x t_i]`` (statics.wrench); load-cell
biases and scale errors ``dW/db_i = xi_i``, ``dW/ds_i = tau_i xi_i`` (unless estimated:
``tension_offsets``, ``tension_scales``); without load cells the
cable stretch the model leaves out, ``-(tau_i - mean tau_i)`` per unit compliance in the
length rows with the tensions of the statics at the estimated poses.
"""

from __future__ import annotations

import copy
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.layout import Block
from cdpr_pin.calibration.noise import inverse_or_pinv

if TYPE_CHECKING:
    from cdpr_pin.calibration.model import Problem
    from cdpr_pin.calibration.schur import Linearization
    from cdpr_pin.calibration.uncertainty import Covariances

#: [m] prior sd of the pulley points (world) and anchors (platform) of a robot as built
GEOMETRY_SD = 1.5e-3
LOAD_CELL_BIAS_SD = 2.0  # [N]
LOAD_CELL_SCALE_SD = 0.01  # relative
STRETCH_SD = 2.5e-5  # [m/N] stretch of cables whose tensions are not measured (2.5 mm/100 N)
GEOMETRY = ("pulleys", "anchors")


def _geometry_kinematic(problem: Problem, poses: np.ndarray, g: np.ndarray) -> np.ndarray:
    """(N, m, 6n) columns of the pulley and anchor positions in the length/swivel rows."""
    lay = problem.layout
    n = lay.n_cables
    extra = tuple(Block(name, 3 * n) for name in GEOMETRY)
    base = replace(lay, blocks=tuple(b for b in lay.blocks if b.name not in GEOMETRY))
    aug = replace(base, blocks=base.blocks + extra)
    pr = copy.copy(problem)
    pr.layout, pr.columns = aug, aug.columns(problem.data.segment)
    values = lay.unpack(g)
    values.update({b.name: np.zeros(b.size) for b in extra})
    _, _, B = pr.evaluate(poses, aug.pack(values))
    assert B is not None
    start = base.common_size
    return B[:, :, start : start + 6 * n]


def _equilibrium_columns(problem: Problem, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Geometry (N, 6, 6n) and load-cell (N, 6, 2n) columns of the equilibrium rows."""
    from cdpr_pin.statics import wrench

    terms = wrench.pose_terms(problem.robot, poses)
    n = problem.data.n_cables
    N = len(poses)
    tensions = problem.data.tensions
    tau = np.zeros((N, n)) if tensions is None else np.nan_to_num(tensions)
    t, a = terms.t, terms.a_rel
    rho = terms.bend_weights[:, :n]  # |rho_i|, straight part of the cable
    P = (np.eye(3)[None, None] - t[..., :, None] * t[..., None, :]) / rho[..., None, None]
    geo = np.zeros((N, 6, 6 * n))
    for i in range(n):
        for name, sign, k in (("pulleys", -1.0, 0), ("anchors", 1.0, 1)):
            dA = np.eye(3)[None] if name == "pulleys" else terms.R  # d(point)/d(parameter)
            dt = sign * P[:, i] @ dA  # (N, 3, 3)
            moment = np.cross(a[:, i, :, None], dt, axis=1)
            if name == "anchors":
                moment = moment + np.cross(dA, t[:, i, :, None], axis=1)
            cols = slice(3 * n * k + 3 * i, 3 * n * k + 3 * i + 3)
            geo[:, :3, cols] = -tau[:, i, None, None] * dt
            geo[:, 3:, cols] = -tau[:, i, None, None] * moment
    xi = terms.xi  # (N, n, 6)
    cells = np.concatenate([np.swapaxes(xi, 1, 2), np.swapaxes(xi * tau[..., None], 1, 2)], 2)
    return geo, cells


def _stretch_columns(problem: Problem, poses: np.ndarray) -> np.ndarray:
    """(N, m, n) columns of the cable stretch ``c_i (tau_i - mean tau_i)`` in the length
    rows of a log without load cells, with the least-squares tensions of the equilibrium
    at the estimated poses (statics.wrench)."""
    from cdpr_pin.statics import wrench

    tau, _ = wrench.least_squares_tensions(wrench.pose_terms(problem.robot, poses))
    rows, n = problem.rows, problem.data.n_cables
    use = problem.data.valid[:, rows.lengths]
    mean = np.sum(tau * use, axis=0) / np.maximum(np.sum(use, axis=0), 1)
    C = np.zeros((len(poses), rows.m, n))
    idx = np.arange(n)
    C[:, rows.lengths.start + idx, idx] = -(tau - mean)
    return C


def consider_columns(problem: Problem, poses: np.ndarray,
                     g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(N, m, p) unweighted consider columns and their prior sd's (p,) (module docstring)."""
    n = problem.data.n_cables
    C = _geometry_kinematic(problem, poses, g)
    sd = [np.full(6 * n, GEOMETRY_SD)]
    rows = problem.rows
    if problem.data.tensions is None:  # unmeasured stretch: tensions of the statics model
        C = np.concatenate([C, _stretch_columns(problem, poses)], axis=2)
        sd.append(np.full(n, STRETCH_SD))
    if rows.statics:
        geo, cells = _equilibrium_columns(problem, poses)
        C[:, rows.equilibrium] += geo
        full = np.zeros((*C.shape[:2], 2 * n))
        full[:, rows.equilibrium] = cells
        C = np.concatenate([C, full], axis=2)
        bias = 0.0 if problem.layout.has("tension_offsets") else LOAD_CELL_BIAS_SD  # estimated
        scale = 0.0 if problem.layout.has("tension_scales") else LOAD_CELL_SCALE_SD
        sd += [np.full(n, bias), np.full(n, scale)]
    return C, np.concatenate(sd)


def consider_covariance(lin: Linearization, C: np.ndarray, sd: np.ndarray) -> np.ndarray:
    """(G, G) ``K P K^T`` of the module docstring for columns ``C`` (N, m, p)."""
    Cw = np.nan_to_num(C * lin.w[..., None])
    AT = np.swapaxes(lin.A, 1, 2)
    Ct = Cw - lin.A @ (lin.H_inv @ (AT @ Cw))
    M = np.swapaxes(lin.B_reduced, 1, 2) @ Ct  # (N, q, p)
    G = lin.size
    S_gc = np.zeros((G + 1, C.shape[2]))
    np.add.at(S_gc, lin.columns, M)
    K = inverse_or_pinv(lin.S) @ S_gc[:G]
    out = (K * sd**2) @ K.T
    return 0.5 * (out + out.T)


def systematic_covariance(problem: Problem, lin: Linearization) -> np.ndarray:
    """(G, G) systematic covariance of the globals at the final linearization ``lin``."""
    C, sd = consider_columns(problem, lin.poses, lin.g)
    return consider_covariance(lin, C, sd)


def with_systematic(cov: Covariances, excess: np.ndarray) -> Covariances:
    """``cov`` with ``excess`` added to its reported covariance."""
    return replace(cov, reported=cov.reported + excess)
