"""Shared fixtures: both embedded robots under every orientation parametrization."""

import numpy as np
import pytest

import cdpr_pin

ORIENTATIONS = ("rpy", "tilt_torsion", "tait_bryan", "euler_zyz")
ROBOTS = ("thesis", "offset")


@pytest.fixture(scope="session", params=ROBOTS)
def robot_rpy(request):
    return cdpr_pin.embedded_robot(request.param)


@pytest.fixture(
    scope="session",
    params=[(r, o) for r in ROBOTS for o in ORIENTATIONS],
    ids=lambda p: f"{p[0]}-{p[1]}",
)
def any_robot(request):
    name, orient = request.param
    return cdpr_pin.embedded_robot(name, orientation=orient)


def random_poses(robot, rng, count):
    """Poses around the robot's home, away from the parametrization's singularities."""
    base = robot.home_pose
    poses = np.empty((count, 6))
    poses[:, :3] = base[:3] + rng.uniform([-0.4, -0.3, -0.3], [0.4, 0.3, 0.3], (count, 3))
    R = cdpr_pin.kinematics.orientation.get("rpy").matrix(rng.uniform(-0.3, 0.3, (count, 3)))
    # tilted away from identity so that tilt-torsion / Euler ZYZ are regular
    R = R @ cdpr_pin.kinematics.orientation.get("rpy").matrix(np.array([0.25, 0.2, 0.0]))
    poses[:, 3:] = robot.orientation.from_matrix(R)
    return poses


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
