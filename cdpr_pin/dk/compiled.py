"""Optional compiled (numba) single solve of the control-loop case: lengths and/or swivel with
imposed roll/pitch (unknowns x, y, z, yaw), with or without bounds, no time budget.

The same steps as :func:`cdpr_pin.dk.iteration.iterate` (Gauss-Newton, the noise-relative
stopping rule of :func:`~cdpr_pin.dk.iteration.converged_step`, trust region,
Levenberg-Marquardt after a failed step, bounds, divergence and damping limits), then the
numbers the checks of :func:`cdpr_pin.dk.assess.finish` need (final residual,
eigen-decomposition of ``J^T J``, ``std``, standardized residuals, the root probe's
curvature). The decisions and the result stay in :func:`~cdpr_pin.dk.assess.finish`, so both
paths give the same answers (tests/test_dk_compiled.py compares them; the pure-Python path is
the reference and serves every other case, and every case without numba).

Why compiled: the Python loop costs ~4 us per kernel evaluation plus ~1 us per numpy call; a
warm-started solve with its checks needs four evaluations and ~20 numpy calls (~85 us), the
compiled part ~5 us, the rest is the Python of the measurement update and the result
(benchmarks/results/dk_speed.md).

:data:`cdpr_pin.dk.solver.COMPILED` switches it (default: on when numba is installed and the
environment variable ``CDPR_PIN_NUMBA`` is not ``0``); this module is imported on first use.
"""

from __future__ import annotations

import math

import numpy as np

from cdpr_pin.dk.options import SolverOptions
from cdpr_pin.dk.problem import RPY_NAMES, DKProblem
from cdpr_pin.exceptions import SingularPoseError
from cdpr_pin.kinematics.compiled import jit, tilt_rows, yaw_rows_into

__all__ = ["Precomputed", "applicable", "solve"]

_SQRT3 = math.sqrt(3.0)
_EMPTY = np.zeros(0)
_NO_BOUNDS = np.zeros((0, 3))
# status codes of _solve
_CONVERGED, _NOT_SOLVABLE, _DIVERGING, _EXHAUSTED, _MAX_IT, _SINGULAR_GUESS, _BOUND = range(7)


@jit
def _linear_solve(A, b, negate):
    """``(x, ok)`` of ``A x = b`` (k <= 6, Gaussian elimination with partial pivoting as LAPACK
    gesv); not ok at a zero pivot or a non-finite solution."""
    k = b.shape[0]
    U = A.copy()
    y = b.copy()
    for c in range(k):
        p = c
        for r in range(c + 1, k):
            if abs(U[r, c]) > abs(U[p, c]):
                p = r
        if U[p, c] == 0.0:
            return y, False
        if p != c:
            for j in range(k):
                U[c, j], U[p, j] = U[p, j], U[c, j]
            y[c], y[p] = y[p], y[c]
        for r in range(c + 1, k):
            f = U[r, c] / U[c, c]
            for j in range(c + 1, k):
                U[r, j] -= f * U[c, j]
            y[r] -= f * y[c]
    for c in range(k - 1, -1, -1):
        s = y[c]
        for j in range(c + 1, k):
            s -= U[c, j] * y[j]
        y[c] = s / U[c, c]
    if not np.all(np.isfinite(y)):
        return y, False
    return (-y if negate else y), True


@jit
def _clip(dx, max_p, max_a):
    """:func:`cdpr_pin.dk.iteration._clip` (position = first 3 unknowns) and whether it
    scaled."""
    dp = math.sqrt(dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2])
    da = math.sqrt(np.sum(dx[3:] ** 2))
    scale = min(1.0, max_p / dp if dp > 0 else 1.0, max_a / da if da > 0 else 1.0)
    return (dx * scale, True) if scale < 1.0 else (dx, False)


@jit
def _converged(dec2, cost, step, prev, tolerance, step_tol, square):
    """:func:`cdpr_pin.dk.iteration.converged_step`."""
    tol2 = tolerance * tolerance
    if dec2 <= tol2 and (2.0 * cost > tol2 or step <= step_tol):
        return True
    if step > 1e-4 or step > 0.1 * prev:
        return False
    if step * step * (step / (prev * prev)) > step_tol:
        return False
    if dec2 <= tol2:
        return True
    if not square:
        return False
    q = step / prev
    return (q / (1.0 - q)) ** 2 * dec2 <= tol2


@jit
def _gram(M):
    """``(A, g, cost)``: ``J^T J``, ``J^T r`` and ``1/2 r^T r`` of ``M = [J | r]`` (loops: a
    BLAS call costs more than the arithmetic at this size)."""
    m, k = M.shape[0], M.shape[1] - 1
    A, g, cost = np.zeros((k, k)), np.zeros(k), 0.0
    for i in range(m):
        r = M[i, k]
        cost += r * r
        for a in range(k):
            g[a] += M[i, a] * r
            for b in range(a + 1):
                A[a, b] += M[i, a] * M[i, b]
    for a in range(k):
        for b in range(a):
            A[b, a] = A[a, b]
    return A, g, 0.5 * cost


@jit
def _eigh(A):
    """Eigenvalues (ascending) and eigenvectors (columns) of a small symmetric matrix by cyclic
    Jacobi rotations (high relative accuracy; a LAPACK call costs more at k <= 6)."""
    k = A.shape[0]
    a, V = A.copy(), np.eye(k)
    scale = 0.0
    for i in range(k):
        scale += a[i, i] * a[i, i]
    for _ in range(60):
        off = 0.0
        for p in range(k - 1):
            for q in range(p + 1, k):
                off += a[p, q] * a[p, q]
        if off <= 1e-36 * scale or off == 0.0:
            break
        for p in range(k - 1):
            for q in range(p + 1, k):
                apq = a[p, q]
                if apq == 0.0:
                    continue
                theta = (a[q, q] - a[p, p]) / (2.0 * apq)
                if abs(theta) > 1e150:
                    t = 0.5 / theta
                else:
                    t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                    t = -t if theta < 0.0 else t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for r in range(k):  # A P
                    arp, arq = a[r, p], a[r, q]
                    a[r, p], a[r, q] = c * arp - s * arq, s * arp + c * arq
                for r in range(k):  # P^T (A P)
                    apr, aqr = a[p, r], a[q, r]
                    a[p, r], a[q, r] = c * apr - s * aqr, s * apr + c * aqr
                for r in range(k):
                    vrp, vrq = V[r, p], V[r, q]
                    V[r, p], V[r, q] = c * vrp - s * vrq, s * vrp + c * vrq
    lam = np.empty(k)
    for i in range(k):
        lam[i] = a[i, i]
    order = np.argsort(lam)
    return lam[order], V[:, order]


@jit
def _step(M, A, g, square):
    """Undamped Gauss-Newton step, its ``||J dx||^2`` and whether it exists."""
    if square:
        dx, ok = _linear_solve(M[:, :-1].copy(), M[:, -1].copy(), True)
        return dx, np.sum(M[:, -1] ** 2), ok
    dx, ok = _linear_solve(A, g, True)
    return dx, (-np.sum(dx * g) if ok else np.inf), ok


@jit
def _into_bounds(x, step, bounds):
    """:func:`cdpr_pin.dk.iteration._into_bounds` (``bounds`` (nb, 3): index, low, high) and
    whether it cut the step (then a copy)."""
    cut = False
    for b in range(bounds.shape[0]):
        i, lo, hi = int(bounds[b, 0]), bounds[b, 1], bounds[b, 2]
        target = x[i] + step[i]
        if not lo <= target <= hi:
            if not cut:
                step = step.copy()
            cut = True
            step[i] = min(max(target, lo), hi) - x[i]
    return step, cut


@jit
def _solve(x0, T, meas_l, meas_s, use_l, use_s, m, params, bounds):
    """The loop of :func:`cdpr_pin.dk.iteration.iterate` without time budget.

    ``params``: max_iterations, tolerance, step_tol, max_step (2), divergence radius;
    ``bounds`` (nb, 3): index, low, high. Returns ``(x, M, dx, iterations, code)``.
    """
    max_it, tolerance, step_tol = int(params[0]), params[1], params[2]
    max_p, max_a, diverged = params[3], params[4], params[5]
    min_step = min(max_p, max_a)
    k = x0.shape[0]
    square = m == k
    x = x0.copy()
    M = np.empty((m, k + 1))
    trial_M = np.empty((m, k + 1))
    if not yaw_rows_into(x, T, meas_l, meas_s, use_l, use_s, M):
        return x, M, x, 0, _SINGULAR_GUESS
    A, g, cost = _gram(M)
    lam, prev, it, pressed = 0.0, np.inf, 0, 0
    for it in range(1, max_it + 1):
        dx, dec2, solvable = _step(M, A, g, square)
        size = np.max(np.abs(dx))
        if solvable and _converged(dec2, cost, size, prev, tolerance, step_tol, square):
            return x + dx, M, dx, it, _CONVERGED
        is_dx = False
        if lam > 0.0 or not solvable:
            lam = max(lam, 1e-9)
            dA = np.diag(A) + 1e-12 * max(np.max(np.diag(A)), 1e-300)
            step, ok = _linear_solve(A + lam * np.diag(dA), -g, False)
            if not ok:
                return x, M, x, it, _NOT_SOLVABLE
            step = _clip(step, max_p, max_a)[0]
        elif np.max(np.abs(dx)) * _SQRT3 <= min_step:
            step, is_dx = dx, True
        else:
            step, clipped = _clip(dx, max_p, max_a)
            is_dx = not clipped
        if bounds.shape[0] > 0:
            step, cut = _into_bounds(x, step, bounds)
            pressed = pressed + 1 if cut else 0
            if pressed > 2 or np.max(np.abs(step)) == 0.0:  # the solution lies beyond
                return x, M, x, it, _BOUND
            is_dx = is_dx and not cut
        trial_x = x + step
        regular = yaw_rows_into(trial_x, T, meas_l, meas_s, use_l, use_s, trial_M)
        if regular:
            tA, tg, tcost = _gram(trial_M)
        if regular and tcost <= cost * (1.0 + 1e-12) + 1e-300:
            prev = np.max(np.abs(dx)) if lam == 0.0 and is_dx else np.inf
            x, A, g, cost = trial_x, tA, tg, tcost
            M, trial_M = trial_M, M
            lam = 0.0 if lam < 1e-7 else lam / 10.0
            if math.sqrt(np.sum((x[:3] - x0[:3]) ** 2)) > diverged:
                return x, M, x, it, _DIVERGING
        else:
            lam = lam * 10.0 if lam > 0.0 else 1e-6
            if lam > 1e16:
                if solvable and dec2 <= 1e-4:
                    return x + dx, M, dx, it, _CONVERGED
                return x, M, x, it, _EXHAUSTED
    return x, M, x, it, _MAX_IT


@jit
def _numerics(x, M, dx, converged, T, meas_l, meas_s, use_l, use_s, max_p, max_a):
    """The numbers of :func:`cdpr_pin.dk.assess.finish`: final weighted residual ``r_w + J_w
    dx``, eigenvalues (ascending, clipped at 0) of ``J^T J``, ``std``, the standardized
    residuals and the root probe ``(s_min, curvature, delta)`` (curvature nan when the probe
    point is singular)."""
    m, k = M.shape[0], M.shape[1] - 1
    rw = np.empty(m)
    for i in range(m):
        rw[i] = M[i, k]
        if converged:
            for c in range(k):
                rw[i] += M[i, c] * dx[c]
    lam, V = _eigh(_gram(M)[0])
    lam = np.maximum(lam, 0.0)
    for c in range(k):  # sign convention of assess.weakest_sign: largest entry positive
        if V[np.argmax(np.abs(V[:, c])), c] < 0.0:
            V[:, c] = -V[:, c]
    inv = np.empty(k)
    for c in range(k):
        inv[c] = 1.0 / lam[c] if lam[c] > lam[k - 1] * 1e-24 else np.inf
    std = np.zeros(k)
    for i in range(k):
        for c in range(k):
            std[i] += V[i, c] * V[i, c] * inv[c]
    std = np.sqrt(std)
    z = np.zeros(m)
    for i in range(m):  # standardized residuals: 1 - h_ii = 1 - sum_c (J_i . V_c)^2 / lam_c
        one_minus_h = 1.0
        for c in range(k):
            if lam[c] > 0.0:
                jv = 0.0
                for b in range(k):
                    jv += M[i, b] * V[b, c]
                one_minus_h -= jv * jv / lam[c]
        if one_minus_h > 1e-10:
            z[i] = rw[i] / math.sqrt(one_minus_h)
    s = math.sqrt(lam[0])
    v = V[:, 0].copy()
    dp = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    da = abs(v[3])
    delta = min(max_p / dp if dp > 0 else np.inf, max_a / da if da > 0 else np.inf)
    eps = 0.1 * delta
    M1 = np.empty((m, k + 1))
    curvature = np.nan
    if yaw_rows_into(x + eps * v, T, meas_l, meas_s, use_l, use_s, M1):
        acc = 0.0
        for i in range(m):
            jv, jv1 = 0.0, 0.0
            for b in range(k):
                jv += M[i, b] * v[b]
                jv1 += M1[i, b] * v[b]
            acc += jv * (jv1 - jv)
        curvature = acc / (s * eps)
    return rw, lam, std, z, s, curvature, delta


@jit
def _run(start, params, bounds, C, meas_l, meas_s, out, M_out):
    """:func:`_solve` then :func:`_numerics` in one call, packed into ``out``: ``[x (k), dx
    (k), iterations, code, s_min, curvature, delta, chi2, worst channel, lam (k), singular
    values (k, descending), std (k), r_w (m), z (m)]``, and the last ``[J_w | r_w]`` into
    ``M_out`` (m, k + 1).
    ``start``: the k = 4 unknowns, roll, pitch; ``params``: those of :func:`_solve`, then
    use_l, use_s and m; ``bounds`` (nb, 3): those of :func:`_solve`."""
    k = 4
    use_l, use_s, m = params[6] > 0.0, params[7] > 0.0, int(params[8])
    T = tilt_rows(C, start[k], start[k + 1])
    x0 = start[:k].copy()
    x, M, dx, it, code = _solve(x0, T, meas_l, meas_s, use_l, use_s, m, params, bounds)
    out[:] = np.nan
    M_out[:] = M
    out[:k], out[2 * k], out[2 * k + 1] = x, it, code
    if code == _SINGULAR_GUESS:
        return
    out[k : 2 * k] = dx
    converged = code == _CONVERGED
    rw, lam, std, z, s, curvature, delta = _numerics(
        x, M, dx, converged, T, meas_l, meas_s, use_l, use_s, params[3], params[4]
    )
    out[2 * k + 2], out[2 * k + 3], out[2 * k + 4] = s, curvature, delta
    out[2 * k + 5], out[2 * k + 6] = np.sum(rw * rw), np.argmax(np.abs(z))
    j = 2 * k + 7
    out[j : j + k], out[j + k : j + 2 * k] = lam, np.sqrt(lam[::-1])
    out[j + 2 * k : j + 3 * k] = std
    out[j + 3 * k : j + 3 * k + m], out[j + 3 * k + m :] = rw, z


class Precomputed:
    """What :func:`cdpr_pin.dk.assess.finish` takes from the compiled solve: ``lam`` (a list,
    ascending), arrays ``sv`` (singular values, descending), ``std``, ``rw``, ``z``; floats
    ``s_min``, ``curvature``, ``delta``, ``chi2``; ``worst`` (int, channel of largest ``|z|``)."""

    __slots__ = ("chi2", "curvature", "delta", "lam", "rw", "s_min", "std", "sv", "worst", "z")
    chi2: float
    curvature: float
    delta: float
    lam: list[float]
    rw: np.ndarray
    s_min: float
    std: np.ndarray
    sv: np.ndarray
    worst: int
    z: np.ndarray


def applicable(problem: DKProblem, opts: SolverOptions) -> bool:
    """Whether the compiled solve serves this problem (module doc)."""
    return problem.fixed == "roll_pitch" and opts.time_budget is None


_PARAMS: dict = {}  # id(opts) -> (opts, params): kept alive, so the id is not reused


def _params(opts: SolverOptions, problem: DKProblem) -> np.ndarray:
    """The option numbers of :func:`_solve`, then use_l, use_s, m (read-only array, cached per
    options object and sensor set)."""
    key = (id(opts), problem.lengths is not None, problem.swivel is not None)
    hit = _PARAMS.get(key)
    if hit is not None and hit[0] is opts:
        return hit[1]
    if len(_PARAMS) > 64:  # one-shot calls with options build a new object each
        _PARAMS.clear()
    diverged = 3.0 * opts.max_offset[0] if opts.max_offset is not None else math.inf
    params = np.array([opts.max_iterations, opts.tolerance, opts.step_tol, *opts.max_step,
                       diverged, key[1], key[2], problem.n_measurements], dtype=float)  # fmt: skip
    params.flags.writeable = False
    _PARAMS[key] = (opts, params)
    return params


def solve(
    problem: DKProblem, x0: list, opts: SolverOptions, bounds: list | tuple | None = None
) -> tuple:
    """``(out, pre)``: :func:`~cdpr_pin.dk.iteration.iterate`'s output tuple and the
    :class:`Precomputed` numbers for :func:`~cdpr_pin.dk.assess.finish`; ``bounds``
    (index triples) override ``opts.bounds`` as in ``iterate``."""
    if bounds is None:
        bounds = opts.bound_triples(problem.unknowns) if opts.bound_index else ()
    bound_array = np.array(bounds, dtype=float).reshape(-1, 3) if bounds else _NO_BOUNDS
    use_l, use_s = problem.lengths is not None, problem.swivel is not None
    m, k = problem.n_measurements, 4
    assert problem.roll_pitch is not None  # applicable(): roll/pitch imposed
    start = np.array([*x0, *problem.roll_pitch.tolist()])
    meas_l = problem.lengths if use_l else _EMPTY
    meas_s = problem.swivel if use_s else _EMPTY
    # outputs filled by _run (an array returned by compiled code costs ~0.7 us of boxing)
    packed, M = np.empty(7 + 5 * k + 2 * m), np.empty((m, k + 1))
    _run(start, _params(opts, problem), bound_array, problem.tilt_array, meas_l, meas_s, packed,
         M)  # fmt: skip
    head = packed[: 3 * k + 7].tolist()
    code = int(head[2 * k + 1])
    if code == _SINGULAR_GUESS:
        raise SingularPoseError(f"the guess is a singular pose of the cable geometry: {x0}")
    x, converged = head[:k], code == _CONVERGED
    pre = Precomputed()
    pre.s_min, pre.curvature, pre.delta, pre.chi2, worst = head[2 * k + 2 : 2 * k + 7]
    pre.worst = int(worst)
    j = 2 * k + 7
    pre.lam, pre.sv = head[j : j + k], packed[j + k : j + 2 * k]
    pre.std = packed[j + 2 * k : j + 3 * k]
    pre.rw, pre.z = packed[j + 3 * k : j + 3 * k + m], packed[j + 3 * k + m :]
    status = None if converged else _status(code, x, x0, opts, problem, bounds)
    dx = head[k : 2 * k] if converged else None
    return (x, M, None, dx, int(head[2 * k]), converged, status), pre


def _status(code: int, x: list, x0: list, opts: SolverOptions, problem, bounds) -> str:
    """The reason strings of :func:`~cdpr_pin.dk.iteration.iterate`."""
    if code == _BOUND:
        names = [problem.unknowns[i] for i, _, _ in bounds]
        return f"stopped at a bound ({', '.join(RPY_NAMES[n] for n in names)})"
    if code == _NOT_SOLVABLE:
        return "linear system not solvable (singular Jacobian)"
    if code == _DIVERGING:
        return f"diverging: iterate {math.dist(x[:3], x0[:3]):.3g} m from the guess"
    if code == _EXHAUSTED:
        return "damping exhausted: no descent direction (singular or flat problem)"
    return f"no convergence in {opts.max_iterations} iterations"
