"""Systematic uncertainty of the globals from geometry errors that no resampling can see.

A pulley point or an anchor off by a millimetre biases every sample of a static-hold log
the same way (the holds are few and the error is common to all of them), so neither the
misfit scale nor the jackknife over holds sees it: on simulated IRMA4U holds with 1 mm
pulley errors the reported sd was 3-9 times smaller than the l0 error. Here the pulley
and anchor positions are *consider* parameters: with the information matrix ``S_aug`` of
the globals augmented by their first-order columns (:mod:`.model`,
``Problem._geometry_columns``) and a prior ``sd`` each, the covariance of the globals as if
they were estimated jointly is ``(S_aug^-1)_gg``; its excess over ``S^-1``

.. math:: C_{sys} = (S_{aug}^{-1})_{gg} - S^{-1}

is added to the reported covariance. The estimate itself is unchanged (estimating 24
geometry corrections from 8 holds converges slowly and does not make l0 better).
"""

from __future__ import annotations

import copy
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.layout import Block
from cdpr_pin.calibration.noise import inverse_or_pinv
from cdpr_pin.calibration.schur import linearize

if TYPE_CHECKING:
    from cdpr_pin.calibration.model import Problem
    from cdpr_pin.calibration.uncertainty import Covariances

#: [m] prior sd of the pulley points (world) and anchors (platform) of a robot as built
HOLD_GEOMETRY_SD = 1.5e-3
CONSIDERED = ("pulleys", "anchors")


def geometry_covariance(problem: Problem, poses: np.ndarray, g: np.ndarray,
                        sd: float = HOLD_GEOMETRY_SD) -> np.ndarray:  # fmt: skip
    """(G, G) excess covariance of the globals ``g`` of ``problem`` from pulley and anchor
    errors of prior ``sd`` [m] (module docstring); zeros when all are estimated already."""
    lay = problem.layout
    n = lay.n_cables
    extra = tuple(Block(name, 3 * n, (np.zeros(3 * n), np.full(3 * n, sd)))
                  for name in CONSIDERED if not lay.has(name))  # fmt: skip
    if not extra:
        return np.zeros((lay.size, lay.size))
    aug = replace(lay, blocks=lay.blocks + extra)
    pr = copy.copy(problem)
    pr.layout, pr.columns = aug, aug.columns(problem.data.segment)
    values = lay.unpack(g)
    values.update({b.name: np.zeros(b.size) for b in extra})
    old, new = lay.slices(), aug.slices()
    index = np.concatenate([np.arange(new[k].start, new[k].stop) for k in old])
    order = np.concatenate([np.arange(old[k].start, old[k].stop) for k in old])
    lin_aug = linearize(pr, poses, aug.pack(values))
    lin = linearize(problem, poses, g)
    sub = inverse_or_pinv(lin_aug.S)[np.ix_(index, index)]
    out = np.zeros((lay.size, lay.size))
    out[np.ix_(order, order)] = sub
    excess = out - inverse_or_pinv(lin.S)
    return 0.5 * (excess + excess.T)


def with_systematic(cov: Covariances, excess: np.ndarray) -> Covariances:
    """``cov`` with ``excess`` added to its reported covariance (diagonal kept >= 0)."""
    reported = cov.reported + excess
    d = np.diag(reported).copy()
    bad = d < np.diag(cov.reported)
    if np.any(bad):  # numerical noise of the difference: keep the statistical part there
        idx = np.flatnonzero(bad)
        reported[idx, idx] = np.diag(cov.reported)[idx]
    return replace(cov, reported=reported)
