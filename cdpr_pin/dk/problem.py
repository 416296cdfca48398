"""Direct-kinematics measurement model: weighted residuals and Jacobians (thesis Ch. 4).

The measured quantities are the cable lengths ``l`` (Eq. 2.23), the absolute swivel angles
``sigma`` (Eq. 2.10) and the platform roll and pitch ``zeta_f = [phi, theta]`` measured by
inclinometers. Inclinometers see the gravity direction in the platform frame, which depends on
roll and pitch *in the roll-pitch-yaw sense* only, so the problem is always posed in RPY
coordinates ``zeta = [x, y, z, phi, theta, psi]`` (``R = Rz(psi) Ry(theta) Rx(phi)``) whatever
the robot's own parametrization; :mod:`cdpr_pin.dk` converts the guess and the result.

Residuals, one block per sensor (each divided by the sensor's standard deviation):

    r_l = l(zeta) - l_meas                        (n,)   [m]    Eq. (2.23)
    r_sigma = wrap(sigma(zeta) - sigma_meas)      (n,)   [rad]  Eq. (2.10), wrap to (-pi, pi]
    r_f = wrap(zeta_f - zeta_f,meas)              (2,)   [rad]  only with ``roll_pitch="weighted"``

With ``roll_pitch="fixed"`` (the thesis's formulation, Sec. 4.2-4.3) the measured roll and
pitch are imposed and the unknowns are ``zeta_c = [x, y, z, psi]``; the Jacobian of the unknowns
is then the column block ``J_c`` of Eqs. (4.33), (4.48). With ``"weighted"`` all six coordinates
are unknown and roll/pitch are soft measurements (general weighted least squares).

The single-pose evaluation (:class:`LeanKinematics`) uses the closed forms of
:mod:`cdpr_pin.kinematics.cables` / :mod:`cdpr_pin.kinematics.closed_forms` on the constant
anchors ``robot.p_PA`` (no Pinocchio call, about 20 us): the rows ``xi_l = [t, a' x t]``,
``xi_sigma = [w, a' x w] / (u . varrho)`` (Eqs. 2.34, 2.46) composed with
``D = blockdiag(I, H_rpy)`` (Eq. 2.27).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cdpr_pin.dk.result import rotation_angle, rpy_matrix, rpy_rotation_angle  # noqa: F401 (re-exported)
from cdpr_pin.exceptions import ConfigurationError, SingularPoseError
from cdpr_pin.kinematics.cables import SINGULAR_TOL

SENSORS = ("lengths", "swivel", "roll_pitch")
#: Default standard deviations, from the thesis's noise models (Sec. 3, NOTES.md): uniform
#: length error of amplitude 4 mm and swivel error of 0.5 deg (sd = amplitude / sqrt(3)),
#: Gaussian inclinometer error of sd 0.2 deg. Units: m, rad, rad.
DEFAULT_STD = {
    "lengths": 4e-3 / math.sqrt(3.0),
    "swivel": math.radians(0.5) / math.sqrt(3.0),
    "roll_pitch": math.radians(0.2),
}
_DEFAULT_ARRAYS: dict = {}
ROLL_PITCH_MODES = ("fixed", "weighted")
ALL = (0, 1, 2, 3, 4, 5)
CONTROLLED_RPY = [0, 1, 2, 5]  # x, y, z, yaw
_TILT_ROWS = [(0.0, 0.0, 0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0, 1.0, 0.0)]


def wrap_angle(angle):
    """Angle(s) wrapped to (-pi, pi] [rad]."""
    return np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2.0 * np.pi)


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


def _sensor_list(values, size: int, name: str):
    """``(array, list)`` of a measurement vector (shape and finite values checked), or
    ``(None, [])``."""
    if values is None:
        return None, []
    arr = np.asarray(values, dtype=float)
    if arr.shape != (size,):
        raise ConfigurationError(f"{name}: expected shape ({size},), got {arr.shape}")
    vals = arr.tolist()
    if not math.isfinite(sum(vals)):
        raise ConfigurationError(f"{name}: contains NaN or inf: {arr}")
    return arr, vals


def _default_std(name: str, size: int) -> np.ndarray:
    key = (name, size)
    if key not in _DEFAULT_ARRAYS:  # constants: read-only arrays built once
        arr = np.full(size, DEFAULT_STD[name])
        arr.flags.writeable = False
        _DEFAULT_ARRAYS[key] = arr
    return _DEFAULT_ARRAYS[key]


def standard_deviations(weights, sizes: dict) -> dict:
    """Per-measurement standard deviations (arrays) from ``weights`` (dict of sd's or None)."""
    if weights is None:
        return {name: _default_std(name, size) for name, size in sizes.items()}
    weights = dict(weights)
    unknown = sorted(set(weights) - set(SENSORS))
    if unknown:
        raise ConfigurationError(f"weights: unknown sensors {unknown}; use {SENSORS}")
    out = {}
    for name, size in sizes.items():
        sd = np.broadcast_to(np.asarray(weights.get(name, DEFAULT_STD[name]), float), (size,))
        if not np.all(np.isfinite(sd)) or np.any(sd <= 0):
            raise ConfigurationError(f"weights[{name!r}]: standard deviations must be > 0")
        out[name] = np.array(sd)
    return out


@dataclass(frozen=True)
class Block:
    """One sensor block of the stacked residual: ``name``, rows ``slice``, ``std`` (size,)."""

    name: str
    rows: slice
    std: np.ndarray


class DKProblem:
    """Weighted least-squares DK problem ``min 1/2 ||r_w(x)||^2`` in RPY coordinates.

    Parameters
    ----------
    robot : the :class:`~cdpr_pin.model.robot.Robot` (any parametrization; only geometry is used).
    lengths, swivel : (n,) measured lengths [m] / absolute swivel angles [rad], or None.
    roll_pitch : (2,) measured RPY roll and pitch [rad], or None.
    weights : dict of standard deviations ``{"lengths": m, "swivel": rad, "roll_pitch": rad}``
        (scalars or per-measurement arrays); missing entries take :data:`DEFAULT_STD`.
    roll_pitch_mode : "fixed" (roll/pitch imposed, unknowns x, y, z, yaw) or "weighted".
    """

    def __init__(
        self,
        robot,
        lengths=None,
        swivel=None,
        roll_pitch=None,
        weights=None,
        roll_pitch_mode: str = "fixed",
        kinematics: LeanKinematics | None = None,
    ):
        if roll_pitch_mode not in ROLL_PITCH_MODES:
            raise ConfigurationError(f"roll_pitch_mode must be one of {ROLL_PITCH_MODES}")
        n = robot.n_cables
        self.lengths = _sensor_list(lengths, n, "lengths")[0]
        self.swivel = _sensor_list(swivel, n, "swivel")[0]
        self.roll_pitch = _sensor_list(roll_pitch, 2, "roll_pitch")[0]
        self.fixed_tilt = self.roll_pitch is not None and roll_pitch_mode == "fixed"
        self.unknowns = tuple(CONTROLLED_RPY) if self.fixed_tilt else ALL
        self._unknown_index = np.array(self.unknowns)
        sizes = {k: v.size for k, v in self._measured().items()}
        self.sensors = tuple(sizes)  # all sensors used (fixed roll/pitch included)
        if self.fixed_tilt:
            sizes.pop("roll_pitch")
        self.std = standard_deviations(weights, sizes)
        self.blocks, start = [], 0
        for name, size in sizes.items():
            self.blocks.append(Block(name, slice(start, start + size), self.std[name]))
            start += size
        self.n_measurements = start
        if start < len(self.unknowns):
            raise ConfigurationError(
                f"{start} measurement equations for {len(self.unknowns)} unknowns "
                f"({', '.join(sizes) or 'no sensors'}): give more sensors (e.g. roll/pitch)"
            )
        self.inv_std = np.concatenate([1.0 / self.std[b.name] for b in self.blocks])
        self.kinematics = kinematics or LeanKinematics(robot)
        self._use_l, self._use_s = self.lengths is not None, self.swivel is not None
        self._soft_tilt = self.roll_pitch is not None and not self.fixed_tilt
        self._inv_std_col = self.inv_std[:, None]
        n = robot.n_cables  # per-cable row weights (1 / sd) of the fixed-tilt loop
        w = {b.name: (1.0 / b.std).tolist() for b in self.blocks}
        row_w = list(zip(w.get("lengths", [1.0] * n), w.get("swivel", [1.0] * n)))
        self._tilt_constants = self.kinematics.tilt_constants(row_w)
        self._set_lists()
        angles = [b.rows for b in self.blocks if b.name != "lengths"]
        self._angle_rows = None if not angles else slice(angles[0].start, angles[-1].stop)

    def _set_lists(self) -> None:
        """Measurements as Python lists for the scalar residual loop, stacked in block order,
        and the fixed-tilt constants of :meth:`LeanKinematics.yaw_rows`."""
        self._meas_l = [] if self.lengths is None else self.lengths.tolist()
        self._meas_s = [] if self.swivel is None else self.swivel.tolist()
        self._meas_f = [] if self.roll_pitch is None else self.roll_pitch.tolist()
        self._set_derived()
        tilt = self._meas_f if self._soft_tilt else []
        self._measured_vector = np.array(self._meas_l + self._meas_s + tilt)

    def _set_derived(self) -> None:
        self._measured_vector = None  # built by weighted_residual on first use (new values)
        if self.fixed_tilt:
            self._tilted = self.kinematics.tilt_with(*self._meas_f, self._tilt_constants)
        else:
            self._tilted = None
        self._yaw_measured = (self._meas_l or None, self._meas_s or None)  # [] if unused

    def with_measurements(self, lengths=None, swivel=None, roll_pitch=None) -> DKProblem:
        """The same problem (sensors, weights, mode) with new measurement values (cheap)."""
        new = object.__new__(type(self))  # a shallow copy (copy.copy, without its overhead)
        new.__dict__.update(self.__dict__)
        n = self.kinematics.n
        if self._use_l:
            new.lengths, new._meas_l = _sensor_list(lengths, n, "lengths")
        if self._use_s:
            new.swivel, new._meas_s = _sensor_list(swivel, n, "swivel")
        has_tilt = self.roll_pitch is not None
        if has_tilt:
            new.roll_pitch, new._meas_f = _sensor_list(roll_pitch, 2, "roll_pitch")
        if (lengths is not None, swivel is not None, roll_pitch is not None) != (
            self._use_l,
            self._use_s,
            has_tilt,
        ):
            raise ConfigurationError(f"this problem measures {self.sensors}: give exactly those")
        new._set_derived()
        return new

    def _measured(self) -> dict:
        pairs = (
            ("lengths", self.lengths),
            ("swivel", self.swivel),
            ("roll_pitch", self.roll_pitch),
        )
        return {k: v for k, v in pairs if v is not None}

    def pose(self, x) -> np.ndarray:
        """RPY pose (6,) of the unknowns x."""
        if not self.fixed_tilt:
            return np.array(x, dtype=float)
        px, py, pz, yaw = np.asarray(x, dtype=float).tolist()
        return np.array([px, py, pz, *self._meas_f, yaw])

    def pose_list(self, x: list) -> list:
        """RPY pose (a list of 6 floats) of the unknowns x (a list)."""
        if not self.fixed_tilt:
            return list(x)
        return [*x[:3], *self._meas_f, x[3]]

    def unknowns_of(self, zeta_rpy) -> np.ndarray:
        """The unknowns x of an RPY pose (tilt taken from the pose; fixed tilt ignores it)."""
        return np.asarray(zeta_rpy, dtype=float)[self._unknown_index]

    def residual_jacobian(self, x):
        """Unweighted residual r (m,), weighted ``r_w = r / sd`` and ``J_w = d r_w / d x``."""
        A = self.stacked(np.asarray(x, dtype=float).tolist())
        r = A[:, -1].copy()
        return r, r * self.inv_std, A[:, :-1] * self._inv_std_col

    def stacked(self, x: list) -> np.ndarray:
        """``[J | r]`` (m, k + 1), unweighted, at the unknowns ``x`` (a list of k floats)."""
        if self.fixed_tilt:
            return self.weighted_stacked(x) / self._inv_std_col
        L, S, JL, JS = self.kinematics.rows(x, self._use_l, self._use_s)
        res = [a - b for a, b in zip(L, self._meas_l)]
        res += [_PI - (_PI - a + b) % _TWO_PI for a, b in zip(S, self._meas_s)]  # wrapped
        rows = JL + JS
        if self._soft_tilt:
            res += [_PI - (_PI - a + b) % _TWO_PI for a, b in zip(x[3:5], self._meas_f)]
            rows += _TILT_ROWS
        A = np.empty((self.n_measurements, 7))
        A[:, :6], A[:, 6] = rows, res
        return A

    def weighted_stacked(self, x: list) -> np.ndarray:
        """``[J_w | r_w]``: :meth:`stacked` with the rows divided by the standard deviations
        (a new array)."""
        if self.fixed_tilt:
            flat = self.kinematics.yaw_rows(x, self._tilted, *self._yaw_measured)
            return np.fromiter(flat, float, len(flat)).reshape(-1, 5)
        A = self.stacked(x)
        A *= self._inv_std_col
        return A

    def weighted_residual(self, x) -> np.ndarray:
        """``r_w(x)`` only (no Jacobian), e.g. for finite-difference baselines."""
        zeta = self.pose(x)
        L, S, _, _ = self.kinematics.rows(zeta.tolist(), self._use_l, self._use_s, False)
        vals = L + S + ([zeta[3], zeta[4]] if self._soft_tilt else [])
        if self._measured_vector is None:
            tilt = self._meas_f if self._soft_tilt else []
            self._measured_vector = np.array(self._meas_l + self._meas_s + tilt)
        r = np.array(vals) - self._measured_vector
        if self._angle_rows is not None:
            r[self._angle_rows] = wrap_angle(r[self._angle_rows])
        return r * self.inv_std

    def split(self, vector) -> dict:
        """Per-sensor views of a stacked residual vector."""
        return {b.name: vector[b.rows] for b in self.blocks}
