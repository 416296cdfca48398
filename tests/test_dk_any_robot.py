"""DK for any number of cables with the minimal sensor set (issue 13): a 3-cable robot with
lengths + IMU attitude, and an 8-cable robot (fully constrained) with lengths alone; robots
built here from the thesis URDF and a temporary pulley YAML with explicit anchors."""

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin.dk import direct_kinematics, direct_kinematics_batch
from cdpr_pin.kinematics.orientation import get as get_orientation
from cdpr_pin.resources import robots_dir


def _yaml(path, cables, controlled=None):
    lines = [
        "name: custom",
        f"urdf: {robots_dir() / 'thesis' / 'platform.urdf'}",
        "orientation: rpy",
        "home_pose: [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]",
        "axes_tolerance: 0.01",
    ]
    if controlled:
        lines.append(f"controlled: [{', '.join(controlled)}]")
    lines.append("cables:")
    for k, (d, a, z) in enumerate(cables):
        x = np.cross(z, [0.0, 0.0, 1.0]) if abs(z[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        x = x / np.linalg.norm(x)
        y = np.cross(z, x)
        lines += [
            f"  - name: cable_{k + 1}",
            f"    anchor: {{parent_frame: platform, position: {list(map(float, a))}}}",
            f"    pulley_point: {list(map(float, d))}",
            "    radius: 0.02",
            "    axes:",
            f"      x: {x.tolist()}",
            f"      y: {y.tolist()}",
            f"      z: {list(map(float, z))}",
        ]
    path.write_text("\n".join(lines) + "\n")
    return path


def three_cable_robot(tmp_path):
    """Pulleys at three heights around the workspace, axes pointing down to it."""
    angles = np.radians([90.0, 210.0, 330.0])
    cables = []
    for k, phi in enumerate(angles):
        d = np.array([1.5 * np.cos(phi), 1.5 * np.sin(phi), 0.1 * k])
        a = np.array([0.1 * np.cos(phi), 0.1 * np.sin(phi), 0.15])
        cables.append((d, a, -d / np.linalg.norm(d)))
    return cdpr_pin.load_robot(pulleys_yaml_path=_yaml(tmp_path / "three.yaml", cables))


def eight_cable_robot(tmp_path):
    """A cube frame (pulleys at the 8 corners of a 3 x 2 x 2 m box), platform corners crossed
    top/bottom (the classic fully constrained layout)."""
    cables = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            for sz in (-1, 1):
                d = np.array([1.5 * sx, 1.0 * sy, -1.0 + 1.0 * sz])
                a = np.array([0.1 * sx, 0.15 * sy, -0.15 * sz])  # crossed in z
                cables.append((d, a, np.array([-sx, -sy, 0.0]) / np.sqrt(2.0)))
    return cdpr_pin.load_robot(pulleys_yaml_path=_yaml(tmp_path / "eight.yaml", cables))


def poses_near_home(robot, count, seed=1):
    rng = np.random.default_rng(seed)
    poses = np.tile(robot.home_pose, (count, 1))
    poses[:, :3] += rng.uniform(-0.15, 0.15, (count, 3))
    poses[:, 3:] += rng.uniform(-0.15, 0.15, (count, 3))
    return poses


def test_three_cables_lengths_and_attitude(tmp_path):
    """n = 3: lengths + a full attitude (IMU) are 6 equations; noise-free poses recovered to
    1e-9 by the single solver and by the batch."""
    robot = three_cable_robot(tmp_path)
    assert robot.n_cables == 3
    poses = poses_near_home(robot, 10)
    ik = robot.inverse_kinematics_batch(poses)
    guesses = poses + np.r_[0.02, -0.02, 0.02, 0.02, 0.02, -0.02]
    for k, zeta in enumerate(poses):
        res = direct_kinematics(robot, guesses[k], ik.lengths[k], attitude=zeta[3:])
        assert res.converged and res.unknowns == ("x", "y", "z")
        np.testing.assert_allclose(res.zeta, zeta, atol=1e-9)
        soft = direct_kinematics(
            robot, guesses[k], ik.lengths[k], attitude=zeta[3:], roll_pitch_mode="weighted"
        )
        np.testing.assert_allclose(soft.zeta, zeta, atol=1e-9)
    batch = direct_kinematics_batch(robot, guesses, ik.lengths, attitude=poses[:, 3:])
    assert batch.converged.all()
    np.testing.assert_allclose(batch.zeta, poses, atol=1e-9)
    with pytest.raises(cdpr_pin.exceptions.ConfigurationError, match="3 measurement equations"):
        direct_kinematics(robot, guesses[0], ik.lengths[0], roll_pitch=poses[0, 3:5])


def test_attitude_in_other_parametrizations(tmp_path):
    """The IMU angles are RPY whatever the robot's parametrization (converted)."""
    yaml_path = three_cable_robot(tmp_path) and tmp_path / "three.yaml"
    robot = cdpr_pin.load_robot(pulleys_yaml_path=yaml_path, orientation="tilt_torsion")
    rpy = get_orientation("rpy")
    poses_rpy = poses_near_home(cdpr_pin.load_robot(pulleys_yaml_path=yaml_path), 4)
    poses_rpy[:, 3:] += np.r_[0.2, 0.2, 0.0]  # away from the tilt-torsion singularity
    eps = robot.orientation.from_matrix(rpy.matrix(poses_rpy[:, 3:]))
    poses = np.hstack([poses_rpy[:, :3], eps])
    for zeta, zeta_rpy in zip(poses, poses_rpy):
        lengths = robot.inverse_kinematics(zeta).lengths
        res = direct_kinematics(robot, zeta + 0.01, lengths, attitude=zeta_rpy[3:])
        assert res.converged
        np.testing.assert_allclose(res.zeta, zeta, atol=1e-9)


def test_eight_cables_lengths_alone(tmp_path):
    """n = 8 (fully constrained): lengths alone determine the pose; recovered to 1e-9."""
    robot = eight_cable_robot(tmp_path)
    poses = poses_near_home(robot, 10)
    ik = robot.inverse_kinematics_batch(poses)
    for zeta, lengths in zip(poses, ik.lengths):
        res = direct_kinematics(robot, zeta + 0.02, lengths)
        assert res.ok, res.status
        assert res.unknowns == ("x", "y", "z", "roll", "pitch", "yaw")
        np.testing.assert_allclose(res.zeta, zeta, atol=1e-9)
    batch = direct_kinematics_batch(robot, poses + 0.02, ik.lengths)
    np.testing.assert_allclose(batch.zeta, poses, atol=1e-9)
