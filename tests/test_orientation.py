"""Tests of cdpr_pin.kinematics.orientation: R, H (Eq. 2.26), dH (Eq. 2.55), H_dot (Eq. 2.54)."""

import numpy as np
import pinocchio as pin
import pytest
from fd import directional, jacobian
from hypothesis import given, settings
from hypothesis import strategies as st

from cdpr_pin.exceptions import CdprError, ParametrizationError
from cdpr_pin.kinematics import orientation as ori

NAMES = ori.names()
Rx, Ry, Rz = ori.elementary_x, ori.elementary_y, ori.elementary_z

# R as a product of elementary rotations, written independently of the closed forms.
COMPOSITIONS = {
    "rpy": lambda e: Rz(e[2]) @ Ry(e[1]) @ Rx(e[0]),
    "tilt_torsion": lambda e: Rz(e[0]) @ Ry(e[1]) @ Rz(e[2] - e[0]),
    "tait_bryan": lambda e: Rx(e[0]) @ Ry(e[1]) @ Rz(e[2]),
    "euler_zyz": lambda e: Rz(e[0]) @ Ry(e[1]) @ Rz(e[2]),
}
# Middle angle of the principal branch, kept 0.2 rad away from the singularities.
MIDDLE = {
    "rpy": (-np.pi / 2 + 0.2, np.pi / 2 - 0.2),
    "tait_bryan": (-np.pi / 2 + 0.2, np.pi / 2 - 0.2),
    "tilt_torsion": (0.2, np.pi - 0.2),
    "euler_zyz": (0.2, np.pi - 0.2),
}


def sample(name, n, seed=0):
    """(n, 3) angles in the principal branch of ``from_matrix``, away from singularities."""
    rng = np.random.default_rng(seed)
    eps = rng.uniform(-np.pi + 0.1, np.pi - 0.1, (n, 3))
    eps[:, 1] = rng.uniform(*MIDDLE[name], n)
    return eps


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


@pytest.fixture(params=NAMES)
def name(request):
    return request.param


def test_elementary_rotations_match_pinocchio_exp3():
    for f, axis in ((Rx, 0), (Ry, 1), (Rz, 2)):
        for a in (-2.0, 0.3, 1.2):
            assert np.allclose(f(a), pin.exp3(a * np.eye(3)[axis]), atol=1e-14)
        assert f(np.zeros((2, 5))).shape == (2, 5, 3, 3)


def test_skew():
    rng = np.random.default_rng(1)
    v, w = rng.normal(size=(2, 3))
    assert np.allclose(ori.skew(v) @ w, np.cross(v, w))
    assert np.allclose(ori.skew(v), pin.skew(v))
    V = rng.normal(size=(2, 4, 3))
    assert np.allclose(ori.skew(V)[1, 2], ori.skew(V[1, 2]))


def test_matrix_is_rotation_and_composition(name):
    p = ori.get(name)
    for e in sample(name, 50):
        R = p.matrix(e)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-14)
        assert np.isclose(np.linalg.det(R), 1.0, atol=1e-14)
        assert np.allclose(R, COMPOSITIONS[name](e), atol=1e-14)


def test_H_matches_finite_differences_of_R(name):
    """skew(H eps_dot) = R_dot R^T (WORLD angular velocity), central differences."""
    p, rng = ori.get(name), np.random.default_rng(2)
    for e in sample(name, 30, seed=3):
        ed = rng.normal(size=3)
        R = p.matrix(e)
        Omega = directional(p.matrix, e, ed) @ R.T
        assert np.allclose(Omega, -Omega.T, atol=1e-8)
        assert np.allclose(Omega, ori.skew(p.H(e) @ ed), atol=1e-7)


def test_dH_and_H_dot_match_finite_differences(name):
    p, rng = ori.get(name), np.random.default_rng(4)
    for e in sample(name, 30, seed=5):
        dH = p.dH(e)
        assert np.allclose(dH, np.moveaxis(jacobian(p.H, e), -1, 0), atol=1e-7)
        ed = rng.normal(size=3)
        Hd = p.H_dot(e, ed)
        assert np.allclose(Hd, np.einsum("k,kij->ij", ed, dH), atol=1e-14)  # Eq. 2.54
        assert np.allclose(Hd, directional(p.H, e, ed), atol=1e-7)


def test_determinant_and_singularity(name):
    p = ori.get(name)
    eps = sample(name, 20, seed=6)
    wide = np.random.default_rng(15).uniform(-4.0, 4.0, (500, 3))
    for tol in (0.1, 0.5):  # closed-form det H agrees with the numerical determinant
        assert np.array_equal(p.is_singular(wide, tol), np.abs(np.linalg.det(p.H(wide))) < tol)
    assert not p.is_singular(eps).any()
    sing = eps.copy()
    sing[:, 1] = np.pi / 2 if name in ("rpy", "tait_bryan") else 0.0
    assert p.is_singular(sing).all()
    assert np.allclose(np.linalg.det(p.H(sing)), 0.0, atol=1e-12)
    assert p.is_singular(sing[0]) and not p.is_singular(eps[0])


def test_tilt_torsion_closed_forms_eq_2_26_and_2_55():
    p = ori.get("tilt_torsion")
    for phi, theta, sigma in sample("tilt_torsion", 20, seed=7):
        cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
        H = np.array(
            [[-cf * st, -sf, cf * st],
             [-sf * st, cf, sf * st],
             [1 - ct, 0, ct]]
        )  # fmt: skip
        dH_dphi = np.array(
            [[sf * st, -cf, -sf * st],
             [-cf * st, -sf, cf * st],
             [0, 0, 0]]
        )  # fmt: skip
        dH_dtheta = np.array(
            [[-cf * ct, 0, cf * ct],
             [-sf * ct, 0, sf * ct],
             [st, 0, -st]]
        )  # fmt: skip
        e = np.array([phi, theta, sigma])
        assert np.allclose(p.H(e), H, atol=1e-15)
        dH = p.dH(e)
        assert np.allclose(dH[0], dH_dphi, atol=1e-15)
        assert np.allclose(dH[1], dH_dtheta, atol=1e-15)
        assert np.array_equal(dH[2], np.zeros((3, 3)))
        R = Rz(phi) @ Ry(theta) @ Rz(sigma - phi)
        assert np.allclose(p.matrix(e), R, atol=1e-14)


def test_rpy_matches_pinocchio():
    p = ori.get("rpy")
    rng = np.random.default_rng(8)
    for e in sample("rpy", 50, seed=9):
        R = pin.rpy.rpyToMatrix(e)
        assert np.allclose(p.matrix(e), R, atol=1e-14)
        assert np.allclose(p.H(e), pin.rpy.computeRpyJacobian(e, pin.WORLD), atol=1e-14)
        assert np.allclose(p.from_matrix(R), pin.rpy.matrixToRpy(R), atol=1e-12)
        ed = rng.normal(size=3)
        Hd = pin.rpy.computeRpyJacobianTimeDerivative(e, ed, pin.WORLD)
        assert np.allclose(p.H_dot(e, ed), Hd, atol=1e-14)


def test_from_matrix_round_trip_in_branch(name):
    p = ori.get(name)
    eps = sample(name, 200, seed=10)
    back = p.from_matrix(p.matrix(eps))
    assert np.allclose(wrap(back - eps), 0.0, atol=1e-10)
    for e in eps[:20]:
        assert np.allclose(wrap(p.from_matrix(p.matrix(e)) - e), 0.0, atol=1e-10)


def test_from_matrix_other_branch_gives_same_rotation(name):
    """Angles outside the principal branch come back as an equivalent representation."""
    p = ori.get(name)
    eps = np.random.default_rng(11).uniform(-7.0, 7.0, (200, 3))
    R = p.matrix(eps)
    back = p.from_matrix(R)
    assert np.allclose(p.matrix(back), R, atol=1e-12)
    lo, hi = (-np.pi / 2, np.pi / 2) if name in ("rpy", "tait_bryan") else (0.0, np.pi)
    assert np.all((back[:, 1] >= lo) & (back[:, 1] <= hi))
    assert np.all(np.abs(back) <= np.pi + 1e-12)


@pytest.mark.parametrize("offset", [0.0, 1e-13, 1e-9, 1e-6])
def test_from_matrix_at_and_near_singularity(name, offset):
    p = ori.get(name)
    mid = np.pi / 2 if name in ("rpy", "tait_bryan") else 0.0
    for sign in (1.0, -1.0):
        e = np.array([0.4, mid + sign * offset, -1.1])
        R = p.matrix(e)
        back = p.from_matrix(R)
        assert np.allclose(p.matrix(back), R, atol=1e-11)
        assert np.allclose(p.from_matrix(R[None])[0], back, atol=1e-12)
        if offset < ori.BRANCH_TOL:
            assert abs(back[0]) < 1e-12  # documented choice: eps_0 = 0 at the singularity


@settings(max_examples=200, deadline=None, derandomize=True)
@given(
    st.sampled_from(NAMES),
    st.lists(
        st.one_of(st.floats(-10, 10), st.sampled_from([0.0, np.pi / 2, -np.pi / 2, np.pi])),
        min_size=3,
        max_size=3,
    ),
)
def test_from_matrix_reproduces_any_rotation(name, eps):
    p = ori.get(name)
    R = p.matrix(eps)
    assert np.allclose(p.matrix(p.from_matrix(R)), R, atol=1e-10)


@pytest.mark.parametrize("shape", [(5,), (2, 4)])
def test_vectorized_shapes_match_per_pose(name, shape):
    p = ori.get(name)
    n = int(np.prod(shape))
    eps = sample(name, n, seed=12).reshape(*shape, 3)
    ed = np.random.default_rng(13).normal(size=(*shape, 3))
    R, H, dH, Hd = p.matrix(eps), p.H(eps), p.dH(eps), p.H_dot(eps, ed)
    back, sing = p.from_matrix(R), p.is_singular(eps)
    assert R.shape == H.shape == Hd.shape == (*shape, 3, 3)
    assert dH.shape == (*shape, 3, 3, 3) and back.shape == (*shape, 3) and sing.shape == shape
    for idx in np.ndindex(*shape):
        e = eps[idx]
        assert np.allclose(R[idx], p.matrix(e), atol=1e-15)
        assert np.allclose(H[idx], p.H(e), atol=1e-15)
        assert np.allclose(dH[idx], p.dH(e), atol=1e-15)
        assert np.allclose(Hd[idx], p.H_dot(e, ed[idx]), atol=1e-14)
        assert np.allclose(back[idx], p.from_matrix(p.matrix(e)), atol=1e-14)
        assert sing[idx] == p.is_singular(e)
    ed0 = ed.reshape(-1, 3)[0]  # a single eps_dot broadcast against all poses
    assert np.allclose(p.H_dot(eps, ed0), np.einsum("k,...kij->...ij", ed0, dH), atol=1e-14)


def test_inputs_are_not_modified(name):
    p = ori.get(name)
    eps = sample(name, 1, seed=14)
    keep = eps.copy()
    p.matrix(eps), p.H(eps), p.dH(eps), p.from_matrix(p.matrix(eps))
    assert np.array_equal(eps, keep)


def test_registry_names_and_aliases():
    assert set(NAMES) == {"rpy", "tilt_torsion", "tait_bryan", "euler_zyz"}
    for alias, target in [
        ("RPY", "rpy"),
        ("TILT_TORSION", "tilt_torsion"),
        ("EULER_ZYZ", "euler_zyz"),
        ("TAYT_BRYAN", "tait_bryan"),
        ("Tait_Bryan", "tait_bryan"),
        (" rpy ", "rpy"),
    ]:
        assert ori.get(alias) is ori.get(target)
        assert ori.get(alias).name == target
    p = ori.get("rpy")
    assert ori.get(p) is p
    assert isinstance(p, ori.Parametrization)


def test_unknown_name_raises():
    assert issubclass(ParametrizationError, CdprError)
    with pytest.raises(ParametrizationError) as info:
        ori.get("quaternion")
    for n in NAMES:
        assert n in str(info.value)
    with pytest.raises(ParametrizationError):
        ori.get(3)


def test_bad_inputs_raise():
    p = ori.get("rpy")
    for bad in ([1.0, 2.0], np.zeros((4, 2)), 1.0, "abc"):
        with pytest.raises(ParametrizationError):
            p.matrix(bad)
    with pytest.raises(ParametrizationError):
        p.from_matrix(np.eye(2))
    with pytest.raises(ParametrizationError):
        p.H_dot(np.zeros(3), np.zeros(2))


@pytest.mark.parametrize("name", ori.names())
def test_matrix_and_H_equal_separate_calls(name):
    par = ori.get(name)
    eps = np.random.default_rng(7).uniform(-1.0, 1.0, (4, 3))
    for e in (eps, eps[0]):
        R, H = par.matrix_and_H(e)
        np.testing.assert_allclose(R, par.matrix(e), atol=0)
        np.testing.assert_allclose(H, par.H(e), atol=0)
