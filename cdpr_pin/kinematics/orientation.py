"""Orientation parametrizations R(eps) of the platform by three angles eps.

Each parametrization gives R(eps), the matrix H(eps) of thesis Eq. 2.26 mapping angle rates to
the angular velocity in WORLD coordinates, omega = H(eps) eps_dot with skew(omega) = R_dot R^T,
its partial derivatives dH/deps_k (Eq. 2.55) and H_dot = sum_k dH/deps_k eps_dot_k (Eq. 2.54).

    name            R                                  eps                  H singular at
    rpy             Rz(psi) Ry(theta) Rx(phi)          (phi, theta, psi)    cos(theta) = 0
    tilt_torsion    Rz(phi) Ry(theta) Rz(sigma - phi)  (phi, theta, sigma)  sin(theta) = 0
    tait_bryan      Rx(e1) Ry(e2) Rz(e3)               (e1, e2, e3)         cos(e2) = 0
    euler_zyz       Rz(e1) Ry(e2) Rz(e3)               (e1, e2, e3)         sin(e2) = 0

Note on the thesis: Eq. 2.1 prints the rotation matrix as roll-pitch-yaw, but the H of Eq. 2.26
and its derivatives (Eq. 2.55) belong to the tilt-and-torsion angles
R = Rz(phi) Ry(theta) Rz(sigma - phi).  They are implemented here as ``tilt_torsion``; ``rpy``
has its own H, identical to ``pinocchio.rpy.computeRpyJacobian(eps, pinocchio.WORLD)``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from functools import reduce
from types import SimpleNamespace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import ParametrizationError
from cdpr_pin.kinematics.spatial import rpy_entries, skew

__all__ = ["RPY", "EulerZYZ", "Parametrization", "TaitBryan", "TiltTorsion", "block_D", "convert",
           "convert_pose", "elementary_x", "elementary_y", "elementary_z", "from_rpy", "get",
           "names", "skew", "to_rpy"]  # fmt: skip

#: from_matrix: below this |cos| (Tait-Bryan) or |sin| (Euler) of the middle angle, eps_0 := 0.
BRANCH_TOL = 1e-12

_M = SimpleNamespace(cos=math.cos, sin=math.sin, atan2=math.atan2, hypot=math.hypot,
                     where=lambda c, a, b: a if c else b)  # fmt: skip
_N = SimpleNamespace(cos=np.cos, sin=np.sin, atan2=np.arctan2, hypot=np.hypot, where=np.where)


def _as_array(x: Any, tail: tuple, what: str) -> np.ndarray:
    """Float array of shape (..., *tail), else ParametrizationError."""
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParametrizationError(f"{what} must be numeric, got {x!r}") from exc
    if a.ndim < len(tail) or a.shape[a.ndim - len(tail) :] != tail:
        raise ParametrizationError(f"{what} must have trailing shape {tail}, got {a.shape}")
    return a


def _assemble(lead: Any, rows: Any, shape: tuple) -> np.ndarray:
    """Nested lists of floats (lead None) or of arrays of shape lead -> array (*lead, *shape)."""
    if lead is None:
        return np.array(rows, dtype=float)
    out = np.empty(shape + lead)  # entry-major: contiguous writes, then one transposed copy
    for idx in np.ndindex(*shape):
        out[idx] = reduce(list.__getitem__, idx, rows)
    return np.ascontiguousarray(out.reshape(math.prod(shape), -1).T).reshape(lead + shape)


def _elementary(axis: int) -> Any:
    i, j = (axis + 1) % 3, (axis + 2) % 3  # rotation plane

    def rot(angle: ArrayLike) -> np.ndarray:
        a = np.asarray(angle, dtype=float)
        out = np.tile(np.eye(3), (*a.shape, 1, 1))
        out[..., i, i] = out[..., j, j] = np.cos(a)
        out[..., j, i] = s = np.sin(a)
        out[..., i, j] = -s
        return out

    rot.__doc__ = f"Rotation about {'xyz'[axis]} by ``angle`` (shape (...)) -> (..., 3, 3)."
    return rot


elementary_x, elementary_y, elementary_z = _elementary(0), _elementary(1), _elementary(2)
_Z3 = [[0.0] * 3 for _ in range(3)]


class Parametrization(ABC):
    """Three-angle orientation parametrization R(eps) with omega_world = H(eps) eps_dot.

    Vectorized: eps of shape (3,) (scalar fast path) or (..., 3); outputs keep the shape (...).
    Closed forms come from hooks taking cosines ``c`` and sines ``s`` of the angles (floats or
    arrays); ``_inv`` takes the entries of R and a math (scalar) or numpy back end.

    Attributes
    ----------
    name : str
        Registry name (see :func:`get`).
    """

    name: str = ""
    _shift = False  # trig of (eps0, eps1, eps2 - eps0) instead of eps (tilt-and-torsion)

    def _trig(self, eps: ArrayLike) -> tuple[Any, ...]:
        eps = _as_array(eps, (3,), "eps")
        if eps.ndim == 1:
            a, b, c = eps.tolist()
            c = c - a if self._shift else c
            cos, sin = math.cos, math.sin
            return None, (cos(a), cos(b), cos(c)), (sin(a), sin(b), sin(c))
        t = np.array(np.moveaxis(eps, -1, 0), order="C")  # contiguous copy, angles first
        if self._shift:
            t[2] -= t[0]
        return eps.shape[:-1], np.cos(t), np.sin(t)

    @abstractmethod
    def _R(self, c: Any, s: Any) -> Any: ...
    @abstractmethod
    def _H(self, c: Any, s: Any) -> Any: ...
    @abstractmethod
    def _dH(self, c: Any, s: Any) -> Any: ...
    @abstractmethod
    def _det(self, c: Any, s: Any) -> Any: ...
    @abstractmethod
    def _inv(self, r: Any, m: Any) -> Any: ...

    def matrix(self, eps: ArrayLike) -> np.ndarray:
        """Rotation matrix R(eps), shape (..., 3, 3)."""
        lead, c, s = self._trig(eps)
        return _assemble(lead, self._R(c, s), (3, 3))

    def H(self, eps: ArrayLike) -> np.ndarray:
        """H(eps) with omega_world = H eps_dot (Eq. 2.26 for tilt-and-torsion), (..., 3, 3)."""
        lead, c, s = self._trig(eps)
        return _assemble(lead, self._H(c, s), (3, 3))

    def matrix_and_H(self, eps: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """``(matrix(eps), H(eps))`` from one evaluation of the sines and cosines."""
        lead, c, s = self._trig(eps)
        return _assemble(lead, self._R(c, s), (3, 3)), _assemble(lead, self._H(c, s), (3, 3))

    def rows_scalar(self, e0: float, e1: float, e2: float) -> tuple[list, list]:
        """R(eps) and H(eps) of one angle triple (Python floats) as nested 3 x 3 lists of
        floats: the scalar fast path of the single-pose kernels (no array is built)."""
        c2 = e2 - e0 if self._shift else e2
        c = (math.cos(e0), math.cos(e1), math.cos(c2))
        s = (math.sin(e0), math.sin(e1), math.sin(c2))
        return self._R(c, s), self._H(c, s)

    def H_entries(self, eps: ArrayLike) -> tuple:
        """``(lead, rows)``: H(eps) as a nested 3 x 3 list of floats (eps (3,), lead None) or of
        arrays of shape lead (eps ``(*lead, 3)``); structural zeros and ones are the floats 0.0 and
        1.0, so component-wise products can skip them (no (..., 3, 3) array is built)."""
        lead, c, s = self._trig(eps)
        return lead, self._H(c, s)

    def entries(self, eps: ArrayLike) -> tuple:
        """``(lead, R rows, H rows)``: :meth:`H_entries` and the same for R(eps), from one
        evaluation of the sines and cosines."""
        lead, c, s = self._trig(eps)
        return lead, self._R(c, s), self._H(c, s)

    def D(self, eps: ArrayLike) -> np.ndarray:
        """``D(eps) = blockdiag(I, H(eps))`` (..., 6, 6), ``v = D zeta_dot`` (Eq. 2.27)."""
        return block_D(*self.H_entries(eps))

    def dH(self, eps: ArrayLike) -> np.ndarray:
        """Partial derivatives, ``dH[..., k, :, :] = dH/deps_k`` (Eq. 2.55), (..., 3, 3, 3)."""
        lead, c, s = self._trig(eps)
        return _assemble(lead, self._dH(c, s), (3, 3, 3))

    def H_dot(self, eps: ArrayLike, eps_dot: ArrayLike) -> np.ndarray:
        """H_dot = sum_k dH/deps_k eps_dot_k (thesis Eq. 2.54), shape (..., 3, 3).

        Parameters
        ----------
        eps, eps_dot : array_like, shape (3,) or (..., 3)
            Angles and angle rates (broadcast against each other).
        """
        dH = self.dH(eps)
        ed = _as_array(eps_dot, (3,), "eps_dot")
        if dH.ndim == 3 and ed.ndim == 1:
            return (ed @ dH.reshape(3, 9)).reshape(3, 3)
        return np.einsum("...k,...kij->...ij", ed, dH)

    def is_singular(self, eps: ArrayLike, tol: float = 1e-9) -> NDArray[np.bool_]:
        """Bool (...) array: ``abs(det H(eps)) < tol`` (det H = +-cos or +-sin of eps_1)."""
        _, c, s = self._trig(eps)
        return np.abs(self._det(c, s)) < tol

    def from_matrix(self, R: ArrayLike) -> np.ndarray:
        """Inverse map: angles eps with matrix(eps) = R (branch documented per class).

        Parameters
        ----------
        R : array_like, shape (3, 3) or (..., 3, 3)
            Rotation matrices (orthonormality is not checked).

        Returns
        -------
        ndarray, shape (..., 3)
            Within ``BRANCH_TOL`` of the singularity eps_0 := 0; the last angle comes from the
            residual rotation, so matrix(eps) reproduces R (to ~BRANCH_TOL at the singularity).
        """
        R = _as_array(R, (3, 3), "R")
        if R.ndim == 2:
            lead, m, r = None, _M, R.tolist()
        else:
            lead, m, r = R.shape[:-2], _N, [[R[..., i, j] for j in range(3)] for i in range(3)]
        return _assemble(lead, list(self._inv(r, m)), (3,))


class RPY(Parametrization):
    """Roll-pitch-yaw R = Rz(psi) Ry(theta) Rx(phi), eps = (phi, theta, psi) (Eq. 2.1 as printed).

    Same convention as ``pinocchio.rpy.rpyToMatrix``; H = ``computeRpyJacobian(eps, WORLD)``,
    det H = cos(theta).  ``from_matrix``: theta in [-pi/2, pi/2], phi, psi in [-pi, pi]; for
    cos(theta) < BRANCH_TOL the roll is phi = 0 (up to rounding) and psi carries the rotation.
    """

    name = "rpy"

    _R = staticmethod(rpy_entries)

    def _H(self, c: Any, s: Any) -> list[Any]:
        (_, ct, cp), (_, st, sp) = c, s
        return [[cp * ct, -sp, 0.0], [sp * ct, cp, 0.0], [-st, 0.0, 1.0]]

    def _dH(self, c: Any, s: Any) -> list[Any]:
        (_, ct, cp), (_, st, sp) = c, s
        return [_Z3,
                [[-cp * st, 0.0, 0.0], [-sp * st, 0.0, 0.0], [-ct, 0.0, 0.0]],
                [[-sp * ct, -cp, 0.0], [cp * ct, -sp, 0.0], [0.0, 0.0, 0.0]]]  # fmt: skip

    _det = staticmethod(lambda c, s: c[1])

    def _inv(self, r: Any, m: Any) -> tuple[Any, ...]:
        ct_ = m.hypot(r[0][0], r[1][0])
        th = m.atan2(-r[2][0], ct_)
        ct, st = m.cos(th), m.sin(th)
        # singular: psi from R Ry(theta)^T = Rz(psi), i.e. phi = 0
        sing = m.atan2(r[1][0] * ct + r[1][2] * st, r[0][0] * ct + r[0][2] * st)
        psi = m.where(ct_ < BRANCH_TOL, sing, m.atan2(r[1][0], r[0][0]))
        cp, sp = m.cos(psi), m.sin(psi)
        # residual Ry(theta)^T Rz(psi)^T R = Rx(phi)
        phi = m.atan2(sp * r[0][2] - cp * r[1][2], cp * r[1][1] - sp * r[0][1])
        return phi, th, psi


class TaitBryan(Parametrization):
    """Tait-Bryan R = Rx(e1) Ry(e2) Rz(e3); det H = cos(e2).

    from_matrix: e2 in [-pi/2, pi/2], e1, e3 in [-pi, pi]; e1 = 0 if cos(e2) < BRANCH_TOL."""

    name = "tait_bryan"

    def _R(self, c: Any, s: Any) -> list[Any]:
        (ca, cb, cc), (sa, sb, sc) = c, s
        return [[cb * cc, -cb * sc, sb],
                [ca * sc + sa * sb * cc, ca * cc - sa * sb * sc, -sa * cb],
                [sa * sc - ca * sb * cc, sa * cc + ca * sb * sc, ca * cb]]  # fmt: skip

    def _H(self, c: Any, s: Any) -> list[Any]:
        (ca, cb, _), (sa, sb, _) = c, s
        return [[1.0, 0.0, sb], [0.0, ca, -sa * cb], [0.0, sa, ca * cb]]

    def _dH(self, c: Any, s: Any) -> list[Any]:
        (ca, cb, _), (sa, sb, _) = c, s
        return [[[0.0, 0.0, 0.0], [0.0, -sa, -ca * cb], [0.0, ca, -sa * cb]],
                [[0.0, 0.0, cb], [0.0, 0.0, sa * sb], [0.0, 0.0, -ca * sb]],
                _Z3]  # fmt: skip

    _det = staticmethod(lambda c, s: c[1])

    def _inv(self, r: Any, m: Any) -> tuple[Any, ...]:
        cb_ = m.hypot(r[1][2], r[2][2])
        b = m.atan2(r[0][2], cb_)
        a = m.where(cb_ < BRANCH_TOL, 0.0, m.atan2(-r[1][2], r[2][2]))
        ca, sa, cb, sb = m.cos(a), m.sin(a), m.cos(b), m.sin(b)
        # residual Ry(b)^T Rx(a)^T R = Rz(c)
        cc = m.atan2(ca * r[1][0] + sa * r[2][0], cb * r[0][0] + sb * (sa * r[1][0] - ca * r[2][0]))
        return a, b, cc


class EulerZYZ(Parametrization):
    """Proper Euler angles R = Rz(e1) Ry(e2) Rz(e3); det H = -sin(e2).

    from_matrix: e2 in [0, pi], e1, e3 in [-pi, pi]; e1 = 0 if sin(e2) < BRANCH_TOL."""

    name = "euler_zyz"

    def _R(self, c: Any, s: Any) -> list[Any]:
        (ca, cb, cc), (sa, sb, sc) = c, s
        return [[ca * cb * cc - sa * sc, -ca * cb * sc - sa * cc, ca * sb],
                [sa * cb * cc + ca * sc, -sa * cb * sc + ca * cc, sa * sb],
                [-sb * cc, sb * sc, cb]]  # fmt: skip

    def _H(self, c: Any, s: Any) -> list[Any]:
        (ca, cb, _), (sa, sb, _) = c, s
        return [[0.0, -sa, ca * sb], [0.0, ca, sa * sb], [1.0, 0.0, cb]]

    def _dH(self, c: Any, s: Any) -> list[Any]:
        (ca, cb, _), (sa, sb, _) = c, s
        return [[[0.0, -ca, -sa * sb], [0.0, -sa, ca * sb], [0.0, 0.0, 0.0]],
                [[0.0, 0.0, ca * cb], [0.0, 0.0, sa * cb], [0.0, 0.0, -sb]],
                _Z3]  # fmt: skip

    _det = staticmethod(lambda c, s: -s[1])

    def _inv(self, r: Any, m: Any) -> tuple[Any, ...]:
        sb_ = m.hypot(r[0][2], r[1][2])
        b = m.atan2(sb_, r[2][2])
        a = m.where(sb_ < BRANCH_TOL, 0.0, m.atan2(r[1][2], r[0][2]))
        ca, sa, cb, sb = m.cos(a), m.sin(a), m.cos(b), m.sin(b)
        # residual Ry(b)^T Rz(a)^T R = Rz(c)
        c = m.atan2(ca * r[1][0] - sa * r[0][0], cb * (ca * r[0][0] + sa * r[1][0]) - sb * r[2][0])
        return a, b, c


class TiltTorsion(EulerZYZ):
    """Tilt-and-torsion R = Rz(phi) Ry(theta) Rz(sigma - phi), eps = (phi, theta, sigma).

    phi: tilt-axis azimuth, theta: tilt, sigma: torsion.  H is thesis Eq. 2.26, dH Eq. 2.55
    (dH/dsigma = 0); det H = -sin(theta).  ``from_matrix``: theta in [0, pi], phi in [-pi, pi],
    sigma in (-pi, pi]; for sin(theta) < BRANCH_TOL, phi = 0 and sigma is the rotation about z.
    """

    name = "tilt_torsion"
    _shift = True  # c[2], s[2] are cos/sin(sigma - phi): matrix() reuses the ZYZ formula

    def _H(self, c: Any, s: Any) -> list[Any]:  # Eq. 2.26
        (cf, ct, _), (sf, st, _) = c, s
        return [[-cf * st, -sf, cf * st], [-sf * st, cf, sf * st], [1.0 - ct, 0.0, ct]]

    def _dH(self, c: Any, s: Any) -> list[Any]:  # Eq. 2.55
        (cf, ct, _), (sf, st, _) = c, s
        return [[[sf * st, -cf, -sf * st], [-cf * st, -sf, cf * st], [0.0, 0.0, 0.0]],
                [[-cf * ct, 0.0, cf * ct], [-sf * ct, 0.0, sf * ct], [st, 0.0, -st]],
                _Z3]  # fmt: skip

    def _inv(self, r: Any, m: Any) -> tuple[Any, ...]:
        phi, th, g = super()._inv(r, m)
        return phi, th, m.atan2(m.sin(phi + g), m.cos(phi + g))


def block_D(lead: tuple[int, ...] | None, H_rows: Any) -> np.ndarray:
    """``D = blockdiag(I, H)`` ``(*lead, 6, 6)`` (Eq. 2.27) from the entries of
    :meth:`Parametrization.H_entries` (lead None: one pose)."""
    out = np.zeros((6, 6) if lead is None else (*lead, 6, 6))
    out[..., 0, 0] = out[..., 1, 1] = out[..., 2, 2] = 1.0
    for i in range(3):
        for j in range(3):
            out[..., 3 + i, 3 + j] = H_rows[i][j]
    return out


_REGISTRY = {p.name: p for p in (RPY(), TiltTorsion(), TaitBryan(), EulerZYZ())}
_ALIASES = {"tayt_bryan": "tait_bryan"}


def names() -> tuple:
    """Registered parametrization names."""
    return tuple(_REGISTRY)


def get(name: str | Parametrization) -> Parametrization:
    """Look up a parametrization.

    Parameters
    ----------
    name : str or Parametrization
        Registry name, case-insensitive (``"RPY"``, ``"TILT_TORSION"``, ``"EULER_ZYZ"``, alias
        ``"TAYT_BRYAN"``); an instance is returned unchanged.

    Raises
    ------
    ParametrizationError
        Unknown name (the message lists the valid names).
    """
    if isinstance(name, Parametrization):
        return name
    key = name.strip().lower().replace("-", "_") if isinstance(name, str) else None
    key = _ALIASES.get(key, key)
    if key not in _REGISTRY:
        raise ParametrizationError(f"unknown parametrization {name!r}; valid names: {names()}")
    return _REGISTRY[key]


def convert(
    eps: ArrayLike,
    from_name: str | Parametrization,
    to_name: str | Parametrization,
    reference: NDArray[np.float64] | None = None,
) -> np.ndarray:
    """Angles (..., 3) of the parametrization ``from_name`` as angles of ``to_name`` (same
    rotation, through the matrix; the branch of ``to_name``'s ``from_matrix``).

    ``reference`` (..., 3): shift each angle by ``2 pi k`` to the value nearest to it (keeps
    series continuous). Same name and no reference: a float copy of ``eps``.
    """
    src, dst = get(from_name), get(to_name)
    eps = _as_array(eps, (3,), "eps")
    out = eps.copy() if src is dst else dst.from_matrix(src.matrix(eps))
    if reference is not None:
        ref = _as_array(reference, (3,), "reference")
        out = out - 2.0 * np.pi * np.round((out - ref) / (2.0 * np.pi))
    return out


def convert_pose(
    zeta: ArrayLike,
    from_name: str | Parametrization,
    to_name: str | Parametrization,
    reference: NDArray[np.float64] | None = None,
) -> np.ndarray:
    """Poses (..., 6) with the angles converted by :func:`convert` (positions copied)."""
    zeta = _as_array(zeta, (6,), "zeta")
    out = zeta.copy()
    ref = None if reference is None else _as_array(reference, (6,), "reference")[..., 3:]
    out[..., 3:] = convert(zeta[..., 3:], from_name, to_name, ref)
    return out


def to_rpy(eps: ArrayLike, name: str | Parametrization) -> np.ndarray:
    """Angles (..., 3) of parametrization ``name`` as roll-pitch-yaw angles."""
    return convert(eps, name, "rpy")


def from_rpy(
    eps_rpy: ArrayLike, name: str | Parametrization, reference: NDArray[np.float64] | None = None
) -> np.ndarray:
    """Roll-pitch-yaw angles (..., 3) as angles of ``name`` (nearest to ``reference``)."""
    return convert(eps_rpy, "rpy", name, reference)
