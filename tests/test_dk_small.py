"""Batched small SPD solves and inverses (component-wise) against LAPACK."""

import numpy as np

from cdpr_pin.dk import small


def _gram(rng, N, k, cond=1.0):
    J = rng.normal(size=(N, k + 3, k)) * np.geomspace(1.0, cond, k)
    return np.swapaxes(J, 1, 2) @ J


def test_solve_and_inverse_match_lapack():
    rng = np.random.default_rng(0)
    for k in (3, 4, 6):
        for cond in (1.0, 1e4):
            A = _gram(rng, 50, k, cond)
            b = rng.normal(size=(50, k))
            x = small.solve(A, b)
            ref = np.linalg.solve(A, b[..., None])[..., 0]
            np.testing.assert_allclose(x, ref, rtol=1e-8 * cond**2, atol=1e-12)
            np.testing.assert_allclose(small.inverse(A), np.linalg.inv(A), rtol=1e-8 * cond**2,
                                       atol=1e-12)  # fmt: skip


def test_singular_samples_are_flagged_not_wrong():
    rng = np.random.default_rng(1)
    A = _gram(rng, 5, 4)
    A[2] = 0.0  # exactly singular sample
    b = rng.normal(size=(5, 4))
    x = small.solve(A, b)
    assert np.isnan(x[2]).all() and np.isfinite(np.delete(x, 2, 0)).all()
    inv = small.inverse(A)
    assert np.isinf(inv[2]).all() and np.isfinite(np.delete(inv, 2, 0)).all()
