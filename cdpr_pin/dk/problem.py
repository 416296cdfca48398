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

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.kinematics.fast import LeanKinematics
from cdpr_pin.kinematics.spatial import wrap_angle

_PI, _TWO_PI = math.pi, 2.0 * math.pi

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
