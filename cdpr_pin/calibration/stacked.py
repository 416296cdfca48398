"""The pose solves of several candidate globals of one problem as one batched solve.

A multi-start (the guess refines a few candidate globals in lockstep, :func:`.varpro.solve_many`)
asks at every iteration for :func:`~cdpr_pin.calibration.schur.solve_poses` of each candidate.
The poses of different candidates are independent, so when every estimated global enters the
residuals as a reading offset (``l0``, segment changes, ``compliance``, ``length_scale``: the
length terms; ``sigma0``: the swivel readings; ``lag``: the inclinometer and yaw readings at
the shifted time) the candidates' globals are folded into K copies of the readings and one
batched solve serves them all: one set of array calls instead of K (the cost of a small
problem is the number of calls, not the arithmetic). Other globals (mount, geometry, COG)
enter the model itself: the candidates are then solved one after the other.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from cdpr_pin.calibration.layout import GlobalLayout
from cdpr_pin.calibration.measurement import ShiftedSignal
from cdpr_pin.calibration.model import Problem
from cdpr_pin.calibration.schur import PoseSolve, solve_poses, stiff

#: blocks that enter the residuals as offsets of the readings (module docstring)
FOLDABLE = frozenset({"l0", "sigma0", "compliance", "length_scale", "lag"})

#: one pose-solve request: (candidate slot, globals (G,), start poses (N, 6), tolerance)
Request = tuple[int, np.ndarray, np.ndarray, float]


class _Stack(Problem):
    """K copies of a problem's rows with the candidates' globals folded into the readings;
    each copy keeps its own row weights (its problem's noise model)."""

    row_weights: np.ndarray  # (K N, m)

    def weights(self, rows: np.ndarray | None = None) -> np.ndarray:
        return self.row_weights if rows is None else self.row_weights[rows]


def _same_model(a: Problem, b: Problem) -> bool:
    """Same data, globals and sensor geometry (the noise model may differ)."""
    return (a.data is b.data and a.layout is b.layout and a.lag0 == b.lag0
            and np.array_equal(a.R0, b.R0) and a.robot is b.robot)  # fmt: skip


class PoseBatch:
    """Pose solves of candidate globals, one slot per problem of ``problems`` (copies of one
    problem, possibly with different noise models; module docstring)."""

    def __init__(self, problems: Sequence[Problem]) -> None:
        self.problems = list(problems)
        first = self.problems[0]
        names = {b.name for b in first.layout.blocks}
        self.folds = (len(self.problems) > 1 and names <= FOLDABLE
                      and all(_same_model(first, p) for p in self.problems))  # fmt: skip
        self._stack = self._stacked() if self.folds else None

    def _stacked(self) -> _Stack:
        pr, K = self.problems[0], len(self.problems)
        data, N = pr.data, pr.n_samples
        tile = lambda a: None if a is None else np.concatenate([a] * K)  # noqa: E731
        run = np.concatenate([np.asarray(data.run) + k * (int(np.max(data.run)) + 1)
                              for k in range(K)])  # fmt: skip
        tiled = replace(
            data, t=np.arange(N * K, dtype=float), segment=np.zeros(N * K, dtype=int), run=run,
            swivel=np.concatenate([data.swivel] * K).astype(float),
            length_changes=np.zeros((N * K, data.n_cables)), roll_pitch=tile(data.roll_pitch),
            yaw=tile(data.yaw), tensions=tile(data.tensions),
            valid=np.concatenate([data.valid] * K), length_source="l", segment_dl=None,
        )  # fmt: skip
        held = GlobalLayout((), data.n_cables, held={"l0": np.zeros(data.n_cables)})
        out = _Stack(pr.robot, tiled, held, pr.sd, tau_ref=pr.tau_ref)
        out.R0 = pr.R0
        out.dtau = np.zeros_like(out.dtau)  # the stretch is folded into the length terms
        out.row_weights = np.concatenate([p.weights() for p in self.problems])
        self._retract = np.repeat([stiff(p.sd, p) for p in self.problems], N)
        return out

    def solve(self, requests: Sequence[Request], iterations: int) -> list[PoseSolve]:
        """One :class:`PoseSolve` per request, as ``solve_poses(problems[k], g, poses, ...)``."""
        st, N = self._stack, self.problems[0].n_samples
        if st is None or len(requests) == 1:
            return [solve_poses(self.problems[k], g, p, iterations=iterations, tol=tol)
                    for k, g, p, tol in requests]  # fmt: skip
        self._fold(st, requests)
        rows = np.concatenate([k * N + np.arange(N) for k, *_ in requests])
        poses = np.concatenate([p for _, _, p, _ in requests])
        tols = np.repeat([tol for *_, tol in requests], N)
        out = solve_poses(st, np.zeros(0), poses, rows=rows, iterations=iterations, tol=tols,
                          retract=self._retract[rows])  # fmt: skip
        parts = []
        for j in range(len(requests)):
            sl = slice(j * N, (j + 1) * N)
            known = (None, None) if out.r is None or out.A is None else (out.r[sl], out.A[sl])
            parts.append(PoseSolve(out.poses[sl], out.costs[sl], out.stationary[sl],
                                   out.iterations, *known))  # fmt: skip
        return parts

    def _fold(self, st: _Stack, requests: Sequence[Request]) -> None:
        """Write each request's globals into its copy of the readings of ``st``."""
        pr = self.problems[0]
        N = pr.n_samples
        incl, ysig = pr.incl, pr.yaw_signal
        rp = None if incl is None or st.incl is None else st.incl.values.copy()
        yaw = None if ysig is None or st.yaw_signal is None else st.yaw_signal.values.copy()
        for k, g, _, _ in requests:
            values = pr.layout.unpack(g)
            sl = slice(k * N, (k + 1) * N)
            st.dl[sl] = pr.length_terms(values, slice(None))
            sigma0 = values.get("sigma0", 0.0)
            st.data.swivel[sl] = pr.data.swivel + sigma0
            lag = pr.lag0 + (float(values["lag"][0]) if "lag" in values else 0.0)
            if rp is not None and incl is not None:
                rp[sl] = incl.at(lag)[0]
            if yaw is not None and ysig is not None:
                yaw[sl] = ysig.at(lag)[0]
        zeros = np.zeros(len(st.data.t), dtype=np.int64)
        if rp is not None:
            st.incl = ShiftedSignal(st.data.t, rp, zeros)
        if yaw is not None:
            st.yaw_signal = ShiftedSignal(st.data.t, yaw, zeros)
