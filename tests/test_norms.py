"""Tests of cdpr_pin.sensitivity.norms.norm_inf_2 (thesis Ch. 4, Eqs. 4.38-4.45)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.sensitivity.norms import MAX_COLUMNS, norm_inf_2, sign_vertices


def brute_force(M):
    """Enumerate all 2^m vertices independently of the implementation."""
    m = M.shape[1]
    return max(np.linalg.norm(M @ np.array(s)) for s in itertools.product((-1.0, 1.0), repeat=m))


matrices = st.tuples(st.integers(1, 4), st.integers(1, 7)).flatmap(
    lambda shape: arrays(np.float64, shape, elements=st.floats(-10, 10, width=64))
)


@settings(max_examples=80, deadline=None)
@given(M=matrices)
def test_matches_full_vertex_enumeration(M):
    value, s = norm_inf_2(M, return_vertex=True)
    assert isinstance(value, float)
    assert s.shape == (M.shape[1],) and set(np.unique(s)) <= {-1.0, 1.0}
    assert value == pytest.approx(brute_force(M), rel=1e-12, abs=1e-12)
    assert np.linalg.norm(M @ s) == pytest.approx(value, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("shape", [(2, 3), (3, 5), (1, 6), (4, 2), (6, 4)])
def test_dense_sampling_of_cube_never_exceeds(shape):
    rng = np.random.default_rng(sum(shape))
    M = rng.standard_normal(shape)
    value, s = norm_inf_2(M, return_vertex=True)
    x = rng.uniform(-1.0, 1.0, size=(200_000, shape[1]))
    # Also points on the faces and the vertices themselves.
    faces = rng.uniform(-1.0, 1.0, size=(50_000, shape[1]))
    faces[np.arange(50_000), rng.integers(0, shape[1], 50_000)] = rng.choice([-1.0, 1.0], 50_000)
    corners = rng.choice([-1.0, 1.0], size=(5_000, shape[1]))
    points = np.vstack([x, faces, corners])
    sampled = np.linalg.norm(points @ M.T, axis=1)
    assert sampled.max() <= value * (1 + 1e-12)
    assert np.linalg.norm(M @ s) == pytest.approx(value, rel=1e-13)
    assert sampled.max() >= 0.9 * value  # the sampling is dense enough to come close


@pytest.mark.parametrize("row", [[3.0, -4.0, 0.5], [-1.0], [0.0, 0.0, 2.0, -2.0]])
def test_row_vector_is_one_norm(row):
    value, s = norm_inf_2(np.array([row]), return_vertex=True)
    assert value == pytest.approx(np.abs(row).sum())
    assert float(np.dot(row, s)) == pytest.approx(value)


@pytest.mark.parametrize("m", [1, 2, 3, 5, 8, 12])
def test_identity_and_orthogonal(m):
    assert norm_inf_2(np.eye(m)) == pytest.approx(np.sqrt(m))
    Q, _ = np.linalg.qr(np.random.default_rng(m).standard_normal((m, m)))
    assert norm_inf_2(Q) == pytest.approx(np.sqrt(m), rel=1e-12)


def test_diagonal_gives_frobenius_norm():
    d = np.array([3.0, -1.0, 0.5, 2.0, 0.0])
    assert norm_inf_2(np.diag(d)) == pytest.approx(np.linalg.norm(d))
    assert norm_inf_2(np.diag(d)[:3]) == pytest.approx(np.linalg.norm(d[:3]))


def test_batch_equals_loop():
    rng = np.random.default_rng(0)
    for k, m in [(1, 5), (2, 4), (3, 6), (4, 3)]:
        batch = rng.standard_normal((3, 7, k, m))
        values, vertices = norm_inf_2(batch, return_vertex=True)
        assert values.shape == (3, 7) and vertices.shape == (3, 7, m)
        for idx in np.ndindex(3, 7):
            v = norm_inf_2(batch[idx])
            assert values[idx] == v
            assert np.linalg.norm(batch[idx] @ vertices[idx]) == pytest.approx(v, rel=1e-13)
        np.testing.assert_array_equal(norm_inf_2(batch), values)


def test_empty_batch():
    values, vertices = norm_inf_2(np.zeros((0, 2, 4)), return_vertex=True)
    assert values.shape == (0,) and vertices.shape == (0, 4)


def test_spectral_norm_bounds():
    rng = np.random.default_rng(1)
    for _ in range(300):
        k, m = rng.integers(1, 6), rng.integers(1, 9)
        M = rng.standard_normal((k, m)) * rng.uniform(0.01, 100)
        spectral = np.linalg.norm(M, 2)
        value = norm_inf_2(M)
        assert spectral * (1 - 1e-12) <= value <= np.sqrt(m) * spectral * (1 + 1e-12)


def test_m_twelve_and_sign_matrix_cache():
    M = np.random.default_rng(2).standard_normal((3, 12))
    assert norm_inf_2(M) == pytest.approx(brute_force(M), rel=1e-12)
    S = sign_vertices(12)
    assert S.shape == (12, 2048) and not S.flags.writeable
    assert sign_vertices(12) is S
    assert np.all(S[0] == 1.0)
    assert len({tuple(col) for col in S.T}) == 2048


def test_large_batch_chunking():
    rng = np.random.default_rng(3)
    batch = rng.standard_normal((700, 4, 14))  # several chunks of the vertex product
    values = norm_inf_2(batch)
    for i in (0, 350, 699):
        assert values[i] == norm_inf_2(batch[i])


@pytest.mark.parametrize(
    "bad",
    [
        np.array([[1.0, np.nan]]),
        np.array([[np.inf, 1.0], [0.0, 1.0]]),
        np.ones(3),
        np.ones((2, 0)),
        np.ones((0, 3)),
        np.ones((2, MAX_COLUMNS + 1)),
        np.ones((2, 2), dtype=complex),
        np.array([["a", "b"]]),
        np.ones((2, 2), dtype=bool),
    ],
)
def test_bad_input(bad):
    with pytest.raises(ConfigurationError):
        norm_inf_2(bad)


def test_np_hard_message():
    with pytest.raises(ConfigurationError, match="NP-hard"):
        norm_inf_2(np.ones((1, 21)))
    with pytest.raises(ConfigurationError):
        sign_vertices(0)
