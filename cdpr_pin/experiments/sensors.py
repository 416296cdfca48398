"""Sensor models of the thesis (Sec. 3.1.2, 3.3.2) with seeded noise (numpy ``Generator``).

- Absolute swivel encoders: ``sigma + e``, ``e ~ U[-a, a]`` (thesis a = 0.5 deg).
- Incremental swivel encoders (Eq. 3.1): ``dsigma_k = sigma_k - sigma_0 + e_k``, increments
  since the first sample (``e_0 = 0``: the counter is reset there); the offset ``sigma_0``,
  the true swivel angle at the first sample, is unknown to the estimator.
- Incremental winch encoders: the cable-length change of each segment (swing centre)
  relative to segment 0, ``L_k - L_0 + e_k``, ``e_k ~ U[-a, a]`` (thesis 4 mm), 0 in segment 0.
- Inclinometers: roll and pitch in the RPY sense (``R = Rz(yaw) Ry(pitch) Rx(roll)``,
  whatever the robot's parametrization: only they fix the gravity direction in the
  platform frame, docs/conventions.md), plus Gaussian noise (thesis standard deviation 0.2 deg).
  ``inclinometer_model="ideal"`` (the thesis's assumption, Sec. 3.3) reads the true angles;
  ``"accelerometer"`` models what a static inclinometer really senses on a swinging
  platform: the specific force ``f = R^T (a_S - g)`` at its mounting point S, whose
  direction is taken for "up" (``roll = atan2(f_y, f_z)``, ``pitch = atan2(-f_x,
  hypot(f_y, f_z))``). During a swing of a few degrees at ~2 Hz the accelerations reach a
  few percent of g, i.e. errors of the order of a degree, well above the 0.2 deg noise.

- Optional (not in the thesis): absolute winch lengths ``l_i`` per row (locked length plus
  ``N(0, length_sd^2)``) and load cells ``tau_i`` (true tension plus
  ``N(0, load_cell_sd^2)``), the extra columns of docs/log_format.md.

"Random error of maximum amplitude e" in the thesis is read as uniform in [-e, e].
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.experiments.logs import MeasurementLog
from cdpr_pin.kinematics import complex_step as cs
from cdpr_pin.kinematics.orientation import get as get_orientation
from cdpr_pin.kinematics.spatial import cross, wrap_angle
from cdpr_pin.model.validation import is_real

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


DEG = np.pi / 180.0
ENCODER_TYPES = ("absolute", "incremental")
INCLINOMETER_MODELS = ("ideal", "accelerometer")


def _uniform(rng: np.random.Generator, amplitude: Any, shape: Any) -> Any:
    if not is_real(amplitude) or amplitude < 0 or not np.isfinite(amplitude):
        raise ConfigurationError(f"error amplitude must be finite and >= 0, got {amplitude}")
    return rng.uniform(-amplitude, amplitude, shape) if amplitude > 0 else np.zeros(shape)


def absolute_swivel(
    sigma: NDArray[np.float64], amplitude: float, rng: np.random.Generator
) -> np.ndarray:
    """Absolute encoder readings (N, n) [rad] of true swivel angles ``sigma`` (N, n)."""
    sigma = np.asarray(sigma, dtype=float)
    return sigma + _uniform(rng, amplitude, sigma.shape)


def incremental_swivel(
    sigma: NDArray[np.float64], amplitude: float, rng: np.random.Generator
) -> np.ndarray:
    """Increments since the first sample (N, n) [rad] (Eq. 3.1), unwrapped in time."""
    sigma = np.unwrap(np.asarray(sigma, dtype=float), axis=0)
    noise = _uniform(rng, amplitude, sigma.shape)
    noise[0] = 0.0
    return sigma - sigma[0] + noise


def winch_length_changes(
    segment_lengths: NDArray[np.float64], amplitude: float, rng: np.random.Generator
) -> np.ndarray:
    """Measured length changes (K, n) [m] of K segments relative to segment 0."""
    L = np.asarray(segment_lengths, dtype=float)
    noise = _uniform(rng, amplitude, L.shape)
    noise[0] = 0.0
    return L - L[0] + noise


def roll_pitch(R_WP: ArrayLike) -> np.ndarray:
    """True roll and pitch (N, 2) [rad] (RPY sense) of platform rotations (N, 3, 3)."""
    return get_orientation("rpy").from_matrix(np.asarray(R_WP))[..., :2]


def inclinometers(R_WP: ArrayLike, sd: float, rng: np.random.Generator) -> np.ndarray:
    """Inclinometer readings (N, 2) [rad]: roll and pitch plus N(0, sd^2) noise."""
    if not is_real(sd) or sd < 0 or not np.isfinite(sd):
        raise ConfigurationError(f"inclinometer standard deviation must be >= 0, got {sd!r}")
    rp = roll_pitch(R_WP)
    return rp + (rng.normal(0.0, sd, rp.shape) if sd > 0 else 0.0)


def specific_force_angles(f_P: NDArray) -> np.ndarray:
    """Roll and pitch (..., 2) [rad] an inclinometer takes for the tilt when it senses the
    specific force ``f_P`` (..., 3) (platform axes, taken for "up"): ``roll = atan2(f_y,
    f_z)``, ``pitch = atan2(-f_x, hypot(f_y, f_z))``. At rest ``f_P = -R^T g`` and these are
    the true roll and pitch. Complex-step safe (:mod:`cdpr_pin.kinematics.complex_step`)."""
    fx, fy, fz = f_P[..., 0], f_P[..., 1], f_P[..., 2]
    return np.stack([cs.atan2(fy, fz), cs.atan2(-fx, cs.hypot(fy, fz))], axis=-1)


def imu_attitude(R_WP: ArrayLike, sd: float, rng: np.random.Generator) -> np.ndarray:
    """IMU (AHRS) readings (N, 3) [rad]: the RPY roll, pitch and yaw of platform rotations
    (N, 3, 3) plus N(0, sd^2) noise per angle (the ``attitude`` sensor of the DK), yaw wrapped
    to (-pi, pi]."""
    if not is_real(sd) or sd < 0 or not np.isfinite(sd):
        raise ConfigurationError(f"IMU standard deviation must be >= 0, got {sd!r}")
    rpy = get_orientation("rpy").from_matrix(np.asarray(R_WP))
    noisy = rpy + (rng.normal(0.0, sd, rpy.shape) if sd > 0 else 0.0)
    return wrap_angle(noisy)


def specific_force_tilt(
    R_WP: NDArray,
    v_body: NDArray,
    v_body_dot: NDArray,
    p_PS: ArrayLike,
    gravity: ArrayLike,
) -> np.ndarray:
    """Roll and pitch (..., 2) [rad] an accelerometer at ``p_PS`` (3,) [m] (platform frame)
    takes for the tilt: :func:`specific_force_angles` of ``f_P = R^T (a_S - g)``.

    ``a_S = R (v_dot + omega x v + alpha x s + omega x (omega x s))`` is the classical
    acceleration of S from the body twist ``v_body = [v; omega]`` (..., 6) and its derivative
    (rotations ``R_WP`` (..., 3, 3)). Complex-step safe.
    """
    v, w = v_body[..., :3], v_body[..., 3:]
    vd, wd = v_body_dot[..., :3], v_body_dot[..., 3:]
    s = np.asarray(p_PS, dtype=float)
    a_body = vd + cross(w, v) + cross(wd, s) + cross(w, cross(w, s))
    f = a_body - np.einsum("...ji,j->...i", R_WP, np.asarray(gravity, dtype=float))
    return specific_force_angles(f)


def sample_indices(
    t: NDArray[np.float64], rate: float, count: int, start: float = 0.0
) -> np.ndarray:
    """Indices of ``count`` samples at ``rate`` [Hz] from ``start`` in a uniform time grid ``t``.

    The sampling period must be a multiple of the grid step (no interpolation).
    """
    t = np.asarray(t, dtype=float)
    if rate <= 0 or count < 1:
        raise ConfigurationError(f"need rate > 0 and count >= 1, got {rate}, {count}")
    dt = t[1] - t[0] if len(t) > 1 else 1.0 / rate
    stride = 1.0 / (rate * dt)
    if abs(stride - round(stride)) > 1e-6:
        raise ConfigurationError(f"sampling period 1/{rate} s is not a multiple of dt = {dt} s")
    first = round((start - t[0]) / dt)
    idx = first + round(stride) * np.arange(count)
    if idx[-1] >= len(t) or first < 0:
        raise ConfigurationError(
            f"{count} samples at {rate} Hz from t = {start} s need {idx[-1] * dt:.3f} s of motion"
        )
    return idx


@dataclass(frozen=True)
class SensorSuite:
    """The sensors of an experiment and their noise (SI units; thesis values by default).

    ``encoders``: ``"incremental"`` (``dsigma_i`` columns) or ``"absolute"`` (``sigma_i``);
    ``swivel_error`` [rad] and ``length_error`` [m] are uniform amplitudes;
    ``inclinometer_sd`` [rad] (None: no inclinometers); ``winch_encoders``: write ``dl_i``;
    ``inclinometer_model``: ``"ideal"`` or ``"accelerometer"`` (at ``inclinometer_position``
    in P [m], default the COG), see the module docstring; ``length_sd`` [m] (None: no
    ``l_i`` columns) and ``load_cell_sd`` [N] (None: no ``tau_i`` columns) add per-row
    absolute lengths and tensions.
    """

    encoders: str = "incremental"
    swivel_error: float = 0.5 * DEG
    length_error: float = 0.004
    inclinometer_sd: float | None = 0.2 * DEG
    winch_encoders: bool = True
    inclinometer_model: str = "ideal"
    inclinometer_position: tuple | None = None
    length_sd: float | None = None
    load_cell_sd: float | None = None

    def __post_init__(self) -> None:
        for name in ("swivel_error", "length_error", "inclinometer_sd", "length_sd",
                     "load_cell_sd"):  # fmt: skip
            value = getattr(self, name)
            optional = name not in ("swivel_error", "length_error")
            if (value is None and optional) or (is_real(value) and 0 <= value < np.inf):
                continue
            raise ConfigurationError(
                f"sensors.{name}: expected a number >= 0 (SI units){' or null' * optional}, "
                f"got {value!r}"
            )
        if not isinstance(self.winch_encoders, bool):
            raise ConfigurationError(
                f"sensors.winch_encoders: expected true or false, got {self.winch_encoders!r}"
            )
        position = self.inclinometer_position
        if position is not None and (
            not isinstance(position, (list, tuple)) or len(position) != 3
            or not all(is_real(v) and np.isfinite(v) for v in position)
        ):  # fmt: skip
            raise ConfigurationError(
                f"sensors.inclinometer_position: expected 3 numbers [m], got {position!r}"
            )
        if self.encoders not in ENCODER_TYPES:
            raise ConfigurationError(f"encoders must be one of {ENCODER_TYPES}: {self.encoders!r}")
        if self.inclinometer_model not in INCLINOMETER_MODELS:
            raise ConfigurationError(
                f"inclinometer_model must be one of {INCLINOMETER_MODELS}: "
                f"{self.inclinometer_model!r}"
            )

    @classmethod
    def from_dict(cls, data: dict | None) -> SensorSuite:
        if data is not None and not isinstance(data, dict):
            raise ConfigurationError(f"sensors: expected a mapping, got {data!r}")
        data = dict(data or {})
        allowed = set(cls.__dataclass_fields__)
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise ConfigurationError(f"sensors: unknown keys {unknown}; allowed {sorted(allowed)}")
        return cls(**data)

    def measure(
        self,
        robot: Robot,
        t: ArrayLike,
        segment: ArrayLike,
        zeta: NDArray[np.float64],
        segment_lengths: NDArray[np.float64],
        rng: np.random.Generator,
        comments: Sequence[str] = (),
        motion: Any = None,
        tensions: NDArray[np.float64] | None = None,
    ) -> MeasurementLog:
        """A :class:`MeasurementLog` of true poses ``zeta`` (N, 6) sampled at times ``t``.

        ``segment`` (N,) indexes the rows of ``segment_lengths`` (K, n) [m]. ``motion`` =
        (v_body, v_body_dot) (N, 6) each, needed by the accelerometer inclinometer model;
        ``tensions`` (N, n) [N], needed by the load cells.
        """
        zeta = np.asarray(zeta, dtype=float)
        sigma = robot.inverse_kinematics_batch(zeta).swivel
        swivel = increments = dl = rp = None
        if self.encoders == "absolute":
            swivel = absolute_swivel(sigma, self.swivel_error, rng)
        else:
            increments = incremental_swivel(sigma, self.swivel_error, rng)
        if self.winch_encoders:
            dl = winch_length_changes(segment_lengths, self.length_error, rng)[segment]
        if self.inclinometer_sd is not None:
            rp = self._inclinometers(robot, zeta, motion, rng)
        extra = self._winch_and_load_cells(segment_lengths, segment, tensions, rng)
        return MeasurementLog(
            t=np.asarray(t, dtype=float),
            segment=np.asarray(segment, dtype=int),
            swivel=swivel,
            swivel_increments=increments,
            length_changes=dl,
            roll_pitch=rp,
            comments=tuple(comments),
            **extra,
        )

    def _winch_and_load_cells(
        self, segment_lengths: Any, segment: Any, tensions: Any, rng: np.random.Generator
    ) -> dict:
        out = {}
        if self.length_sd is not None:
            L = np.asarray(segment_lengths, dtype=float)[segment]
            out["lengths"] = L + (rng.normal(0.0, self.length_sd, L.shape) if self.length_sd else 0)
        if self.load_cell_sd is not None:
            if tensions is None:
                raise ConfigurationError("load cells (load_cell_sd) need the true tensions")
            tau = np.asarray(tensions, dtype=float)
            sd = self.load_cell_sd
            out["tensions"] = tau + (rng.normal(0.0, sd, tau.shape) if sd else 0.0)
        return out

    def _inclinometers(
        self, robot: Robot, zeta: NDArray[np.float64], motion: Any, rng: np.random.Generator
    ) -> Any:
        R = robot.orientation.matrix(zeta[:, 3:])
        if self.inclinometer_model == "ideal":
            return inclinometers(R, self.inclinometer_sd, rng)
        if motion is None:
            raise ConfigurationError("the accelerometer inclinometer model needs the motion")
        where = self.inclinometer_position
        p_PS = robot.platform.p_PG if where is None else np.asarray(where, dtype=float)
        rp = specific_force_tilt(R, motion[0], motion[1], p_PS, robot.platform.gravity)
        return rp + (rng.normal(0.0, self.inclinometer_sd, rp.shape) if self.inclinometer_sd else 0)

    def describe(self) -> str:
        parts = [f"{self.encoders} swivel encoders +-{self.swivel_error / DEG:g} deg (uniform)"]
        if self.winch_encoders:
            parts.append(f"winch encoders +-{self.length_error * 1e3:g} mm (uniform)")
        if self.inclinometer_sd is not None:
            parts.append(
                f"{self.inclinometer_model} inclinometers sd {self.inclinometer_sd / DEG:g} deg"
                " (Gaussian)"
            )
        if self.length_sd is not None:
            parts.append(f"absolute winch lengths sd {self.length_sd * 1e3:g} mm")
        if self.load_cell_sd is not None:
            parts.append(f"load cells sd {self.load_cell_sd:g} N")
        return "; ".join(parts)
