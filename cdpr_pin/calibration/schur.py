"""Per-sample Schur elimination of the poses and the batched per-sample pose solver.

Unknowns: a pose zeta_k (6) per sample and the globals g (G). The rows of sample k depend
on zeta_k and g only, so with the weighted Jacobians A_k (m, 6), B_k (m, q) (compact, see
:mod:`.layout`) the normal equations are block-arrow and the poses are eliminated sample by
sample, by batched 6x6 factorizations (no sparse matrix, O(N) time and memory):

    H_k = A_k^T A_k,  X_k = H_k^-1 A_k^T B_k,  B~_k = B_k - A_k X_k   (poses profiled out)
    S = sum_k B~_k^T B~_k + P^T P,   b = sum_k B~_k^T r_k + P^T p       (reduced system)

with the prior rows p, P of :meth:`GlobalLayout.prior_rows`. The sums scatter each sample's
(q, q) block into the columns it touches (common globals and its segment's changes).

:func:`solve_poses` solves every pose for fixed globals (a direct kinematics with all
sensors): batched Levenberg-Marquardt per sample, stopped per sample on its Newton decrement
``b_k^T H_k^-1 b_k < tol`` (the expected decrease of its chi-square, reachable on real
data) or when no step decreases its cost. :func:`polish_poses` restarts samples that fell
into another direct-kinematics branch from their time neighbours.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from cdpr_pin.calibration import model
from cdpr_pin.calibration.model import Problem, sample_costs
from cdpr_pin.dk import small
from cdpr_pin.kinematics.spatial import wrap_angle

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from cdpr_pin.model.robot import Robot

MAX_STEP = (0.1, 0.25)  # [m, rad] largest pose change of one inner iteration
RETRACT_SD = 2e-4  # [m] length models tighter than this get the manifold retraction
TIKHONOV = 1e-12


@dataclass(frozen=True, eq=False)
class Linearization:
    """Weighted residuals and the eliminated normal equations at (poses, g)."""

    poses: np.ndarray  # (N, 6)
    g: np.ndarray  # (G,)
    r: np.ndarray  # (N, m) unweighted residuals
    w: np.ndarray  # (N, m) weights
    A: np.ndarray  # (N, m, 6) weighted
    H_inv: np.ndarray  # (N, 6, 6)
    X: np.ndarray  # (N, 6, q) H^-1 A^T B
    x_r: np.ndarray  # (N, 6) H^-1 A^T r: the Gauss-Newton pose step is -(x_r + X dg)
    B_reduced: np.ndarray  # (N, m, q) B~
    columns: np.ndarray  # (N, q)
    S: np.ndarray  # (G, G) reduced information (data + prior)
    grad: np.ndarray  # (G,) reduced gradient (data + prior)
    data_cost: float  # 0.5 sum (r w)^2
    prior: tuple  # (residuals, columns, weights, names) of the prior rows

    @property
    def prior_cost(self) -> float:
        return 0.5 * float(self.prior[0] @ self.prior[0])

    @property
    def cost(self) -> float:
        return self.data_cost + self.prior_cost

    @property
    def r_weighted(self) -> np.ndarray:
        return self.r * self.w

    @property
    def size(self) -> int:
        return len(self.g)

    def scores(self) -> np.ndarray:
        """(N, q) per-sample reduced scores ``B~_k^T r_w,k`` (compact columns)."""
        return np.einsum("kmi,km->ki", self.B_reduced, self.r_weighted)

    def pose_step(self, dg: np.ndarray) -> np.ndarray:
        """(N, 6) predicted pose change for a step ``dg`` of the globals."""
        ext = np.append(dg, 0.0)
        return -(self.x_r + np.einsum("kiq,kq->ki", self.X, ext[self.columns]))


def scatter_square(blocks: np.ndarray, columns: np.ndarray, size: int) -> np.ndarray:
    """sum_k blocks_k (q, q) scattered to (size, size) by columns (N, q); dummy column
    ``size`` dropped."""
    if blocks.shape[0] == 0:
        return np.zeros((size, size))
    q = columns.shape[1]
    if np.all(columns == columns[0]) and columns[0].max() < size:
        out = np.zeros((size, size))
        out[np.ix_(columns[0], columns[0])] = blocks.sum(0)
        return out
    side = size + 1
    idx = columns[:, :, None] * side + columns[:, None, :]
    flat = np.bincount(idx.ravel(), weights=blocks.reshape(-1, q * q).ravel(), minlength=side**2)
    return flat.reshape(side, side)[:size, :size]


def gram_sum(Bt: np.ndarray, columns: np.ndarray, size: int) -> np.ndarray:
    """``sum_k Bt_k^T Bt_k`` (Bt (N, m, q)) scattered to (size, size) by columns (N, q):
    one matrix product per run of samples with the same columns (a segment), instead of
    (N, q, q) blocks."""
    N, _, q = Bt.shape
    out = np.zeros((size + 1, size + 1))
    if N == 0:
        return out[:size, :size]
    change = np.flatnonzero(np.any(columns[1:] != columns[:-1], axis=1)) + 1
    for a, b in zip(np.r_[0, change], np.r_[change, N]):
        flat = Bt[a:b].reshape(-1, q)
        c = columns[a]
        out[np.ix_(c, c)] += flat.T @ flat
    return out[:size, :size]


def scatter_vector(vectors: np.ndarray, columns: np.ndarray, size: int) -> np.ndarray:
    """sum_k vectors_k (q,) scattered to (size,) by columns (N, q)."""
    flat = np.bincount(columns.ravel(), weights=vectors.ravel(), minlength=size + 1)
    return flat[:size]


#: fewest blocks for which the component-wise solves of :mod:`cdpr_pin.dk.small` beat
#: ``np.linalg`` (below, LAPACK per block is faster)
SPD_MIN_BLOCKS = 256


def batched_inverse(H: np.ndarray) -> np.ndarray:
    """Inverses of (N, k, k) symmetric matrices with a tiny Tikhonov term (masked samples)."""
    k = H.shape[-1]
    tr = np.trace(H, axis1=1, axis2=2)[:, None, None]
    M = H + (TIKHONOV * tr + TIKHONOV) * np.eye(k)
    if len(M) >= SPD_MIN_BLOCKS:
        inv = small.inverse(M)
        if np.isfinite(inv).all():
            return inv
    return np.linalg.inv(M)


def batched_solve(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x (N, k) with ``M_k x_k = b_k`` for (N, k, k) symmetric positive definite M."""
    if len(M) >= SPD_MIN_BLOCKS:
        x = small.solve(M, b)
        if np.isfinite(x).all():
            return x
    try:
        return np.linalg.solve(M, b[..., None])[..., 0]
    except np.linalg.LinAlgError:
        return (batched_inverse(M) @ b[..., None])[..., 0]


def finite(x: np.ndarray) -> np.ndarray:
    """``x`` with NaN/inf replaced by 0 (checked first: the common case has none)."""
    return x if np.isfinite(x).all() else np.nan_to_num(x, nan=0.0, posinf=0.0, neginf=0.0)


#: most samples per chunk of :func:`linearize` and of the pose-solve evaluations: bounds
#: their (chunk, m, q) temporaries (issue 12); N is split into equal chunks
CHUNK = 4096


def chunks(N: int) -> list[slice]:
    """At most :data:`CHUNK` consecutive samples each, of equal sizes, covering 0..N-1."""
    bounds = np.linspace(0, N, -(-N // CHUNK) + 1).astype(int) if N else np.zeros(1, int)
    return [slice(int(a), int(b)) for a, b in itertools.pairwise(bounds)]


def linearize(problem: Problem, poses: np.ndarray, g: np.ndarray,
              reuse: Linearization | None = None,
              known: PoseSolve | None = None) -> Linearization:  # fmt: skip
    """The reduced system at (poses, g) (module docstring), assembled over chunks of
    :data:`CHUNK` samples (memory O(N) for the stored per-sample blocks only). ``reuse``: a
    linearization of the same problem that is discarded: its per-sample arrays are
    overwritten (no fresh memory pages to fault in). ``known``: the pose solve that gave
    ``poses`` (all samples, at ``g``): its residuals and pose Jacobians are used, only the
    global Jacobian is evaluated (:meth:`Problem.global_jacobian`)."""
    poses = np.array(poses, dtype=float)
    N, m, G = len(poses), problem.m, problem.layout.size
    cols = problem.columns
    q = cols.shape[1]
    w = problem.weights()
    if reuse is not None and reuse.B_reduced.shape == (N, m, q):
        r, A, H_inv, X, x_r, Bt = reuse.r, reuse.A, reuse.H_inv, reuse.X, reuse.x_r, reuse.B_reduced
    else:
        r = np.empty((N, m))
        A, H_inv = np.empty((N, m, 6)), np.empty((N, 6, 6))
        X, x_r, Bt = np.empty((N, 6, q)), np.empty((N, 6)), np.empty((N, m, q))
    S, grad = np.zeros((G, G)), np.zeros(G)
    data_cost = 0.0
    for c in chunks(N):
        rows = np.arange(c.start, c.stop)
        if known is not None and known.r is not None and known.A is not None:
            r_c, A_c = known.r[c], known.A[c]
            B_c = problem.global_jacobian(poses[c], g, rows=rows)
        else:
            r_c, A_c, B_any = problem.evaluate(poses[c], g, rows=rows)
            B_c = np.asarray(B_any)  # (the global Jacobian is computed)
        r[c] = r_c
        rw = finite(r_c * w[c])
        Aw = A[c] = finite(A_c * w[c][..., None])
        Bw = finite(np.multiply(B_c, w[c][..., None], out=B_c))
        if not (model.COMPILED and _kernels().eliminate(Aw, Bw, rw, TIKHONOV, H_inv[c], X[c],
                                                        x_r[c], Bt[c])):  # fmt: skip
            AT = np.swapaxes(Aw, 1, 2)
            Hi = H_inv[c] = batched_inverse(AT @ Aw)
            Xc = np.matmul(Hi, AT @ Bw, out=X[c])  # into the stored arrays: no temporaries
            x_r[c] = (Hi @ (AT @ rw[..., None]))[..., 0]
            np.subtract(Bw, np.matmul(Aw, Xc, out=Bt[c]), out=Bt[c])
        Btc = Bt[c]
        S += gram_sum(Btc, cols[c], G)
        grad += scatter_vector(np.einsum("kmi,km->ki", Btc, rw), cols[c], G)
        data_cost += float(np.einsum("km,km->", rw, rw))
    prior = problem.layout.prior_rows(g)
    res, pcols, pw, _ = prior
    if len(res):
        np.add.at(S, (pcols, pcols), pw * pw)
        np.add.at(grad, pcols, pw * res)
    return Linearization(poses, np.array(g, dtype=float), r, w, A, H_inv, X, x_r, Bt, cols,
                         0.5 * (S + S.T), grad, 0.5 * data_cost, prior)  # fmt: skip


def profiled_cost(problem: Problem, poses: np.ndarray, g: np.ndarray) -> float:
    """Data cost at (poses, g) plus the prior cost of g."""
    _, c = sample_costs(problem, poses, g)
    res = problem.layout.prior_rows(g)[0]
    return float(np.sum(c)) + 0.5 * float(res @ res)


def _clip(step: np.ndarray) -> np.ndarray:
    lin = np.linalg.norm(step[:, :3], axis=1, keepdims=True)
    ang = np.linalg.norm(step[:, 3:], axis=1, keepdims=True)
    scale = np.minimum(1.0, np.minimum(MAX_STEP[0] / np.maximum(lin, 1e-300),
                                       MAX_STEP[1] / np.maximum(ang, 1e-300)))  # fmt: skip
    return step * scale


def stiff(sd: np.ndarray, problem: Problem) -> bool:
    """Whether the length model ``sd`` (m,) of ``problem``'s rows gets the retraction."""
    return bool(np.min(sd[problem.rows.lengths]) < RETRACT_SD)


@dataclass(frozen=True)
class PoseSolve:
    """Outcome of :func:`solve_poses`: poses (N, 6), per-sample costs and stop flags."""

    poses: np.ndarray
    costs: np.ndarray  # (N,) 0.5 chi-square of each sample
    stationary: np.ndarray  # (N,) bool: decrement below tol or no decreasing step
    iterations: int
    r: np.ndarray | None = None  # (N, m) unweighted residuals at ``poses`` (None: unknown)
    A: np.ndarray | None = None  # (N, m, 6) pose Jacobians there (unweighted)


def solve_poses(problem: Problem, g: np.ndarray, poses: ArrayLike,
                rows: ArrayLike | None = None, iterations: int = 30,
                tol: float | np.ndarray = 1e-9,
                retract: bool | np.ndarray | None = None) -> PoseSolve:  # fmt: skip
    """Per-sample damped Gauss-Newton of the poses for fixed globals (module docstring).

    With ``retract`` (default: when the length model is stiff, sd below
    :data:`RETRACT_SD`) every trial pose is also retracted onto its constant-length manifold
    (:meth:`Problem.retract`) and the better of the two kept (a bool, or one per pose). A
    sample stops when its
    Newton decrement is below ``tol`` (a float, or one per pose), or when its damping
    exceeds 1e6 (no step decreases its cost: stationary within the clipping). Each trial is
    evaluated once, with its pose Jacobian: an accepted trial needs no re-evaluation."""
    poses = np.array(poses, dtype=float)
    N = len(poses)
    idx = np.arange(problem.n_samples) if rows is None else np.asarray(rows)
    tol = np.broadcast_to(np.asarray(tol, dtype=float), (N,))
    if retract is None:
        retract = stiff(problem.sd, problem)
    retract = np.broadcast_to(np.asarray(retract, dtype=bool), (N,))
    lam = np.full(N, 1e-6)
    done = np.zeros(N, dtype=bool)
    w_all = problem.weights(idx)
    r_all, A_all = _residuals(problem, poses, g, idx)
    cost = _costs(r_all, w_all)
    it = 0
    for it in range(1, iterations + 1):  # noqa: B007 (the count is returned)
        todo = np.flatnonzero(~done)
        if not len(todo):
            break
        sub = idx[todo]
        w = w_all[todo]
        step, dec = _damped_steps(A_all, r_all, w_all, todo, lam)
        small = ~(dec >= tol[todo])  # NaN counts as done
        step = _clip(step)
        moved = np.flatnonzero(~small)
        ok = np.zeros(len(todo), dtype=bool)
        if len(moved):
            trial, r_t, A_t, c_t = _trial(problem, g, poses[todo[moved]] + step[moved],
                                          sub[moved], w[moved], retract[todo[moved]])  # fmt: skip
            good = np.isfinite(c_t) & (c_t <= cost[todo[moved]])
            ok[moved[good]] = True
            acc = todo[moved[good]]
            poses[acc], cost[acc] = trial[good], c_t[good]
            r_all[acc], A_all[acc] = r_t[good], A_t[good]
        acc = todo[ok]
        lam[acc] = np.maximum(lam[acc] / 5.0, 1e-12)
        bad = todo[~small & ~ok]
        lam[bad] = np.maximum(lam[bad], 1e-4) * 10.0
        done[todo[small]] = True
        done[todo[lam[todo] > 1e6]] = True  # no decrease possible: stationary
    out = canonical(problem.robot, poses)
    moved = np.flatnonzero(np.any(np.abs(out - poses) > 1e-12, axis=1))  # another branch
    if len(moved):
        r_all[moved], A_all[moved] = _residuals(problem, out[moved], g, idx[moved])
    return PoseSolve(out, cost, done, it, r_all, A_all)


def _kernels() -> Any:
    """:mod:`.kernels` (imported on first use: it imports numba)."""
    from cdpr_pin.calibration import kernels

    return kernels


def _damped_steps(A_all: np.ndarray, r_all: np.ndarray, w_all: np.ndarray, todo: np.ndarray,
                  lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Damped Gauss-Newton steps (len(todo), 6) of the samples ``todo`` and their Newton
    decrements (compiled: :func:`~.kernels.damped_steps`)."""
    if model.COMPILED:
        step, dec = np.empty((len(todo), 6)), np.empty(len(todo))
        if _kernels().damped_steps(A_all, r_all, w_all, todo, lam, TIKHONOV, step, dec):
            return step, dec
    every = len(todo) == len(A_all)  # (todo is sorted and unique)
    A, r, w = (A_all, r_all, w_all) if every else (A_all[todo], r_all[todo], w_all[todo])
    Aw, rw = finite(A * w[..., None]), finite(r * w)
    AT = np.swapaxes(Aw, 1, 2)
    damped = np.ascontiguousarray(AT @ Aw)  # H, damped in place below
    b = (AT @ rw[..., None])[..., 0]
    diag = damped.reshape(len(todo), 36)[:, ::7]  # a view of the diagonals
    D = diag.copy()
    tr = D.sum(1)[:, None]
    diag += lam[todo, None] * D + TIKHONOV * (tr + 1.0)
    step = -batched_solve(damped, b)
    return step, -np.einsum("ki,ki->k", b, step)


def _residuals(problem: Problem, poses: np.ndarray, g: np.ndarray,
               rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Unweighted residuals (k, m) and pose Jacobians (k, m, 6) of ``poses`` of ``rows``
    (chunks of :data:`CHUNK` poses: bounded temporaries)."""
    if len(poses) <= CHUNK:
        r, A, _ = problem.evaluate(poses, g, rows=rows, global_jacobian=False)
        return r, A
    parts = [
        problem.evaluate(poses[c], g, rows=rows[c], global_jacobian=False)
        for c in chunks(len(poses))
    ]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def _costs(r: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Per-sample costs ``0.5 |r w|^2`` (inf if NaN), as :func:`.model.sample_costs`."""
    z = r * w
    cost = 0.5 * np.einsum("km,km->k", z, z)
    return np.where(np.isfinite(cost), cost, np.inf)


def _trial(problem: Problem, g: np.ndarray, trial: np.ndarray, rows: np.ndarray,
           w: np.ndarray, retract: np.ndarray) -> tuple[np.ndarray, ...]:  # fmt: skip
    """Trial poses, their residuals, Jacobians and costs; where ``retract`` (per pose) the
    better of each trial and its retraction onto the constant-length manifold."""
    r, A = _residuals(problem, trial, g, rows)
    c = _costs(r, w)
    if retract.any():
        on = np.flatnonzero(retract)
        L = problem.rows.lengths
        proj = problem.retract(trial[on], g, rows[on], first=(r[on, L], A[on, L]))
        r_p, A_p = _residuals(problem, proj, g, rows[on])
        c_p = _costs(r_p, w[on])
        size_t = np.max(np.abs(r[on, L]), axis=1)
        size_p = np.max(np.abs(r_p[:, L]), axis=1)  # the retraction's own test (Newton)
        better = (size_p < np.where(np.isfinite(size_t), size_t, np.inf)) & (c_p < c[on])
        b = on[better]
        trial[b], r[b], A[b], c[b] = proj[better], r_p[better], A_p[better], c_p[better]
    return trial, r, A, c


def canonical(robot: Robot, poses: ArrayLike) -> np.ndarray:
    """Poses with their angles on the parametrization's principal branch (the same rotation:
    a pose solve may wander to ``eps + 2 pi`` or, in RPY, ``(roll + pi, pi - pitch, yaw + pi)``)."""
    poses = np.array(poses, dtype=float)
    eps = wrap_angle(poses[:, 3:])
    finite = np.all(np.isfinite(eps), axis=1)
    if finite.any():
        orient = robot.orientation
        eps[finite] = orient.from_matrix(orient.matrix(eps[finite]))
    poses[:, 3:] = eps
    return poses


def polish_poses(problem: Problem, g: np.ndarray, poses: ArrayLike,
                 costs: ArrayLike | None = None, sweeps: int = 3, iterations: int = 30,
                 jump: float = 5.0) -> tuple[np.ndarray, np.ndarray, int]:  # fmt: skip
    """Restart samples that jump away from both time neighbours (another direct-kinematics
    branch) from the neighbours' poses; keep the better. A jump is a pose change above
    ``jump`` x the median sample-to-sample change (per coordinate); samples of different
    runs are not neighbours. Returns (poses, costs, number of samples improved)."""
    poses = np.array(poses, dtype=float)
    run = problem.data.run
    if costs is None:
        costs = sample_costs(problem, poses, g)[1]
    costs = np.array(costs, dtype=float)
    improved = 0
    for _ in range(sweeps):
        changed = 0
        for shift in (1, -1):
            nb = np.roll(poses, shift, axis=0)
            same = run == np.roll(run, shift)
            if not same.any():
                continue
            step = np.abs(poses - nb)
            typical = np.median(step[same], axis=0) + 1e-9
            odd = np.flatnonzero(same & np.any(step > jump * typical, axis=1))
            if not len(odd):
                continue
            out = solve_poses(problem, g, nb[odd], odd, iterations)
            better = np.isfinite(out.costs) & (out.costs < costs[odd] - 1e-9 * (1 + costs[odd]))
            poses[odd[better]], costs[odd[better]] = out.poses[better], out.costs[better]
            changed += int(better.sum())
        improved += changed
        if not changed:
            break
    return poses, costs, improved
