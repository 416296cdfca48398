"""Direct-kinematics measurement model: weighted residuals and Jacobians (thesis Ch. 4).

Sensors (any combination giving at least as many equations as unknowns):

    lengths      (n,)  cable lengths l [m]                        Eq. (2.23)
    swivel       (n,)  absolute swivel angles sigma [rad]         Eq. (2.10), wrapped
    roll_pitch   (2,)  RPY roll, pitch of an inclinometer [rad]
    attitude     (3,)  RPY roll, pitch, yaw of an IMU/AHRS [rad]

Inclinometers and IMUs give angles *in the roll-pitch-yaw sense* (``R = Rz(psi) Ry(theta)
Rx(phi)``), so the problem is posed in RPY coordinates ``zeta = [x, y, z, phi, theta, psi]``
whatever the robot's own parametrization
(:func:`cdpr_pin.kinematics.orientation.convert_pose` converts).

Residuals, one block per sensor, each divided by the sensor's standard deviation:

    r_l = l(zeta) - l_meas,  r_sigma = wrap(sigma(zeta) - sigma_meas),  r_f = wrap(eps - eps_meas)

``mode="fixed"`` (the thesis's formulation, Secs. 4.2-4.3) imposes the measured angles: with
roll/pitch the unknowns are ``zeta_c = [x, y, z, psi]`` (Jacobian block ``J_c`` of Eqs. 4.33,
4.48), with a full attitude ``[x, y, z]``. ``"weighted"`` keeps all six coordinates unknown and
the angles are soft measurements (general weighted least squares).

The single-pose rows come from the robot's scalar kernel
:class:`~cdpr_pin.kinematics.fast.FastKinematics` (``robot.fast_kinematics``, no Pinocchio
call): ``xi_l = [t, a' x t]``, ``xi_sigma = [w, a' x w] / (u . varrho)`` (Eqs. 2.34, 2.46)
composed with ``D = blockdiag(I, H_rpy)`` (Eq. 2.27).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.kinematics.fast import FastKinematics
from cdpr_pin.kinematics.spatial import wrap_angle

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


__all__ = [
    "DEFAULT_STD",
    "RPY_NAMES",
    "SENSORS",
    "DKProblem",
    "kernel",
    "measurement_arrays",
    "standard_deviations",
]

_PI, _TWO_PI = math.pi, 2.0 * math.pi

SENSORS = ("lengths", "swivel", "roll_pitch", "attitude")
SIZES = {"roll_pitch": 2, "attitude": 3}  # angle sensors; lengths, swivel: one per cable
#: Default standard deviations [m, rad]: the thesis's noise models (Sec. 3): uniform length
#: error of amplitude 4 mm and swivel error of 0.5 deg (sd = amplitude / sqrt(3)), Gaussian
#: inclinometer error of sd 0.2 deg; an IMU attitude of sd 0.5 deg per angle.
DEFAULT_STD = {
    "lengths": 4e-3 / math.sqrt(3.0),
    "swivel": math.radians(0.5) / math.sqrt(3.0),
    "roll_pitch": math.radians(0.2),
    "attitude": math.radians(0.5),
}
MODES = ("fixed", "weighted")
RPY_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")
ALL = (0, 1, 2, 3, 4, 5)
_FIXED_UNKNOWNS = {"roll_pitch": (0, 1, 2, 5), "attitude": (0, 1, 2)}
_ANGLE_ROWS = {"roll_pitch": (3, 4), "attitude": (3, 4, 5)}
_DEFAULT_ARRAYS: dict = {}


def kernel(robot: Robot) -> FastKinematics:
    """The scalar kinematics kernel of ``robot``: its cached, read-only
    :attr:`~cdpr_pin.model.robot.Robot.fast_kinematics` (built once per robot)."""
    return robot.fast_kinematics


def _sensor_list(values: Any, size: int, name: str) -> tuple[Any, ...]:
    """``(array, list)`` of a measurement vector (shape and finite values checked)."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(f"{name}: expected {size} numbers, got {values!r}") from exc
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


def standard_deviations(weights: Mapping[str, Any] | None, sizes: dict) -> dict:
    """Per-measurement standard deviations (arrays) from ``weights`` (dict of sd's or None)."""
    if weights is None:
        return {name: _default_std(name, size) for name, size in sizes.items()}
    unknown = sorted(set(weights) - set(SENSORS))
    if unknown:
        raise ConfigurationError(f"weights: unknown sensors {unknown}; use {SENSORS}")
    out = {}
    for name, size in sizes.items():
        try:
            sd = np.broadcast_to(np.asarray(weights.get(name, DEFAULT_STD[name]), float), (size,))
        except (TypeError, ValueError) as exc:
            raise ConfigurationError(
                f"weights[{name!r}]: expected a number or {size} numbers [m or rad]"
            ) from exc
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


def _channel_names(name: str, size: int) -> list[str]:
    """Log-style names of a block's rows: ``l_1..l_n``, ``sigma_1..``, ``roll``, ``pitch``
    (inclinometer), ``imu_roll``, ``imu_pitch``, ``imu_yaw`` (attitude)."""
    if name == "lengths":
        return [f"l_{i + 1}" for i in range(size)]
    if name == "swivel":
        return [f"sigma_{i + 1}" for i in range(size)]
    if name == "attitude":
        return ["imu_roll", "imu_pitch", "imu_yaw"]
    return ["roll", "pitch"]


class DKProblem:
    """Weighted least-squares DK problem ``min 1/2 ||r_w(x)||^2`` in RPY coordinates.

    Parameters
    ----------
    robot : the :class:`~cdpr_pin.model.robot.Robot` (any parametrization; only geometry used).
    lengths, swivel : (n,) measured lengths [m] / absolute swivel angles [rad], or None.
    roll_pitch : (2,) measured RPY roll and pitch [rad]; attitude : (3,) RPY roll, pitch, yaw.
    weights : dict of standard deviations by sensor name (scalars or one per measurement);
        missing entries take :data:`DEFAULT_STD`.
    roll_pitch_mode : "fixed" (measured angles imposed) or "weighted" (soft measurements).
    kinematics : the scalar kernel (default :func:`kernel` of the robot).
    """

    def __init__(
        self,
        robot: Robot,
        lengths: ArrayLike | None = None,
        swivel: ArrayLike | None = None,
        roll_pitch: ArrayLike | None = None,
        weights: Mapping[str, Any] | None = None,
        roll_pitch_mode: str = "fixed",
        kinematics: FastKinematics | None = None,
        attitude: ArrayLike | None = None,
    ) -> None:
        if roll_pitch_mode not in MODES:
            raise ConfigurationError(f"roll_pitch_mode must be one of {MODES}")
        n, self.robot = robot.n_cables, robot
        given = {"lengths": lengths, "swivel": swivel, "roll_pitch": roll_pitch}
        given["attitude"] = attitude
        sizes = {k: SIZES.get(k, n) for k, v in given.items() if v is not None}
        values = {k: _sensor_list(given[k], size, k)[0] for k, size in sizes.items()}
        self.lengths, self.swivel = values.get("lengths"), values.get("swivel")
        self.roll_pitch, self.attitude = values.get("roll_pitch"), values.get("attitude")
        self.sensors = tuple(sizes)  # all sensors used (fixed angles included)
        self._absent = tuple(k not in sizes for k in SENSORS)
        self.mode = roll_pitch_mode
        angle_sensors = [k for k in ("roll_pitch", "attitude") if k in sizes]
        if roll_pitch_mode == "fixed" and len(angle_sensors) == 2:
            raise ConfigurationError(
                "roll_pitch and attitude both given with roll_pitch_mode='fixed': impose one "
                "of them (give only one) or use roll_pitch_mode='weighted'"
            )
        self.fixed = angle_sensors[0] if roll_pitch_mode == "fixed" and angle_sensors else None
        self.fixed_tilt = self.fixed is not None
        self.unknowns = _FIXED_UNKNOWNS[self.fixed] if self.fixed else ALL
        self._unknown_index = np.array(self.unknowns)
        if self.fixed:
            sizes.pop(self.fixed)
        self.std = standard_deviations(weights, sizes)
        self.blocks, self.channels, start = [], [], 0
        for name, size in sizes.items():
            self.blocks.append(Block(name, slice(start, start + size), self.std[name]))
            self.channels += _channel_names(name, size)
            start += size
        self.channels = tuple(self.channels)
        self.n_measurements = start
        if start < len(self.unknowns):
            raise ConfigurationError(
                f"{start} measurement equations for {len(self.unknowns)} unknowns "
                f"({', '.join(self.sensors) or 'no sensors'}): give more sensors (e.g. "
                "roll_pitch or attitude)"
            )
        self.inv_std = np.concatenate([1.0 / self.std[b.name] for b in self.blocks])
        self.sensor_std = 1.0 / self.inv_std
        self.unknown_names = tuple(RPY_NAMES[i] for i in self.unknowns)
        self.position_index = [i for i, u in enumerate(self.unknowns) if u < 3]
        self.angle_index = [i for i, u in enumerate(self.unknowns) if u >= 3]
        self.kinematics = kinematics if kinematics is not None else kernel(robot)
        self._use_l, self._use_s = self.lengths is not None, self.swivel is not None
        self._use = (self._use_l, self._use_s)
        self._soft = [(b.name, _ANGLE_ROWS[b.name]) for b in self.blocks if b.name in SIZES]
        self._inv_std_col = self.inv_std[:, None]
        w = {b.name: (1.0 / b.std).tolist() for b in self.blocks}
        row_w = list(zip(w.get("lengths", [1.0] * n), w.get("swivel", [1.0] * n)))
        self._tilt_constants = self.kinematics.tilt_constants(row_w)
        angles = [b.rows for b in self.blocks if b.name != "lengths"]
        self._angle_rows = None if not angles else slice(angles[0].start, angles[-1].stop)
        self._set_lists()

    def _set_lists(self, lists: dict | None = None) -> None:
        """Measurements as Python lists for the scalar loops (``lists``: those already made,
        by sensor name)."""
        if lists is None:
            lists = {k: getattr(self, k).tolist() for k in SENSORS if getattr(self, k) is not None}
        self._meas_l, self._meas_s = lists.get("lengths", []), lists.get("swivel", [])
        self._meas = {k: lists[k] for k in SIZES if k in lists}
        self._fixed_angles = self._meas[self.fixed] if self.fixed else []
        self._tilted = None  # the fixed-tilt rows' constants, built on first use
        self._yaw_measured = (self._meas_l or None, self._meas_s or None)  # None if unused

    def with_measurements(
        self,
        lengths: ArrayLike | None = None,
        swivel: ArrayLike | None = None,
        roll_pitch: ArrayLike | None = None,
        attitude: ArrayLike | None = None,
    ) -> DKProblem:
        """The same problem (sensors, weights, mode) with new measurement values (cheap)."""
        absent = (lengths is None, swivel is None, roll_pitch is None, attitude is None)
        if absent != self._absent:
            raise ConfigurationError(f"this problem measures {self.sensors}: give exactly those")
        new = object.__new__(type(self))  # a shallow copy (copy.copy, without its overhead)
        new.__dict__.update(self.__dict__)
        n, lists = self.kinematics.n, {}
        if lengths is not None:
            new.lengths, lists["lengths"] = _sensor_list(lengths, n, "lengths")
        if swivel is not None:
            new.swivel, lists["swivel"] = _sensor_list(swivel, n, "swivel")
        if roll_pitch is not None:
            new.roll_pitch, lists["roll_pitch"] = _sensor_list(roll_pitch, 2, "roll_pitch")
        if attitude is not None:
            new.attitude, lists["attitude"] = _sensor_list(attitude, 3, "attitude")
        new._set_lists(lists)
        return new

    @cached_property
    def tilt_array(self) -> np.ndarray:
        """(n, 18) the fixed-tilt constants of :meth:`FastKinematics.tilt_constants` as an array
        (``a'_P, d_z, d_x, d_y, i, j, k, r, w_l, w_s``), for :mod:`cdpr_pin.dk.compiled`
        (built on first use; shared by the problems of :meth:`with_measurements`)."""
        return np.array([(*c[:4], *c[4]) for c in self._tilt_constants])

    def pose(self, x: ArrayLike) -> np.ndarray:
        """RPY pose (6,) of the unknowns x."""
        return np.array(self.pose_list(np.asarray(x, dtype=float).tolist()))

    def pose_list(self, x: list) -> list:
        """RPY pose (a list of 6 floats) of the unknowns x (a list)."""
        if self.fixed is None:
            return list(x)
        if self.fixed == "attitude":
            return [*x[:3], *self._fixed_angles]
        return [*x[:3], *self._fixed_angles, x[3]]

    def unknowns_of(self, zeta_rpy: ArrayLike) -> np.ndarray:
        """The unknowns x of an RPY pose (fixed angles ignored)."""
        return np.asarray(zeta_rpy, dtype=float)[self._unknown_index]

    def residual_jacobian(
        self, x: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Unweighted residual r (m,), weighted ``r_w = r / sd`` and ``J_w = d r_w / d x``."""
        M = self.weighted_stacked(np.asarray(x, dtype=float).tolist())
        rw = M[:, -1].copy()
        return rw / self.inv_std, rw, M[:, :-1]

    def weighted_stacked(self, x: list) -> np.ndarray:
        """``[J_w | r_w]`` (m, k + 1) at the unknowns ``x`` (a list of k floats): rows divided
        by the standard deviations."""
        kin = self.kinematics
        if self.fixed and self._tilted is None:
            self._tilted = kin.tilt_with(*self._fixed_angles[:2], self._tilt_constants)
        if self.fixed == "roll_pitch":
            flat = kin.yaw_rows(x, self._tilted, *self._yaw_measured)
            return np.fromiter(flat, float, len(flat)).reshape(-1, 5)
        if self.fixed == "attitude":
            flat = kin.yaw_rows([*x, self._fixed_angles[2]], self._tilted, *self._yaw_measured)
            return np.fromiter(flat, float, len(flat)).reshape(-1, 5)[:, [0, 1, 2, 4]]
        L, S, JL, JS = kin.rows(x, self._use_l, self._use_s)
        res = [a - b for a, b in zip(L, self._meas_l)]
        res += [_PI - (_PI - a + b) % _TWO_PI for a, b in zip(S, self._meas_s)]  # wrapped
        rows = JL + JS
        for name, idx in self._soft:
            res += [_PI - (_PI - x[i] + b) % _TWO_PI for i, b in zip(idx, self._meas[name])]
            rows += [tuple(1.0 if c == i else 0.0 for c in range(6)) for i in idx]
        A = np.empty((self.n_measurements, 7))
        A[:, :6], A[:, 6] = rows, res
        A *= self._inv_std_col
        return A

    def curvature_bound(self, x: list, v: tuple[float, float], w: tuple[float, float]) -> float:
        """Upper bound on ``||d/dt J_w(x' + t w) v||`` for ``0 <= t <= 1`` and segment ends
        within ``w`` of the unknowns ``x`` (a list; ``v``, ``w``: the norms of the position
        and angle parts of the directions; :meth:`FastKinematics.yaw_curvature_bound`); inf
        without a fixed tilt."""
        if not self.fixed:
            return math.inf
        if self._tilted is None:
            self._tilted = self.kinematics.tilt_with(*self._fixed_angles[:2], self._tilt_constants)
        if self.fixed == "attitude":  # yaw imposed: no yaw component
            x = [*x, self._fixed_angles[2]]
        return self.kinematics.yaw_curvature_bound(x, self._tilted, v, w, *self._use)

    def weighted_residual(self, x: ArrayLike) -> np.ndarray:
        """``r_w(x)`` only (no Jacobian), e.g. for probes and finite-difference baselines."""
        zeta = self.pose_list(np.asarray(x, dtype=float).tolist())
        L, S, _, _ = self.kinematics.rows(zeta, self._use_l, self._use_s, False)
        vals, meas = L + S, self._meas_l + self._meas_s
        for name, idx in self._soft:
            vals += [zeta[i] for i in idx]
            meas += self._meas[name]
        r = np.array(vals) - np.array(meas)
        if self._angle_rows is not None:
            r[self._angle_rows] = wrap_angle(r[self._angle_rows])
        return r * self.inv_std

    def split(self, vector: NDArray[np.float64]) -> dict:
        """Per-sensor views of a stacked residual vector."""
        return {b.name: vector[b.rows] for b in self.blocks}


def measurement_arrays(n_cables: int, **arrays: Any) -> tuple[int, dict]:
    """``(N, {sensor: (N, size) array})`` of the given sample arrays, shapes checked."""
    given = {k: v for k, v in arrays.items() if v is not None}
    if not given:
        raise ConfigurationError("no measurements given (lengths, swivel, roll_pitch, attitude)")
    sizes = {len(np.asarray(a)) for a in given.values()}
    if len(sizes) != 1:
        raise ConfigurationError(f"measurement arrays have different numbers of samples {sizes}")
    n_samples, out = sizes.pop(), {}
    for name, arr in given.items():
        arr = np.asarray(arr, dtype=float)
        size = SIZES.get(name, n_cables)
        if arr.shape != (n_samples, size):
            raise ConfigurationError(
                f"{name}: expected shape ({n_samples}, {size}), got {arr.shape}"
            )
        out[name] = arr
    return n_samples, out
