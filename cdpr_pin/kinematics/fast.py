"""The fast single-pose kernel: per-cable scalar code for the hot paths, tested against the
numpy reference :mod:`cdpr_pin.kinematics.cables` / :mod:`cdpr_pin.kinematics.closed_forms`.

One object per robot (:class:`FastKinematics`, also ``robot.fast_kinematics``) serves

* :meth:`FastKinematics.pose`: cable variables, geometry and twist / proper Jacobian rows of
  one pose in the robot's parametrization (``robot.kinematics``);
* :meth:`FastKinematics.rows`, :meth:`FastKinematics.yaw_rows`: lengths, swivel angles and
  their proper Jacobians w.r.t. RPY pose rates as Python lists (direct kinematics).

All share :func:`tangent` (Eqs. 2.18-2.23 of one cable). A scalar loop over the cables: for a
few cables, numpy calls on (n,) arrays cost more than the arithmetic.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cdpr_pin.exceptions import SingularPoseError
from cdpr_pin.kinematics.cables import SINGULAR_TOL, CableGeometry, frozen

_PI, _TWO_PI = math.pi, 2.0 * math.pi
atan2, hypot, acos = math.atan2, math.hypot, math.acos
sqrt, sin, cos = math.sqrt, math.sin, math.cos
_EYE6 = np.eye(6)


def tangent(vu: float, vk: float, r: float) -> tuple:
    """One cable's ``(psi, l, cos psi, sin psi, |rho|)`` from ``u . varrho``, ``k . varrho`` and
    the pulley radius: Eq. (2.18) as in :func:`cdpr_pin.kinematics.cables.tangency_angles`,
    Eq. (2.23) and the cosine/sine of :func:`cdpr_pin.kinematics.cables.geometry`.

    Raises :class:`SingularPoseError` when the anchor is inside the pulley circle.
    """
    e = vu - r
    dist = hypot(e, vk)
    if dist - r < SINGULAR_TOL:
        raise SingularPoseError("anchor inside a pulley circle (no tangent cable)")
    d2 = dist * dist
    rho = sqrt(d2 - r * r)
    psi = atan2(vk, e) + acos(r / dist)
    return psi, r * (_PI - psi) + rho, (e * r - vk * rho) / d2, (vk * r + e * rho) / d2, rho


class FastKinematics:
    """The single-pose kernel of one robot (its constant anchors ``a'_P``, pulleys, radii and
    parametrization, copied at construction).

    Attributes
    ----------
    n : number of cables.
    cables : per cable ``(a'_P (3), d (3), x_i (3), y_i (3), z_i (3), r)`` as Python floats.

    Per cable, with ``a' = R a'_P`` and the columns ``h_k`` of H (Eq. 2.27),
    ``d a / d eps_k = h_k x a'``; the proper rows are ``J_l = t^T [I, h_k x a']`` and
    ``J_sigma = w^T [I, h_k x a'] / (u . varrho)`` (Eqs. 2.51, 2.53).
    """

    def __init__(self, robot: Any) -> None:
        pul = robot.pulleys
        self.n = robot.n_cables
        self.orientation = robot.orientation
        self.cables = [
            tuple(float(v) for v in (*a, *d, *R.T.ravel(), r))
            for a, d, R, r in zip(robot.p_PA, pul.p_WD, pul.R_WD, pul.radius)
        ]
        self._anchors = [c[:3] for c in self.cables]  # a'_P
        self._pulleys = [c[3:] for c in self.cables]  # d, x_i, y_i, z_i, r
        self._p_WD = np.array(pul.p_WD, dtype=float)
        self._R_WD_T = np.ascontiguousarray(np.swapaxes(pul.R_WD, 1, 2))  # rows x_i, y_i, z_i

    def pose(self, zeta: list, jacobians: bool = True) -> tuple:
        """Cable kinematics of one pose ``zeta`` (6 floats, the robot's parametrization).

        Returns ``(geometry, p_WA, R, xi, J, D)``: the :class:`CableGeometry` (n,) / (n, 3),
        anchors (n, 3), R(eps) (3, 3), and with ``jacobians`` the twist rows ``xi`` (n, 3, 6)
        and proper rows ``J = xi D`` (n, 3, 6) of (sigma, psi, l) (Eqs. 2.34, 2.41, 2.46,
        2.51-2.53) and D (6, 6) (Eq. 2.27) (else None). Same formulas as the reference; the local
        (pulley-frame) coordinates of the vectors and rows are computed per cable, then rotated
        to world by one batched product.
        """
        x, y, z, e0, e1, e2 = zeta
        R, H = self.orientation.rows_scalar(e0, e1, e2)
        flat: list = []
        for c, wx, wy, wz, vi, vj, vk, vu in self._frames(R, x, y, z, zeta):
            r, cs, ss = c[15], vi / vu, vj / vu
            psi, length, cp, sp, rho = tangent(vu, vk, r)
            t0, t1 = sp * cs, sp * ss
            flat += (cs, ss, 0.0, -ss, cs, 0.0, cp * cs, cp * ss, sp, t0, t1, -cp)  # u w n t
            if jacobians:
                ix, iy, iz, jx, jy, jz, kx, ky, kz = c[6:15]
                li, lj = ix * wx + iy * wy + iz * wz, jx * wx + jy * wy + jz * wz  # a', local
                lk = kx * wx + ky * wy + kz * wz
                s0, s1 = -ss / vu, cs / vu  # w / (u . varrho)
                n0, n1, n2 = cp * cs / rho, cp * ss / rho, sp / rho  # n / |rho|
                flat += (s0, s1, 0.0, n0, n1, n2, t0, t1, -cp,
                         -lk * s1, lk * s0, li * s1 - lj * s0,  # a' x rows
                         lj * n2 - lk * n1, lk * n0 - li * n2, li * n1 - lj * n0,
                         -lj * cp - lk * t1, lk * t0 + li * cp, li * t1 - lj * t0)  # fmt: skip
            flat += (atan2(vj, vi), psi, length, vu, rho, cp, sp, wx + x, wy + y, wz + z)
        n, m = self.n, 30 if jacobians else 12
        flat += R[0] + R[1] + R[2] + H[0] + H[1] + H[2]
        arr = np.fromiter(flat, float, len(flat))
        per_cable = arr[: n * (m + 10)].reshape(n, m + 10)
        W = per_cable[:, :m].reshape(n, -1, 3) @ self._R_WD_T  # world: u, w, n, t [, rows]
        sigma, psi, length, vu, rho, cp, sp = per_cable[:, m : m + 7].T
        p_WA = per_cable[:, m + 7 :]
        u, w, nn, t = W.transpose(1, 0, 2)[:4]
        g = frozen(CableGeometry, sigma, psi, length, p_WA - self._p_WD, u, w, nn, t, vu, rho,
                   cp, sp)  # fmt: skip
        R = arr[-18:-9].reshape(3, 3)
        if not jacobians:
            return g, p_WA, R, None, None, None
        D = _EYE6.copy()
        D[3:, 3:] = arr[-9:].reshape(3, 3)
        xi = W[:, 4:].reshape(n, 2, 3, 3).transpose(0, 2, 1, 3).reshape(n, 3, 6)  # [lin, ang]
        return g, p_WA, R, xi, xi @ D, D

    def _frames(self, R: Any, x: Any, y: Any, z: Any, where: Any) -> Iterator[Any]:
        """Per cable ``(constants, a' (3), pulley-frame components of varrho = a - d (3),
        u . varrho)`` at the pose ``(R, p)``: the common head of the scalar loops."""
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
        for c in self.cables:
            ax, ay, az, dx, dy, dz, ix, iy, iz, jx, jy, jz, kx, ky, kz, _ = c
            wx = r00 * ax + r01 * ay + r02 * az  # a' = R a'_P
            wy = r10 * ax + r11 * ay + r12 * az
            wz = r20 * ax + r21 * ay + r22 * az
            vx, vy, vz = wx + x - dx, wy + y - dy, wz + z - dz  # varrho = a - d
            vi, vj = ix * vx + iy * vy + iz * vz, jx * vx + jy * vy + jz * vz
            vu = hypot(vi, vj)
            if vu < SINGULAR_TOL:
                raise SingularPoseError(f"anchor on a swivel axis at pose {list(where)}")
            yield c, wx, wy, wz, vi, vj, kx * vx + ky * vy + kz * vz, vu

    def locked_cables(self, R: list, p: list, v_b: list | None = None) -> tuple:
        """Lengths, body-twist Jacobian rows and drift of the locked-winch dynamics at the
        platform pose ``(R, p)`` (nested 3 x 3 list, 3 floats), as Python lists.

        With ``t_P = R^T t``, ``l_dot = [t_P, a'_P x t_P] . v_b`` (Eq. 2.46 in body axes) and,
        given the body twist ``v_b = [v; omega]``, the drift ``J_dot v_b = t_P . (omega x
        a_dot_P) + sin(psi) (u . varrho) sigma_dot^2 + |rho| psi_dot^2`` (Eq. 2.78 without its
        ``v_dot`` term), ``a_dot_P = v + omega x a'_P``. Returns ``(l, J rows, drift)``
        (``drift`` None without ``v_b``).
        """
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
        if v_b is not None:
            bx, by, bz, ox, oy, oz = v_b
        L, J, drift = [], [], []
        for c, _, _, _, vi, vj, vk, vu in self._frames(R, *p, p):
            ax, ay, az, _, _, _, ix, iy, iz, jx, jy, jz, kx, ky, kz, r = c
            cs, ss = vi / vu, vj / vu
            _, length, cp, sp, rho = tangent(vu, vk, r)
            t0, t1 = sp * cs, sp * ss  # t in pulley axes: (t0, t1, -cp), Eq. (2.6)
            tx = t0 * ix + t1 * jx - cp * kx
            ty = t0 * iy + t1 * jy - cp * ky
            tz = t0 * iz + t1 * jz - cp * kz
            px = r00 * tx + r10 * ty + r20 * tz  # t_P = R^T t
            py = r01 * tx + r11 * ty + r21 * tz
            pz = r02 * tx + r12 * ty + r22 * tz
            L.append(length)
            J += (px, py, pz, ay * pz - az * py, az * px - ax * pz, ax * py - ay * px)
            if v_b is None:
                continue
            ux, uy, uz = bx + oy * az - oz * ay, by + oz * ax - ox * az, bz + ox * ay - oy * ax
            wx = r00 * ux + r01 * uy + r02 * uz  # a_dot = R a_dot_P
            wy = r10 * ux + r11 * uy + r12 * uz
            wz = r20 * ux + r21 * uy + r22 * uz
            di, dj = ix * wx + iy * wy + iz * wz, jx * wx + jy * wy + jz * wz
            dk = kx * wx + ky * wy + kz * wz
            sigma_d = (cs * dj - ss * di) / vu  # w . a_dot / (u . varrho), Eq. (2.34)
            psi_d = (cp * (cs * di + ss * dj) + sp * dk) / rho  # n . a_dot / |rho|, Eq. (2.41)
            t_omega = px * (oy * uz - oz * uy) + py * (oz * ux - ox * uz) + pz * (ox * uy - oy * ux)
            drift.append(t_omega + sp * vu * sigma_d * sigma_d + rho * psi_d * psi_d)
        return L, J, (drift if v_b is not None else None)

    def rows(
        self,
        zeta_rpy: Sequence[float],
        lengths: bool = True,
        swivel: bool = True,
        jacobian: bool = True,
        yaw_only: bool = False,
    ) -> tuple[list[Any], list[Any], list[Any], list[Any]]:
        """Lists ``(l, sigma, J_l rows, J_sigma rows)`` (Python floats) at ``zeta_rpy`` (6,);
        the Jacobian lists are empty with ``jacobian=False``; with ``yaw_only`` the rows hold
        the columns x, y, z, yaw only (fixed roll/pitch; see also :meth:`yaw_rows`).

        Raises :class:`SingularPoseError` when an anchor is on a swivel axis or inside a pulley.
        """
        x, y, z, phi, theta, psi = zeta_rpy
        cf, sf, ct, st, cp, sp = cos(phi), sin(phi), cos(theta), sin(theta), cos(psi), sin(psi)
        r00, r01, r02 = cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf  # Eq. (2.1)
        r10, r11, r12 = sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf
        r20, r21, r22 = -st, ct * sf, ct * cf
        h0x, h0y, h0z, h1x, h1y = cp * ct, sp * ct, -st, -sp, cp  # columns of H (RPY), h_2 = e_z
        L, S, JL, JS = [], [], [], []
        # the loop head of _frames, inline: a generator costs ~1 us per call here (DK hot path)
        for ax, ay, az, dx, dy, dz, ix, iy, iz, jx, jy, jz, kx, ky, kz, r in self.cables:
            wx = r00 * ax + r01 * ay + r02 * az  # a' = R a'_P
            wy = r10 * ax + r11 * ay + r12 * az
            wz = r20 * ax + r21 * ay + r22 * az
            vx, vy, vz = wx + x - dx, wy + y - dy, wz + z - dz  # varrho = a - d
            vi, vj = ix * vx + iy * vy + iz * vz, jx * vx + jy * vy + jz * vz
            vk = kx * vx + ky * vy + kz * vz
            vu = hypot(vi, vj)
            if vu < SINGULAR_TOL:
                raise SingularPoseError(f"anchor on a swivel axis at pose {list(zeta_rpy)}")
            cs, ss = vi / vu, vj / vu
            if not jacobian:
                if lengths:
                    L.append(tangent(vu, vk, r)[1])
                if swivel:
                    S.append(atan2(vj, vi))
                continue
            d0x, d0y, d0z = h0y * wz - h0z * wy, h0z * wx - h0x * wz, h0x * wy - h0y * wx
            d1x, d1y, d1z = h1y * wz, -h1x * wz, h1x * wy - h1y * wx  # d_k = h_k x a'
            if lengths:
                _, length, c_p, s_p, _ = tangent(vu, vk, r)
                L.append(length)
                t0, t1, t2 = s_p * cs, s_p * ss, -c_p  # Eq. (2.6)
                tx, ty = t0 * ix + t1 * jx + t2 * kx, t0 * iy + t1 * jy + t2 * ky
                tz = t0 * iz + t1 * jz + t2 * kz
                j0, j1 = tx * d0x + ty * d0y + tz * d0z, tx * d1x + ty * d1y + tz * d1z
                JL.append((tx, ty, tz, j0, j1, ty * wx - tx * wy))
            if swivel:
                S.append(atan2(vj, vi))  # Eq. (2.10)
                a, b = -ss / vu, cs / vu  # w / (u . varrho), Eq. (2.3)
                tx, ty, tz = a * ix + b * jx, a * iy + b * jy, a * iz + b * jz
                j0, j1 = tx * d0x + ty * d0y + tz * d0z, tx * d1x + ty * d1y + tz * d1z
                JS.append((tx, ty, tz, j0, j1, ty * wx - tx * wy))
        if yaw_only:
            JL, JS = ([(a, b, c, f) for a, b, c, _, _, f in rows] for rows in (JL, JS))
        return L, S, JL, JS

    def tilt(
        self, phi: float, theta: float, weights: Sequence[tuple[float, float]] | None = None
    ) -> list[tuple]:
        """Per cable, the anchor rotated by ``Ry(theta) Rx(phi)``, ``b = R(phi, theta, 0) a'_P``
        (Eq. 2.1), as ``(b_x, b_y, b_z - d_z)`` followed by the pulley constants ``d_x, d_y``,
        the axes ``i, j, k``, the radius and the row weights ``(w_l, w_s)`` (``weights``, per
        cable; default 1): the constants of :meth:`yaw_rows` at fixed roll/pitch."""
        return self.tilt_with(phi, theta, self.tilt_constants(weights))

    def tilt_constants(self, weights: Sequence[tuple[float, float]] | None = None) -> list[tuple]:
        """The pose-independent part of :meth:`tilt`: per cable ``(a'_P, d_z, rest)``."""
        weights = weights or [(1.0, 1.0)] * self.n
        return [
            (*a, pul[2], (pul[0], pul[1], *pul[3:], *w))
            for a, pul, w in zip(self._anchors, self._pulleys, weights)
        ]

    @staticmethod
    def tilt_with(phi: float, theta: float, constants: list) -> list[tuple]:
        """:meth:`tilt` from :meth:`tilt_constants`."""
        cf, sf, ct, st = cos(phi), sin(phi), cos(theta), sin(theta)
        out = []
        for ax, ay, az, dz, rest in constants:
            u = sf * ay + cf * az
            b = (ct * ax + st * u, cf * ay - sf * az, ct * u - st * ax - dz)
            out.append(b + rest)  # tuple concatenation: faster than unpacking
        return out

    def yaw_rows(
        self,
        x: Sequence[float],
        tilted: list[tuple[Any, ...]],
        lengths: Sequence[float] | None = None,
        swivel: Sequence[float] | None = None,
    ) -> list:
        """Rows ``(J row, h - y)`` of the fixed-tilt residual at the unknowns ``x = (x, y, z,
        psi)``, ``a' = Rz(psi) b`` with ``b`` of :meth:`tilt`: a flat list, the rows of the
        measured ``lengths`` then of ``swivel`` (lists; None: not measured; wrapped to
        (-pi, pi]); Jacobian columns x, y, z, yaw (the rows of :meth:`rows`), each row times
        its weight of :meth:`tilt`."""
        px, py, pz, psi = x
        cp, sp = cos(psi), sin(psi)
        FL, FS = [], []
        k = 0
        for bx, by, bzd, dx, dy, ix, iy, iz, jx, jy, jz, kx, ky, kz, r, w_l, w_s in tilted:
            wx, wy = cp * bx - sp * by, sp * bx + cp * by  # a' = Rz(psi) b
            vx, vy, vz = wx + px - dx, wy + py - dy, bzd + pz  # varrho = a - d
            vi, vj = ix * vx + iy * vy + iz * vz, jx * vx + jy * vy + jz * vz
            vu = hypot(vi, vj)
            if vu < SINGULAR_TOL:
                raise SingularPoseError(f"anchor on a swivel axis at pose {list(x)} (x, y, z, yaw)")
            if lengths is not None:
                _, length, c_p, s_p, _ = tangent(vu, kx * vx + ky * vy + kz * vz, r)
                s_t = s_p * w_l / vu
                t0, t1, t2 = s_t * vi, s_t * vj, -c_p * w_l  # Eq. (2.6), weighted
                tx, ty = t0 * ix + t1 * jx + t2 * kx, t0 * iy + t1 * jy + t2 * ky
                res = (length - lengths[k]) * w_l
                FL += (tx, ty, t0 * iz + t1 * jz + t2 * kz, ty * wx - tx * wy, res)
            if swivel is not None:
                c = w_s / (vu * vu)
                a, b = -vj * c, vi * c  # w / (u . varrho), Eq. (2.3), weighted
                tx, ty = a * ix + b * jx, a * iy + b * jy
                res = _PI - (_PI - atan2(vj, vi) + swivel[k]) % _TWO_PI  # Eq. (2.10), wrapped
                FS += (tx, ty, a * iz + b * jz, ty * wx - tx * wy, res * w_s)
            k += 1
        return FL + FS

    @staticmethod
    def yaw_curvature_bound(
        x: Sequence[float],
        tilted: list[tuple[Any, ...]],
        v: tuple[float, float],
        w: tuple[float, float],
        lengths: bool = True,
        swivel: bool = True,
    ) -> float:
        """Upper bound on ``||d/dt J_w(x' + t w) v||``, ``J_w`` the weighted rows of
        :meth:`yaw_rows`: the second directional derivative of the residual along a segment
        ``x' + t w`` (``0 <= t <= 1``) whose ends lie within ``w`` of ``x = (x, y, z, psi)``,
        for any ``v`` and ``w`` of these sizes (position part [m], yaw part [rad]): ``v =
        (|v_p|, |v_psi|)``, ``w = (|w_p|, |w_psi|)``; inf where the bound does not apply (the
        segment may reach a swivel axis or a pulley circle).

        Per cable, with ``a = p + Rz(psi) b``: ``|da/dt| <= D = |v_p| + |v_psi| R`` (``R = |b_xy|``
        is constant in yaw), ``|d^2 a| = |v_psi w_psi| R``; ``dl = t . da`` (Eq. 2.46) and
        ``dt = n (n . da) / |rho| + sin(psi) w (w . da) / (u . varrho)`` (Eqs. 2.34, 2.41) and
        ``|sin psi| <= (u . varrho + 2 r) / |rho|`` (the tangency point is within 2 r of the
        axis), so ``|d^2 l| <= |d^2 a| + D_v D_w (1 + 2 r / u . varrho) / |rho|``; ``d sigma
        = w . da / (u . varrho)`` (Eq. 2.34) and the polar angle's Hessian has norm ``1 / (u .
        varrho)^2``, so ``|d^2 sigma| <= |d^2 a| / (u . varrho) + D_v D_w / (u . varrho)^2``,
        with ``|rho|``, ``u . varrho`` their lower bounds over the segment (the anchor moves at
        most ``D_w``: both are distances, 1-Lipschitz in the anchor).
        """
        px, py, pz, psi = x
        cp, sp = cos(psi), sin(psi)
        (vp, v3), (wp, w3) = v, w
        total = 0.0
        for bx, by, bzd, dx, dy, ix, iy, iz, jx, jy, jz, kx, ky, kz, r, w_l, w_s in tilted:
            wx, wy = cp * bx - sp * by, sp * bx + cp * by  # a' = Rz(psi) b
            vx, vy, vz = wx + px - dx, wy + py - dy, bzd + pz  # varrho = a - d
            vi, vj = ix * vx + iy * vy + iz * vz, jx * vx + jy * vy + jz * vz
            big = hypot(bx, by)  # |a'_xy|, the same at every yaw
            move = wp + w3 * big  # the anchor's displacement over the segment, at most
            vu = hypot(vi, vj) - move
            if vu <= 0.0:
                return math.inf
            dvdw, d2a = (vp + v3 * big) * move, v3 * w3 * big
            if lengths:
                dist = hypot(vu + move - r, kx * vx + ky * vy + kz * vz) - move
                if dist <= r:
                    return math.inf
                rho = sqrt(dist * dist - r * r)
                bound = (d2a + dvdw * (1.0 + 2.0 * r / vu) / rho) * w_l
                total += bound * bound
            if swivel:
                bound = (d2a / vu + dvdw / (vu * vu)) * w_s
                total += bound * bound
        return sqrt(total)

    def evaluate(
        self, zeta_rpy: Sequence[float]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Arrays ``(l, sigma, J_l, J_sigma)``: (n,), (n,), (n, 6), (n, 6) at ``zeta_rpy``."""
        L, S, JL, JS = self.rows(np.asarray(zeta_rpy, dtype=float).tolist())
        return np.array(L), np.array(S), np.array(JL), np.array(JS)


#: The DK's name for the kernel (same class).
LeanKinematics = FastKinematics
