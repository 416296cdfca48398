"""Component-wise vectorized DK rows for N poses (the batch's hot path).

TEMPORARY HOME: the same closed forms as the scalar kernel
:class:`cdpr_pin.kinematics.fast.LeanKinematics` (lengths Eq. 2.23, swivel angles Eq. 2.10,
rows ``t^T [I, h_k x a']`` and ``w^T [I, h_k x a'] / (u . varrho)``, Eqs. 2.34, 2.46, 2.27),
written on (N, n) arrays, one per component (no (N, n, 3) stacks, no (N, 6, 6) products).
It belongs beside the reference in ``cdpr_pin/kinematics`` (spec handed to its owner); tested
against :func:`cdpr_pin.kinematics.cables.geometry` and the scalar kernel.
"""

from __future__ import annotations

import numpy as np

from cdpr_pin.kinematics.cables import SINGULAR_TOL

__all__ = ["BatchRows"]


class BatchRows:
    """Constants of the robot's cables as (n,) arrays and the evaluation of N poses."""

    def __init__(self, robot):
        pul = robot.pulleys
        self.a = [robot.p_PA[:, c].copy() for c in range(3)]  # a'_P
        self.d = [pul.p_WD[:, c].copy() for c in range(3)]
        self.axes = [[pul.R_WD[:, c, k].copy() for c in range(3)] for k in range(3)]  # x, y, z
        self.r = np.asarray(pul.radius, dtype=float).copy()

    def evaluate(self, Z, lengths: bool, swivel: bool, jacobian: bool, cols=(0, 1, 2, 3, 4, 5)):
        """At RPY poses Z (N, 6): ``(L, S, JL, JS, singular)``; L, S (N, n) (None if not
        asked), JL, JS (N, n, len(cols)) rows w.r.t. the RPY rates ``cols`` (None without
        ``jacobian``), singular
        (N,) bool (anchor on a swivel axis or inside a pulley circle)."""
        x, y, z = Z[:, 0:1], Z[:, 1:2], Z[:, 2:3]
        phi, theta, psi = Z[:, 3:4], Z[:, 4:5], Z[:, 5:6]
        cf, sf, ct, st, cp, sp = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), \
            np.cos(psi), np.sin(psi)  # fmt: skip
        ax, ay, az = self.a
        u = sf * ay + cf * az  # a' = Rz(psi) Ry(theta) Rx(phi) a'_P (Eq. 2.1)
        bx, by, bz = ct * ax + st * u, cf * ay - sf * az, ct * u - st * ax
        wx, wy, wz = cp * bx - sp * by, sp * bx + cp * by, bz
        vx, vy, vz = wx + (x - self.d[0]), wy + (y - self.d[1]), wz + (z - self.d[2])
        (ix, iy, iz), (jx, jy, jz), (kx, ky, kz) = self.axes
        vi = ix * vx + iy * vy + iz * vz
        vj = jx * vx + jy * vy + jz * vz
        vu = np.hypot(vi, vj)
        singular = (vu < SINGULAR_TOL).any(1)
        L = S = JL = JS = None
        if swivel:
            S = np.arctan2(vj, vi)  # Eq. (2.10)
        if lengths:
            vk = kx * vx + ky * vy + kz * vz
            e = vu - self.r
            dist = np.hypot(e, vk)
            singular |= (dist - self.r < SINGULAR_TOL).any(1)
            with np.errstate(invalid="ignore", divide="ignore"):
                tang = np.arctan2(vk, e) + np.arccos(self.r / dist)  # Eq. (2.18)
                L = self.r * (np.pi - tang) + np.sqrt(dist * dist - self.r * self.r)  # (2.23)
        if not jacobian:
            return L, S, None, None, singular
        d0 = d1 = None
        if 3 in cols or 4 in cols:  # columns of H (Eq. 2.27): h0 = (cp ct, sp ct, -st),
            h0x, h0y = cp * ct, sp * ct  # h1 = (-sp, cp, 0), h2 = e_z; rows (h_k x a') . t
            d0 = (h0y * wz + st * wy, -st * wx - h0x * wz, h0x * wy - h0y * wx)
            d1 = (cp * wz, sp * wz, -sp * wy - cp * wx)
        with np.errstate(invalid="ignore", divide="ignore"):
            if lengths:
                s_t = np.sin(tang) / vu
                t0, t1, t2 = s_t * vi, s_t * vj, -np.cos(tang)  # Eq. (2.6)
                JL = self._rows(t0, t1, t2, d0, d1, wx, wy, cols)
            if swivel:
                c = 1.0 / (vu * vu)
                JS = self._rows(-vj * c, vi * c, 0.0, d0, d1, wx, wy, cols)  # w / (u . varrho)
        return L, S, JL, JS, singular

    def _rows(self, t0, t1, t2, d0, d1, wx, wy, cols):
        """Rows (N, n, len(cols)) of the pulley-frame vector (t0, t1, t2) in world: position
        part and the RPY angle part ``(h_k x a') . t``, columns ``cols`` only."""
        (ix, iy, iz), (jx, jy, jz), (kx, ky, kz) = self.axes
        tx, ty, tz = t0 * ix + t1 * jx + t2 * kx, t0 * iy + t1 * jy + t2 * ky, \
            t0 * iz + t1 * jz + t2 * kz  # fmt: skip
        out = np.empty((*tx.shape, len(cols)))
        for j, c in enumerate(cols):
            if c < 3:
                out[..., j] = (tx, ty, tz)[c]
            elif c == 3:
                out[..., j] = tx * d0[0] + ty * d0[1] + tz * d0[2]
            elif c == 4:
                out[..., j] = tx * d1[0] + ty * d1[1] + tz * d1[2]
            else:
                out[..., j] = ty * wx - tx * wy
        return out
