"""The fast single-pose kernel: lengths, swivel angles and their proper Jacobians w.r.t. RPY
pose rates as a scalar loop over the cables (tested against :mod:`cdpr_pin.kinematics.cables`).
"""

from __future__ import annotations

import math

import numpy as np

from cdpr_pin.exceptions import SingularPoseError
from cdpr_pin.kinematics.cables import SINGULAR_TOL

_PI, _TWO_PI = math.pi, 2.0 * math.pi
atan2, hypot, acos = math.atan2, math.hypot, math.acos
sqrt, sin, cos = math.sqrt, math.sin, math.cos


class LeanKinematics:
    """Lengths, swivel angles and their proper Jacobians (w.r.t. RPY pose rates) at one pose.

    A scalar loop over the cables (n <= 5): for 4 cables it is about 3x faster than the same
    closed forms written with small numpy arrays, and equal to ``robot.kinematics`` of the
    robot in RPY to rounding (tested). Per cable, with ``a' = R a'_P`` and the RPY columns
    ``h_k`` of H (Eq. 2.27), ``d a / d eps_k = h_k x a'``; the Jacobian rows are
    ``J_l = t^T [I, h_k x a']`` and ``J_sigma = w^T [I, h_k x a'] / (u . varrho)``.
    """

    def __init__(self, robot):
        pul = robot.pulleys
        self.n = robot.n_cables
        self.cables = [
            (*robot.p_PA[i], *pul.p_WD[i], *pul.R_WD[i].T.ravel(), float(pul.radius[i]))
            for i in range(self.n)
        ]
        self.cables = [tuple(float(v) for v in c) for c in self.cables]
        self._anchors = [c[:3] for c in self.cables]  # a'_P
        self.templates: dict = {}  # DKProblem templates by sensor set (dk.direct_kinematics)
        self._pulleys = [c[3:] for c in self.cables]  # d, x_i, y_i, z_i, r

    def rows(
        self,
        zeta_rpy,
        lengths: bool = True,
        swivel: bool = True,
        jacobian: bool = True,
        yaw_only: bool = False,
    ):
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
        h0x, h0y = cp * ct, sp * ct  # h_0 = (cp ct, sp ct, -st), h_1 = (-sp, cp, 0), h_2 = e_z
        L, S, JL, JS = [], [], [], []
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
                    L.append(self._length(vu, vk, r))
                if swivel:
                    S.append(atan2(vj, vi))
                continue
            d0x, d0y, d0z = h0y * wz + st * wy, -st * wx - h0x * wz, h0x * wy - h0y * wx
            d1x, d1y, d1z = cp * wz, sp * wz, -sp * wy - cp * wx
            if lengths:
                length, tang = self._length_tangency(vu, vk, r)
                L.append(length)
                t0, t1, t2 = sin(tang) * cs, sin(tang) * ss, -cos(tang)  # Eq. (2.6)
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

    def tilt(self, phi: float, theta: float, weights=None) -> list[tuple]:
        """Per cable, the anchor rotated by ``Ry(theta) Rx(phi)``, ``b = R(phi, theta, 0) a'_P``
        (Eq. 2.1), as ``(b_x, b_y, b_z - d_z)`` followed by the pulley constants ``d_x, d_y``,
        the axes ``i, j, k``, the radius and the row weights ``(w_l, w_s)`` (``weights``, per
        cable; default 1): the constants of :meth:`yaw_rows` at fixed roll/pitch."""
        return self.tilt_with(phi, theta, self.tilt_constants(weights))

    def tilt_constants(self, weights=None) -> list[tuple]:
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

    def yaw_rows(self, x, tilted, lengths=None, swivel=None) -> list:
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
                e, vk = vu - r, kx * vx + ky * vy + kz * vz
                dist_c = hypot(e, vk)
                if dist_c - r < SINGULAR_TOL:
                    raise SingularPoseError("anchor inside a pulley circle (no tangent cable)")
                tang = atan2(vk, e) + acos(r / dist_c)  # Eq. (2.18), see cables.geometry
                length = r * (_PI - tang) + sqrt(dist_c * dist_c - r * r)  # Eq. (2.23)
                s_t = sin(tang) * w_l / vu
                t0, t1, t2 = s_t * vi, s_t * vj, -cos(tang) * w_l  # Eq. (2.6), weighted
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
    def _length_tangency(vu, vk, r):
        """Length (Eq. 2.23) and tangency angle (Eq. 2.18, see cables.geometry)."""
        e = vu - r
        dist_c = hypot(e, vk)
        if dist_c - r < SINGULAR_TOL:
            raise SingularPoseError("anchor inside a pulley circle (no tangent cable)")
        tang = atan2(vk, e) + acos(r / dist_c)
        return r * (_PI - tang) + sqrt(dist_c * dist_c - r * r), tang

    @staticmethod
    def _length(vu, vk, r):
        return LeanKinematics._length_tangency(vu, vk, r)[0]

    def evaluate(self, zeta_rpy):
        """Arrays ``(l, sigma, J_l, J_sigma)``: (n,), (n,), (n, 6), (n, 6) at ``zeta_rpy``."""
        L, S, JL, JS = self.rows(np.asarray(zeta_rpy, dtype=float).tolist())
        return np.array(L), np.array(S), np.array(JL), np.array(JS)
