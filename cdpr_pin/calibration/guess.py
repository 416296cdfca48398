"""Initial guess of the calibration unknowns from the log and the nominal geometry only.

Never from a ground truth: the initial lengths default to the inverse kinematics of the
robot's nominal home pose (the workspace centre), the segment lengths follow from the
measured length changes, every sample starts at the pose that has these lengths with
roll and pitch from the inclinometers (or zero), then a few batched Gauss-Newton steps fit
each pose to its swivel angles and lengths (per-sample direct kinematics). With incremental
encoders the swivel offsets sigma^0 are estimated as the circular mean of
``sigma(zeta_k) - dsigma^k`` in between.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.problem import Data, Formulation, Layout, pack
from cdpr_pin.exceptions import ConvergenceError
from cdpr_pin.model.length_fit import fit_controlled

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from cdpr_pin.model.robot import Robot


def solve_controlled(
    robot: Robot,
    poses: ArrayLike,
    lengths: ArrayLike,
    iterations: int = 20,
    tol: float = 1e-12,
    strict: bool = True,
) -> np.ndarray:
    """Adjust the controlled coordinates of ``poses`` (N, 6) so that l(zeta) = ``lengths``.

    :func:`~cdpr_pin.model.length_fit.fit_controlled` (Eq. 2.92, free coordinates held, steps
    of at most 0.2 per coordinate). Raises :class:`ConvergenceError` if some pose does not
    reach ``1e3 tol`` [m] (``strict``); otherwise returns the last iterate (a guess only).
    """
    fit = fit_controlled(robot, poses, lengths, tol=tol, max_iter=iterations, max_step=0.2,
                         max_halvings=6)  # fmt: skip
    worst = float(np.max(fit.residual))
    if strict and not worst < 1e3 * tol:
        raise ConvergenceError(f"lengths not reached (worst error {worst:.3g} m)", fit)
    return fit.zeta


def fit_poses(robot: Robot, poses: ArrayLike, swivel: np.ndarray, lengths: np.ndarray,
              swivel_sd: float, length_sd: float, free_fixed: bool,
              iterations: int = 8) -> np.ndarray:  # fmt: skip
    """Per-sample weighted Gauss-Newton of the pose on ``[sigma; l]`` (Eqs. 2.10, 2.23)."""
    poses = np.array(poses, dtype=float)
    cols = list(robot.controlled) if free_fixed else list(range(6))
    w = np.concatenate(
        [np.full(robot.n_cables, 1 / swivel_sd), np.full(robot.n_cables, 1 / length_sd)]
    )
    for _ in range(iterations):
        ik, jac = robot.kinematics_batch(poses, check=False)
        ds = (swivel - ik.swivel + np.pi) % (2 * np.pi) - np.pi
        r = np.concatenate([ds, lengths - ik.lengths], axis=1) * w
        J = np.concatenate([jac.swivel, jac.lengths], axis=1)[..., cols] * w[:, None]
        JT = np.swapaxes(J, 1, 2)
        step = np.linalg.solve(JT @ J + 1e-9 * np.eye(len(cols)), (JT @ r[..., None]))[..., 0]
        poses[:, cols] += np.clip(step, -0.1, 0.1)
    return poses


def circular_mean(angles: np.ndarray, axis: int = 0) -> np.ndarray:
    return np.arctan2(np.sin(angles).mean(axis), np.cos(angles).mean(axis))


def initial_guess(robot: Robot, data: Data, layout: Layout, formulation: Formulation,
                  initial_lengths: ArrayLike | None = None,
                  rounds: int = 4) -> np.ndarray:  # fmt: skip
    """X_guess (layout.size,) from the data, the nominal home pose and ``initial_lengths``."""
    if initial_lengths is None:
        initial_lengths = robot.inverse_kinematics(robot.home_pose).lengths
    l0 = np.asarray(initial_lengths, dtype=float)
    lengths = l0 + data.segment_dl[data.segment_index]
    poses = np.tile(robot.home_pose, (layout.n_samples, 1))
    fixed = data.roll_pitch is not None and (
        formulation.fixed_roll_pitch or formulation.inclinometer_residuals
    )
    poses[:, 3:5] = data.roll_pitch if fixed else 0.0
    centres = np.array([lengths[data.segment_index == s][0] for s in range(layout.n_segments)])
    start = solve_controlled(
        robot, np.tile(robot.home_pose, (layout.n_segments, 1)), centres, strict=False
    )
    poses[:, list(robot.controlled)] = start[data.segment_index][:, list(robot.controlled)]
    poses = solve_controlled(robot, poses, lengths, strict=False)
    noise = formulation.noise
    sigma0 = None
    for _ in range(rounds if layout.has_sigma0 else 1):  # alternate sigma^0 and the poses
        swivel = data.swivel
        if layout.has_sigma0:
            sigma0 = circular_mean(robot.inverse_kinematics_batch(poses).swivel - data.swivel)
            swivel = data.swivel + sigma0
        poses = fit_poses(robot, poses, swivel, lengths, noise.swivel_sd, 1e-4, layout.m < 6)
    if layout.has_sigma0:
        sigma0 = circular_mean(robot.inverse_kinematics_batch(poses).swivel - data.swivel)
    return pack(layout, poses, l0, sigma0, data.segment_dl)
