"""Equilibrium poses in the static workspace for the DK tests (and a check that they are)."""

from functools import cache

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin import statics

# Yaw range around the box's (natural) yaw: the compact "offset" robot keeps all cables taut
# only within a few degrees of its natural yaw.
YAW_SPREAD = {"thesis": 0.3, "offset": 0.05}  # [rad]


@cache
def _equilibria(name: str, count: int, seed: int) -> np.ndarray:
    """``count`` equilibrium poses (RPY) with positive tensions, controlled coordinates drawn in
    the central 60 % of ``statics.default_box``, yaw within ``YAW_SPREAD``."""
    robot = cdpr_pin.embedded_robot(name)
    rng = np.random.default_rng(seed)
    return statics.random_equilibria(robot, count, rng, yaw_spread=YAW_SPREAD[name])


def equilibrium_poses(robot, count: int = 40, seed: int = 7) -> np.ndarray:
    """Equilibrium poses (count, 6) of an embedded robot, in its own parametrization."""
    rpy = _equilibria(robot.name, count, seed)
    if robot.orientation.name == "rpy":
        return rpy.copy()
    eps = robot.orientation.from_matrix(
        cdpr_pin.kinematics.orientation.get("rpy").matrix(rpy[:, 3:])
    )
    return np.hstack([rpy[:, :3], eps])


def precise_lengths(robot):
    """Weights for lengths + roll/pitch tests: the offset robot's yaw is ill-determined from
    its lengths at the default 2.3 mm sd (flagged ambiguous, dk/checks.py), not at 0.01 mm."""
    return {"lengths": 1e-5} if robot.name == "offset" else None


def perturbed(poses, rng, position=0.05, angle=0.08726646259971647):  # 5 deg
    """Guesses at exactly ``position`` [m] and ``angle`` [rad] (2-norms) from the poses."""
    d = rng.normal(size=poses.shape)
    d[:, :3] *= position / np.linalg.norm(d[:, :3], axis=1, keepdims=True)
    d[:, 3:] *= angle / np.linalg.norm(d[:, 3:], axis=1, keepdims=True)
    return poses + d


@pytest.mark.parametrize("name", ["thesis", "offset"])
def test_equilibrium_poses_have_positive_tensions(name):
    robot = cdpr_pin.embedded_robot(name)
    poses = equilibrium_poses(robot, 10)
    for zeta in poses:
        controlled = zeta[list(robot.controlled)]
        sol = statics.inverse_geometrico_static(robot, controlled)
        np.testing.assert_allclose(sol.zeta, zeta, atol=1e-9)
        assert np.all(sol.tensions > 0)
