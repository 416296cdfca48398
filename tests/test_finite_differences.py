"""Tests of cdpr_pin.calibration.finite_differences (thesis Appendix A, Eq. A.9)."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from cdpr_pin.calibration.finite_differences import (
    backward_coefficients,
    backward_coefficients_exact,
    backward_derivative,
    backward_difference_matrix,
    vandermonde_coefficients,
)
from cdpr_pin.exceptions import ConfigurationError

KNOWN = {
    1: [1, -1],
    2: [Fraction(3, 2), -2, Fraction(1, 2)],
    3: [Fraction(11, 6), -3, Fraction(3, 2), Fraction(-1, 3)],
    4: [Fraction(25, 12), -4, 3, Fraction(-4, 3), Fraction(1, 4)],
}


@pytest.mark.parametrize("order", sorted(KNOWN))
def test_known_stencils(order):
    expected = [Fraction(c) for c in KNOWN[order]]
    assert list(backward_coefficients_exact(order)) == expected
    assert list(vandermonde_coefficients(order)) == expected
    c = backward_coefficients(order)
    assert c.shape == (order + 1,)
    np.testing.assert_allclose(c, [float(v) for v in expected], rtol=0, atol=1e-15)


@pytest.mark.parametrize("order", range(1, 16))
def test_closed_form_matches_vandermonde_solution(order):
    assert backward_coefficients_exact(order) == vandermonde_coefficients(order)


@pytest.mark.parametrize("order", range(1, 9))
def test_moment_conditions(order):
    c = backward_coefficients_exact(order)
    for p in range(order + 1):
        moment = sum(cj * Fraction(-j) ** p for j, cj in enumerate(c))
        assert moment == (1 if p == 1 else 0)


@settings(max_examples=40, deadline=None)
@given(
    order=st.integers(1, 6),
    data=st.data(),
    dt=st.floats(0.05, 2.0),
    t0=st.floats(-3.0, 3.0),
)
def test_exact_on_polynomials(order, data, dt, t0):
    degree = data.draw(st.integers(0, order))
    size = degree + 1
    coeffs = np.array(data.draw(st.lists(st.floats(-2, 2), min_size=size, max_size=size)))
    poly = np.polynomial.Polynomial(coeffs)
    t = t0 + dt * np.arange(order + 6)
    d = backward_derivative(poly(t), dt, order)
    expected = poly.deriv()(t[order:])
    scale = 1.0 + np.max(np.abs(poly(t))) / dt
    np.testing.assert_allclose(d, expected, rtol=0, atol=1e-9 * scale * 2**order)


@pytest.mark.parametrize("order", range(1, 8))
def test_convergence_order_on_sine(order):
    errors = []
    for h in (0.1, 0.05):
        t = np.arange(0.0, 4.0 + 1e-12, h)
        d = backward_derivative(np.sin(t), h, order)
        errors.append(np.max(np.abs(d - np.cos(t[order:]))))
    ratio = errors[0] / errors[1]
    assert abs(np.log2(ratio) - order) < 0.15, ratio


@pytest.mark.parametrize("order", [1, 2, 3, 5])
def test_sparse_matrix_equals_vectorized(order):
    rng = np.random.default_rng(order)
    n, dt = 23, 0.37
    D = backward_difference_matrix(n, dt, order)
    assert sp.issparse(D) and D.format == "csr"
    assert D.shape == (n - order, n)
    assert D.nnz == (n - order) * (order + 1)
    f = rng.standard_normal((n, 3, 2))
    expected = backward_derivative(f, dt, order)
    np.testing.assert_allclose(D @ f.reshape(n, -1), expected.reshape(n - order, -1), atol=1e-12)
    np.testing.assert_allclose(D @ f[:, 0, 0], expected[:, 0, 0], atol=1e-12)


def test_shapes_and_minimal_samples():
    f = np.arange(4.0)
    assert backward_derivative(f, 1.0, 3).shape == (1,)
    np.testing.assert_allclose(backward_derivative(f, 0.5, 3), [2.0])
    assert backward_derivative(np.zeros((10, 4, 5)), 0.1, 2).shape == (8, 4, 5)
    assert backward_difference_matrix(4, 1.0, 3).shape == (1, 4)


@pytest.mark.parametrize("order", [0, -1, 1.0, 2.5, True, "2", None])
def test_bad_order(order):
    with pytest.raises(ConfigurationError):
        backward_coefficients(order)
    with pytest.raises(ConfigurationError):
        backward_derivative(np.zeros(10), 0.1, order)
    with pytest.raises(ConfigurationError):
        backward_difference_matrix(10, 0.1, order)


@pytest.mark.parametrize("dt", [0.0, -0.1, np.nan, np.inf, "x", None])
def test_bad_dt(dt):
    with pytest.raises(ConfigurationError):
        backward_derivative(np.zeros(10), dt, 2)
    with pytest.raises(ConfigurationError):
        backward_difference_matrix(10, dt, 2)


def test_not_enough_samples_and_bad_input():
    with pytest.raises(ConfigurationError):
        backward_derivative(np.zeros(3), 0.1, 3)
    with pytest.raises(ConfigurationError):
        backward_difference_matrix(3, 0.1, 3)
    with pytest.raises(ConfigurationError):
        backward_difference_matrix(10.0, 0.1, 3)
    with pytest.raises(ConfigurationError):
        backward_derivative(np.float64(1.0), 0.1, 1)
    with pytest.raises(ConfigurationError):
        backward_derivative(np.array(["a", "b", "c"]), 0.1, 1)
    with pytest.raises(ConfigurationError):
        backward_derivative(np.array([True, False, True]), 0.1, 1)
