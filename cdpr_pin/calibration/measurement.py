"""Sensor models of the calibration that are not cable kinematics, with their Jacobians.

* Inclinometer: it senses the up direction ``e_up = -g / |g|`` in its own frame I,
  ``g_I = R_PI^T R^T e_up`` (``R = R_WP`` of the pose, ``R_PI`` the mount), and reports
  ``roll = atan2(g_y, g_z)``, ``pitch = atan2(-g_x, hypot(g_y, g_z))`` (RPY sense: with
  ``R = Rz Ry Rx`` and no mount these are the pose's own roll and pitch).
  Pose Jacobian, left perturbation ``R -> (I + [w]x) R`` with ``w = H(eps) eps_dot``
  (world angular velocity, Eq. 2.27): ``d g_P / d w = R^T [e_up]x``. Mount, right
  perturbation ``R_PI -> R_PI exp([J_r(a) da]x)``: ``d g_I / d a = [g_I]x J_r(a)``.
* AHRS yaw: the heading ``atan2(c_y, c_x)`` of the first column c of ``R R_PI``.
* Time offset (lag): a channel sampled late by ``lag`` is read at ``t + lag``, by linear
  interpolation within a gap-free run (:class:`ShiftedSignal`); its derivative with respect
  to ``lag`` is the slope of the interpolating segment.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.kinematics.spatial import skew

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from cdpr_pin.model.robot import Robot

E_X = np.array([1.0, 0.0, 0.0])


def up_vector(robot: Robot) -> np.ndarray:
    """(3,) the unit vector opposite to gravity, world axes."""
    g = np.asarray(robot.platform.gravity, dtype=float)
    return -g / np.linalg.norm(g)


def rotation_from_vector(a: ArrayLike) -> np.ndarray:
    """Rodrigues' formula ``exp([a]x)`` (3, 3) of a rotation vector (3,) [rad]."""
    a = np.asarray(a, dtype=float)
    th = float(np.linalg.norm(a))
    K = skew(a)
    if th < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + np.sin(th) / th * K + (1.0 - np.cos(th)) / th**2 * (K @ K)


def right_jacobian(a: np.ndarray) -> np.ndarray:
    """Right Jacobian J_r (3, 3) of SO(3): ``exp([a + da]x) ~ exp([a]x) exp([J_r da]x)``."""
    a = np.asarray(a, dtype=float)
    th = float(np.linalg.norm(a))
    K = skew(a)
    if th < 1e-8:
        return np.eye(3) - 0.5 * K
    return np.eye(3) - (1.0 - np.cos(th)) / th**2 * K + (th - np.sin(th)) / th**3 * (K @ K)


def tilt_angles(g: np.ndarray) -> np.ndarray:
    """(N, 2) roll and pitch of up directions ``g`` (N, 3) in a sensor frame (any norm)."""
    g = np.asarray(g, dtype=float)
    return np.column_stack(
        [np.arctan2(g[:, 1], g[:, 2]), np.arctan2(-g[:, 0], np.hypot(g[:, 1], g[:, 2]))]
    )


def tilt_jacobian(g: np.ndarray) -> np.ndarray:
    """d(roll, pitch) / d g (N, 2, 3) of :func:`tilt_angles`."""
    g = np.asarray(g, dtype=float)
    gx, gy, gz = g.T
    q2 = gy * gy + gz * gz
    q = np.sqrt(q2)
    n2 = q2 + gx * gx
    J = np.zeros((len(g), 2, 3))
    J[:, 0, 1], J[:, 0, 2] = gz / q2, -gy / q2
    J[:, 1, 0] = -q / n2
    J[:, 1, 1], J[:, 1, 2] = gx * gy / (q * n2), gx * gz / (q * n2)
    return J


def tilt_from_roll_pitch(roll_pitch: ArrayLike) -> np.ndarray:
    """(N, 3) unit up direction in the sensor frame whose tilt angles are ``roll_pitch``."""
    r, p = np.asarray(roll_pitch, dtype=float).T
    return np.column_stack([-np.sin(p), np.cos(p) * np.sin(r), np.cos(p) * np.cos(r)])


def heading(R_WI: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """AHRS yaw of rotations (N, 3, 3) and its derivatives (N, 3) for the left perturbation
    ``R -> (I + [w]x) R`` and for the right one ``R -> R (I + [d]x)``."""
    c = R_WI[:, :, 0]
    q = c[:, 0] ** 2 + c[:, 1] ** 2
    yaw = np.arctan2(c[:, 1], c[:, 0])
    dyaw_dc = np.column_stack([-c[:, 1] / q, c[:, 0] / q, np.zeros(len(q))])
    left = np.einsum("ki,kij->kj", dyaw_dc, -skew(c))  # dc = w x c
    right = np.einsum("ki,kij->kj", dyaw_dc, -R_WI @ skew(E_X))  # dc = R (d x e_x)
    return yaw, left, right


class ShiftedSignal:
    """Readings y(t) (N, k) read at ``t + lag`` by linear interpolation inside gap-free runs
    (held at the run's ends), and the exact derivative of that reading w.r.t. ``lag``."""

    def __init__(self, t: ArrayLike, values: ArrayLike, run: ArrayLike) -> None:
        self.t = np.asarray(t, dtype=float)
        self.values = np.asarray(values, dtype=float).reshape(len(self.t), -1)
        run = np.asarray(run)
        N = len(self.t)
        self.first = np.zeros(N, dtype=int)
        self.last = np.zeros(N, dtype=int)
        if N:  # first and last row of each row's run (vectorized: O(N log N) for N runs)
            _, first, label = np.unique(run, return_index=True, return_inverse=True)
            _, last_reversed = np.unique(run[::-1], return_index=True)
            label = label.reshape(-1)
            self.first[:], self.last[:] = first[label], (N - 1 - last_reversed)[label]
        self._cache: tuple = (None, None)

    def at(self, lag: float) -> tuple[np.ndarray, np.ndarray]:
        """(readings (N, k), d readings / d lag (N, k)) at ``t + lag``."""
        if self._cache[0] == lag:
            return self._cache[1]
        out = self._interpolate(float(lag))
        self._cache = (lag, out)
        return out

    def _interpolate(self, lag: float) -> tuple[np.ndarray, np.ndarray]:
        t, y, first, last = self.t, self.values, self.first, self.last
        if lag == 0.0 or len(t) < 2:
            slope = self._slope_at_zero() if len(t) >= 2 else np.zeros_like(y)
            return y, slope
        multi = last > first
        q = np.clip(t + lag, t[first], t[last])
        j = np.clip(np.searchsorted(t, q, side="right") - 1, first, np.maximum(last - 1, first))
        jn = np.minimum(j + 1, len(t) - 1)
        dt = np.where(multi, t[jn] - t[j], 1.0)
        f = np.where(multi, (q - t[j]) / dt, 0.0)[:, None]
        value = np.where(multi[:, None], (1.0 - f) * y[j] + f * y[jn], y)
        inside = multi & (t + lag >= t[first]) & (t + lag <= t[last])
        slope = np.where(inside[:, None], (y[jn] - y[j]) / dt[:, None], 0.0)
        return value, slope

    def _slope_at_zero(self) -> np.ndarray:
        """Slope at lag = 0: the forward segment (the one used for small positive lags)."""
        t, y, first, last = self.t, self.values, self.first, self.last
        idx = np.arange(len(t))
        j = np.where(idx < last, idx, np.maximum(idx - 1, first))
        jn = np.where(idx < last, idx + 1, idx)
        dt = t[jn] - t[j]
        ok = (last > first) & (dt > 0)
        return np.where(ok[:, None], (y[jn] - y[j]) / np.where(ok, dt, 1.0)[:, None], 0.0)
