"""Starting point of the dynamic fit: l0, sigma0, length changes and every sample's pose.

* ``"kinematic"`` (default): the kinematic self-calibration of the same log
  (:func:`cdpr_pin.calibration.calibrate` with ``ml_inclinometer`` when the log has
  inclinometers, else ``ml_absolute`` / ``ml_incremental``), or a kinematic
  :class:`~cdpr_pin.calibration.CalibrationResult` given by the caller;
* ``"guess"`` (and always without swivel encoders, where no kinematic method applies): the
  guessed l0, every sample's roll and pitch from the inclinometer, its controlled
  coordinates from the lengths (:func:`~cdpr_pin.model.length_fit.fit_controlled`), refined
  on the swivel angles where there are some; sigma0 as the circular mean of
  ``sigma(zeta_k) - dsigma_k``.

Each swing's initial state is then the pose of its first sample and the rate of a quadratic
fit to its first poses (:func:`swing_start_states`), put on the manifold by the chart.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.model.length_fit import fit_controlled
from cdpr_pin.model.platform import Platform

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from cdpr_pin.calibration.dynamic.problem import DynamicOptions
    from cdpr_pin.calibration.problem import NoiseModel
    from cdpr_pin.experiments.logs import MeasurementLog
    from cdpr_pin.model.robot import Robot

FIT_SAMPLES = 7  # poses of the quadratic fit of a swing's initial rate


@dataclass(frozen=True)
class Start:
    """Starting point: l0 (n,), sigma0 (n,) or None, length changes (K, n), poses (N, 6)."""

    l0: np.ndarray
    sigma0: np.ndarray | None
    deltas: np.ndarray
    poses: np.ndarray
    method: str
    elapsed: float
    result: object = None  # the kinematic CalibrationResult, if any


def kinematic_method(options: DynamicOptions) -> str | None:
    """The kinematic method for the (resolved) options' channels, None without swivel."""
    if options.swivel == "none":
        return None
    if options.inclinometer != "none":
        return "ml_inclinometer"
    return "ml_absolute" if options.swivel == "absolute" else "ml_incremental"


def _check_lengths(robot: Robot, value: ArrayLike) -> np.ndarray:
    l0 = np.asarray(value, dtype=float)
    if l0.shape != (robot.n_cables,) or not np.all(np.isfinite(l0)) or np.any(l0 <= 0):
        raise ConfigurationError(f"initial: expected {robot.n_cables} positive lengths [m]")
    return l0


def start_from(
    robot: Robot,
    log: MeasurementLog,
    options: DynamicOptions,
    noise: NoiseModel,
    initial: object = None,
) -> Start:
    """The starting point (module docstring); ``initial`` None, a kinematic
    CalibrationResult or a guess of l0 (n,) [m] (default: the lengths at the home pose)."""
    from cdpr_pin.calibration import calibrate

    t0 = time.perf_counter()
    if hasattr(initial, "poses") and hasattr(initial, "initial_lengths"):
        return Start(
            np.array(initial.initial_lengths, dtype=float),
            None if initial.sigma0 is None else np.array(initial.sigma0, dtype=float),
            np.array(initial.segment_length_changes, dtype=float),
            np.array(initial.poses, dtype=float),
            str(getattr(initial, "method", "kinematic")),
            float(getattr(initial, "elapsed", 0.0)),
            initial,
        )
    if initial is None:
        l0 = robot.inverse_kinematics(robot.home_pose).lengths
    else:
        l0 = _check_lengths(robot, initial)
    method = kinematic_method(options)
    if method is None or options.start == "guess":
        return guess_start(robot, log, options, noise, l0, t0)
    res = calibrate(
        robot, log, method, initial_lengths=None if initial is None else l0, noise=noise
    )
    return Start(
        res.initial_lengths.copy(),
        None if res.sigma0 is None else res.sigma0.copy(),
        res.segment_length_changes.copy(),
        res.poses.copy(),
        method,
        time.perf_counter() - t0,
        res,
    )


def _circular_mean(angles: np.ndarray) -> np.ndarray:
    return np.arctan2(np.sin(angles).mean(axis=0), np.cos(angles).mean(axis=0))


def guess_start(
    robot: Robot,
    log: MeasurementLog,
    options: DynamicOptions,
    noise: NoiseModel,
    l0: np.ndarray,
    t0: float | None = None,
) -> Start:
    """Start from the guessed lengths ``l0`` (n,) and the inclinometer (module docstring)."""
    from cdpr_pin.calibration.guess import fit_poses

    t0 = time.perf_counter() if t0 is None else t0
    segments = log.segments
    n = robot.n_cables
    dl = log.segment_length_changes() if log.length_changes is not None else np.zeros((1, n))
    dl = dl - dl[0]  # relative to the log's first swing
    index = np.empty(log.n_samples, dtype=int)
    for k, rows in enumerate(segments):
        index[rows] = k
    lengths = l0 + dl[index]
    centres = fit_controlled(robot, np.tile(robot.home_pose, (len(segments), 1)), l0 + dl,
                             max_step=0.2, max_halvings=6).zeta  # fmt: skip
    poses = centres[index]
    if options.inclinometer != "none":
        poses[:, 3:5] = log.roll_pitch
    poses = fit_controlled(robot, poses, lengths, max_step=0.2, max_halvings=6).zeta
    sigma0, swivel = None, None
    if options.swivel == "absolute":
        swivel = log.swivel
    elif options.swivel == "incremental":
        inc = log.swivel_increments if log.swivel_increments is not None else log.swivel
        inc = inc - inc[0]
        sigma0 = _circular_mean(robot.inverse_kinematics_batch(poses).swivel - inc)
        swivel = inc + sigma0
    if swivel is not None:
        fixed = options.inclinometer != "none"
        poses = fit_poses(robot, poses, swivel, lengths, noise.swivel_sd, 1e-4, fixed)
        if sigma0 is not None:
            sigma0 = _circular_mean(robot.inverse_kinematics_batch(poses).swivel - inc)
    return Start(l0.copy(), sigma0, dl, poses, "guess", time.perf_counter() - t0, None)


def swing_start_states(
    robot: Robot, log: MeasurementLog, poses: np.ndarray, fit_samples: int = FIT_SAMPLES
) -> np.ndarray:
    """States (K, 13) at each swing's first sample: its pose and the body twist of a
    quadratic fit to the poses of its first ``fit_samples`` samples."""
    out = []
    for rows in log.segments:
        zeta = poses[rows[:fit_samples]]
        t = log.t[rows[:fit_samples]] - log.t[rows[0]]
        zeta_dot = np.polyfit(t, np.unwrap(zeta, axis=0), min(2, len(t) - 1))[-2]  # at t = 0
        R = robot.orientation.matrix(zeta[0, 3:])
        v = np.concatenate([zeta_dot[:3], robot.orientation.H(zeta[0, 3:]) @ zeta_dot[3:]])
        out.append(np.concatenate([robot.configuration(zeta[0]), Platform.body_velocity(R, v)]))
    return np.array(out)
