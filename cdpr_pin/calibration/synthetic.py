"""Kinematically consistent synthetic free-swing logs for tests, examples and benchmarks.

Per segment: a centre pose, the lengths there (inverse kinematics, Eq. 2.23), roll and
pitch moving as two damped sinusoids, the controlled coordinates solved from the length
equations; sampled at 1/dt. The thesis noise (uniform swivel errors, uniform length-change
errors per segment, Gaussian inclinometer errors) is added on request. This is not a
dynamic simulation (see :mod:`cdpr_pin.simulation` for that): it only has to lie on the
constant-length manifold of each segment, which is all the calibration equations use.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.guess import solve_controlled
from cdpr_pin.calibration.problem import NoiseModel
from cdpr_pin.experiments.logs import MeasurementLog

if TYPE_CHECKING:
    from cdpr_pin.experiments.logs import MeasurementLog
    from cdpr_pin.model.robot import Robot

# Swing centres (offsets from the home pose [m]) of the thesis's Figs. 3.1-3.9.
CONFIG_CENTRES = {
    "P0": [(0.0, 0.0, 0.0)],
    "A": [(0.0, 0.0, 0.0), (0.0, 0.0, 0.2), (0.0, 0.0, -0.2)],
    "B": [(0.0, 0.0, 0.0), (0.4, 0.0, 0.0), (-0.4, 0.0, 0.0)],
    "C": [(0.0, 0.0, 0.0)]
    + [(x, y, -0.3) for x, y in ((0, 0), (0.4, 0.3), (0.4, -0.3), (-0.4, -0.3), (-0.4, 0.3))],
    "D": [(0.0, 0.0, 0.0)]
    + [
        (x, y, z)
        for z in (-0.2, -0.4)
        for x, y in ((0, 0), (0.4, 0.3), (0.4, -0.3), (-0.4, -0.3), (-0.4, 0.3))
    ],
}
THESIS_NOISE = NoiseModel()
SWING_AMPLITUDE = np.radians(8.0)  # [rad] of roll and pitch
CONFIG_SAMPLES = {"P0": 500, "A": 600, "B": 600, "C": 1200, "D": 2200}


@dataclass(frozen=True)
class SyntheticTruth:
    """Ground truth of a synthetic log (for scoring only; never given to the solver)."""

    poses: np.ndarray  # (N, 6)
    initial_lengths: np.ndarray  # (n,) lengths of segment 0 [m]
    segment_lengths: np.ndarray  # (S, n)
    initial_swivel: np.ndarray  # (n,) swivel angles at row 0 [rad]


def swing_poses(robot: Robot, centre: np.ndarray, n_samples: int, dt: float, amplitude: float,
                rng: np.random.Generator,
                damping: float = 0.3) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Poses (n_samples, 6) swinging about ``centre`` at constant lengths, and the lengths."""
    lengths = robot.inverse_kinematics(centre).lengths
    t = np.arange(n_samples) * dt
    freq = rng.uniform(0.6, 1.4, 2)  # [Hz]
    phase = rng.uniform(0, 2 * np.pi, 2)
    decay = np.exp(-damping * t)
    poses = np.tile(centre, (n_samples, 1))
    target = np.broadcast_to(lengths, (n_samples, len(lengths)))
    for scale in (0.25, 0.5, 0.75, 1.0):  # continuation in the swing amplitude
        for j, col in enumerate(robot.free):
            wave = np.sin(2 * np.pi * freq[j] * t + phase[j])
            poses[:, col] = centre[col] + scale * amplitude * decay * wave
        poses = solve_controlled(robot, poses, target, strict=scale == 1.0)
    return poses, lengths


def make_log(
    robot: Robot,
    config: str = "C",
    seed: int = 0,
    noise: NoiseModel | None = THESIS_NOISE,
    swivel: str = "incremental",
    inclinometers: bool = True,
    n_samples: int | None = None,
    dt: float = 0.01,
    amplitude: float = SWING_AMPLITUDE,
) -> tuple[MeasurementLog, SyntheticTruth]:
    """A synthetic log of one thesis configuration and its ground truth.

    Parameters
    ----------
    config : "P0", "A", "B", "C", "D" or a list of centre offsets (m) from the home pose.
    noise : thesis noise model, or None for exact data.
    swivel : "incremental" (dsigma columns) or "absolute" (sigma columns).
    n_samples : total number of samples (default: the thesis's lambda of the config).
    """
    rng = np.random.default_rng(seed)
    offsets = CONFIG_CENTRES[config] if isinstance(config, str) else config
    total = n_samples or CONFIG_SAMPLES.get(config, 200 * len(offsets))
    per = np.full(len(offsets), total // len(offsets))
    per[: total % len(offsets)] += 1
    poses, seg, seg_lengths = [], [], []
    for s, (off, count) in enumerate(zip(offsets, per)):
        centre = robot.home_pose.copy()
        centre[:3] += off
        p, l = swing_poses(robot, centre, int(count), dt, amplitude, rng)
        poses.append(p)
        seg.append(np.full(int(count), s))
        seg_lengths.append(l)
    poses, seg, seg_lengths = np.vstack(poses), np.concatenate(seg), np.array(seg_lengths)
    ik = robot.inverse_kinematics_batch(poses)
    n = robot.n_cables
    t = np.arange(len(poses)) * dt + seg * 5.0  # 5 s between segments
    dl = seg_lengths - seg_lengths[0]
    rp = poses[:, 3:5].copy()
    sw = ik.swivel.copy()
    if noise is not None:
        sw += rng.uniform(-noise.swivel_amplitude, noise.swivel_amplitude, sw.shape)
        e = noise.length_change_amplitude
        dl[1:] += rng.uniform(-e, e, dl[1:].shape)
        rp += rng.normal(0.0, noise.inclinometer_sd, rp.shape)
    kwargs = {"swivel": sw} if swivel == "absolute" else {"swivel_increments": sw - ik.swivel[0]}
    log = MeasurementLog(
        t=t,
        segment=seg,
        length_changes=dl[seg],
        roll_pitch=rp if inclinometers else None,
        comments=(f"synthetic swing, config {config}, seed {seed}, {n} cables",),
        **kwargs,
    )
    return log, SyntheticTruth(poses, seg_lengths[0], seg_lengths, ik.swivel[0])
