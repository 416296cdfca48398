"""Tension distribution against independent solutions: enumeration of active sets (2-norm QP)
and of vertices (1-norm LP), SciPy's linprog for feasibility, linear solves for n = 6, and the
inverse geometrico-static problem for n = 3."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from any_robots import load
from scipy.optimize import linprog

from cdpr_pin import statics
from cdpr_pin.exceptions import ConfigurationError, SlackCableError
from cdpr_pin.statics import tensions as T
from cdpr_pin.statics import wrench

SPREAD = np.array([0.6, 0.5, 0.4, 0.2, 0.2, 0.3])


def problems(robot, rng, count):
    zetas = robot.home_pose + rng.uniform(-1, 1, (count, 6)) * SPREAD
    return zetas, T.structure_matrix(robot, zetas), T.applied_wrench(robot, zetas)


def brute_force_qp(A, w, lo, hi, ref):
    """min ||tau - ref|| s.t. A tau = w, lo <= tau <= hi by enumerating active sets of at most
    n - 6 bounds (the optimum is the projection of ref onto the face of its active set)."""
    n = A.shape[1]
    rows = [(i, lo[i]) for i in range(n)] + [(i, hi[i]) for i in range(n) if np.isfinite(hi[i])]
    best = None
    for size in range(n - 6 + 1):
        for S in itertools.combinations(rows, size):
            E = np.zeros((size, n))
            for k, (i, _) in enumerate(S):
                E[k, i] = 1.0
            M = np.vstack([A, E])
            b = np.concatenate([w, [v for _, v in S]])
            tau = ref + np.linalg.lstsq(M, b - M @ ref, rcond=None)[0]
            if np.linalg.norm(M @ tau - b) > 1e-8 or np.any(tau < lo - 1e-8):
                continue
            if np.any(tau > hi + 1e-8):
                continue
            if best is None or np.linalg.norm(tau - ref) < np.linalg.norm(best - ref):
                best = tau
    return best


def brute_force_lp(A, w, lo, hi):
    """min sum(tau) over the vertices: n - 6 tensions at a bound, the other six solved."""
    n = A.shape[1]
    best = None
    for S in itertools.combinations(range(n), n - 6):
        free = [i for i in range(n) if i not in S]
        for values in itertools.product(*[(lo[i], hi[i]) for i in S]):
            if not np.all(np.isfinite(values)):
                continue
            tau = np.zeros(n)
            tau[list(S)] = values
            rhs = w - A[:, list(S)] @ np.asarray(values)
            tau[free] = np.linalg.solve(A[:, free], rhs)
            if np.all(tau >= lo - 1e-8) and np.all(tau <= hi + 1e-8):
                if best is None or tau.sum() < best.sum():
                    best = tau
    return best


def lp_feasible(A, w, lo, hi) -> bool:
    bounds = list(zip(lo, [None if not np.isfinite(h) else h for h in hi]))
    return linprog(np.zeros(A.shape[1]), A_eq=A, b_eq=w, bounds=bounds).status == 0


def test_structure_matrix_is_the_transposed_length_jacobian(rng):
    """A = Xi_l^T, Xi_l from Pinocchio's anchor Jacobians (robot.jacobians); the distributed
    tensions zero the statics module's own residual."""
    robot = load("ipanema8")
    zetas, A, w = problems(robot, rng, 3)
    dist = T.distribute(A, w, 5.0, 720.0)
    for k, zeta in enumerate(zetas):
        np.testing.assert_allclose(A[k], robot.jacobians(zeta).xi_lengths.T, atol=1e-12)
    terms = wrench.pose_terms(robot, zetas)
    res = wrench.residual(terms, dist.tensions)
    assert np.abs(res[dist.ok]).max() < 1e-10


def test_min_norm_is_the_pseudo_inverse(rng):
    robot = load("ipanema8")
    _, A, w = problems(robot, rng, 5)
    tau, res = T.min_norm_tensions(A, w)
    assert np.all(res < 1e-9)
    for k in range(5):
        np.testing.assert_allclose(tau[k], np.linalg.lstsq(A[k], w[k], rcond=None)[0], atol=1e-9)


@pytest.mark.parametrize("reference", [None, 365.0])
def test_two_norm_equals_the_active_set_enumeration(rng, reference):
    robot = load("ipanema8")
    _, A, w = problems(robot, rng, 40)
    lo, hi = np.full(8, 5.0), np.full(8, 720.0)
    dist = T.distribute(A, w, lo, hi, reference=reference)
    ref = np.zeros(8) if reference is None else np.full(8, reference)
    assert 0 < dist.ok.sum() < len(A)  # both cases occur
    for k in range(len(A)):
        assert dist.ok[k] == lp_feasible(A[k], w[k], lo, hi)
        tau = dist.tensions[k]
        assert np.all(tau >= lo) and np.all(tau <= hi)
        if dist.ok[k]:
            assert dist.status[k] == "ok" and dist.residual[k] < 1e-10  # [N, N m]
            np.testing.assert_allclose(tau, brute_force_qp(A[k], w[k], lo, hi, ref), atol=1e-7)
        else:
            assert dist.status[k] == "infeasible" and dist.residual[k] > 1e-6


def test_one_norm_equals_the_vertex_enumeration(rng):
    robot = load("ipanema8")
    _, A, w = problems(robot, rng, 15)
    lo, hi = np.full(8, 5.0), np.full(8, 720.0)
    one = T.distribute(A, w, lo, hi, objective="1-norm")
    two = T.distribute(A, w, lo, hi)
    np.testing.assert_array_equal(one.ok, two.ok)
    for k in np.flatnonzero(one.ok):
        best = brute_force_lp(A[k], w[k], lo, hi)
        assert one.tensions[k].sum() == pytest.approx(best.sum(), rel=1e-9)
        assert one.residual[k] < 1e-10
        assert one.tensions[k].sum() <= two.tensions[k].sum() + 1e-7


def test_per_cable_bounds():
    robot = load("ipanema8")
    dist = T.tension_distribution(robot, robot.home_pose, tension_limits=(10.0, 720.0))
    assert dist.ok[0] and dist.tensions[0, 4] == pytest.approx(10.0)  # bottom cables at tau_min
    A, w = T.structure_matrix(robot, robot.home_pose), T.applied_wrench(robot, robot.home_pose)
    lo = np.full(8, 10.0)
    lo[4] = 50.0  # cable 5 pre-tensioned
    raised = T.distribute(A, w, lo, 720.0)
    assert raised.ok[0] and raised.tensions[0, 4] == pytest.approx(50.0)
    ref = brute_force_qp(A[0], w[0], lo, np.full(8, 720.0), np.zeros(8))
    np.testing.assert_allclose(raised.tensions[0], ref, atol=1e-7)
    hi = np.full(8, 720.0)
    hi[0] = 150.0  # below the 170.3 N that cable 1 needs with the others at 10 N: infeasible
    capped = T.distribute(A, w, 10.0, hi)
    assert not capped.ok[0] and not lp_feasible(A[0], w[0], np.full(8, 10.0), hi)


def test_six_cables_have_unique_tensions(rng):
    robot = load("robocrane6")
    _, A, w = problems(robot, rng, 10)
    dist = T.distribute(A, w, 0.0, np.inf)
    for k in range(10):
        tau = np.linalg.solve(A[k], w[k])
        assert dist.ok[k] == bool(np.all(tau >= 0.0))
        if dist.ok[k]:
            np.testing.assert_allclose(dist.tensions[k], tau, rtol=1e-10)


def test_three_cables_at_and_off_an_equilibrium():
    robot = load("grab3")
    eq = statics.inverse_geometrico_static(robot, robot.home_pose[:3], guess=robot.home_pose)
    dist = T.tension_distribution(robot, eq.zeta)
    assert dist.ok[0] and dist.rank[0] == 3
    np.testing.assert_allclose(dist.tensions[0], eq.tensions, rtol=1e-9)
    off = T.tension_distribution(robot, eq.zeta + np.array([0, 0, 0, 0.2, 0, 0]))
    assert not off.ok[0] and off.status[0] == "no equilibrium" and off.residual[0] > 1.0
    assert np.all(off.tensions[0] >= 1.0)  # bounded least squares stays within the limits


def test_singular_geometry_is_flagged():
    robot = load("robocrane6")
    A = T.structure_matrix(robot, robot.home_pose)
    A[0, 0, 0] = np.nan
    dist = T.distribute(A, T.applied_wrench(robot, robot.home_pose))
    assert not dist.ok[0] and dist.status[0] == "singular" and np.isnan(dist.tensions).all()


@pytest.mark.parametrize(
    "kwargs",
    [
        {"tau_min": -1.0},
        {"tau_min": 10.0, "tau_max": 5.0},
        {"tau_min": np.nan},
        {"objective": "inf-norm"},
    ],
)
def test_bad_input(kwargs):
    robot = load("robocrane6")
    A, w = T.structure_matrix(robot, robot.home_pose), T.applied_wrench(robot, robot.home_pose)
    with pytest.raises(ConfigurationError):
        T.distribute(A, w, **kwargs)
    with pytest.raises(ConfigurationError):
        T.distribute(A[0, :5], w)


def test_pose_equilibrium():
    robot = load("ipanema8")
    eq = T.pose_equilibrium(robot, robot.home_pose, tension_limits=(10.0, 720.0))
    assert eq.converged and eq.stable and eq.feasible and eq.residual < 1e-10
    np.testing.assert_allclose(eq.tensions[:4], 170.32, atol=0.01)  # the top cables
    np.testing.assert_allclose(eq.tensions[4:], 10.0, atol=1e-9)
    heavy = T.pose_equilibrium(robot, robot.home_pose, external_wrench=[0, 0, -20000, 0, 0, 0])
    assert heavy.converged and heavy.over_limit and not heavy.feasible
    with pytest.raises(SlackCableError):
        T.pose_equilibrium(
            robot, robot.home_pose, tension_limits=(600.0, 720.0), raise_on_failure=True
        )
