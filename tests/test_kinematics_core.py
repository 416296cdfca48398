"""The kinematics core: the scalar kernel against the numpy reference, partial batches, the
shared length fit, read-only geometry, and robots with any number of cables (3 and 8, built
here from the thesis URDF) against finite differences and Pinocchio."""

import numpy as np
import pytest
import yaml
from conftest import random_poses
from fd import directional, jacobian

import cdpr_pin
from cdpr_pin.exceptions import CdprError, ConfigurationError, ConvergenceError
from cdpr_pin.kinematics import cables, closed_forms, orientation
from cdpr_pin.model.length_fit import fit_controlled
from cdpr_pin.resources import robots_dir

FIELDS = ("lengths", "swivel", "tangency")


def reference(robot, zeta):
    """IK and Jacobians of one pose from the numpy reference on Pinocchio's anchors."""
    plat = robot.platform
    plat.update(robot.configuration(zeta))
    p_WA = plat.anchor_positions()
    pul = robot.pulleys
    g = cables.geometry(p_WA, pul.p_WD, pul.R_WD, pul.radius)
    xi = closed_forms.twist_rows(g, p_WA - zeta[:3])
    lead, H = robot.orientation.H_entries(zeta[3:])
    J = {k: closed_forms.times_D(v, H, lead) for k, v in xi.items()}
    return g, xi, J


def test_kernel_equals_reference(any_robot, rng):
    for zeta in random_poses(any_robot, rng, 5):
        ik, jac = any_robot.kinematics(zeta)
        g, xi, J = reference(any_robot, zeta)
        for f in ("lengths", "varrho", "u", "w", "n", "t", "varrho_u", "rho_norm"):
            np.testing.assert_allclose(getattr(ik.geometry, f), getattr(g, f), atol=1e-13)
        for f in ("swivel", "tangency", "cos_tangency", "sin_tangency"):
            np.testing.assert_allclose(getattr(ik.geometry, f), getattr(g, f), atol=1e-13)
        for f in FIELDS:
            np.testing.assert_allclose(getattr(jac, "xi_" + f), xi[f], atol=1e-12)
            np.testing.assert_allclose(getattr(jac, f), J[f], atol=1e-12)
            np.testing.assert_allclose(getattr(jac, f), xi[f] @ jac.D, atol=1e-12)
        np.testing.assert_allclose(jac.D, any_robot.D(zeta), atol=0)


def test_inverse_kinematics_equals_kinematics(any_robot, rng):
    zeta = random_poses(any_robot, rng, 1)[0]
    ik = any_robot.inverse_kinematics(zeta)
    ik2, _ = any_robot.kinematics(zeta)
    for f in (*FIELDS, "p_WA", "R_WP"):
        np.testing.assert_array_equal(getattr(ik, f), getattr(ik2, f))


def test_partial_batches_equal_the_full_batch(any_robot, rng):
    poses = random_poses(any_robot, rng, 6)
    ik, jac = any_robot.kinematics_batch(poses)
    ik_l, jac_l = any_robot.kinematics_batch(poses, jacobians=("lengths",), angles=False)
    assert ik_l.swivel is None and ik_l.tangency is None and jac_l.swivel is None
    np.testing.assert_allclose(ik_l.lengths, ik.lengths, atol=1e-15)
    np.testing.assert_allclose(jac_l.lengths, jac.lengths, atol=1e-15)
    np.testing.assert_allclose(jac_l.D, jac.D, atol=0)
    only = any_robot.inverse_kinematics_batch(poses, angles=False)
    np.testing.assert_allclose(only.lengths, ik.lengths, atol=1e-15)
    pul = any_robot.pulleys
    np.testing.assert_allclose(
        cables.lengths(ik.p_WA, pul.p_WD, pul.R_WD, pul.radius), ik.lengths, atol=1e-15
    )
    np.testing.assert_allclose(ik.R_WP, any_robot.orientation.matrix(poses[:, 3:]), atol=1e-15)
    with pytest.raises(ConfigurationError):
        any_robot.kinematics_batch(poses, jacobians=("bogus",))


def test_geometry_is_read_only_and_kernel_cached():
    robot = cdpr_pin.embedded_robot("offset")
    for arr in (robot.p_PA, robot.pulleys.p_WD, robot.pulleys.R_WD, robot.pulleys.radius):
        assert not arr.flags.writeable
        with pytest.raises(ValueError):
            arr[0] = 1.0
    assert robot.fast_kinematics is robot.fast_kinematics
    assert robot.fast_kinematics.n == robot.n_cables


def test_locked_cables_equal_reference_with_pinocchio_rates(robot_rpy, rng):
    """Lengths, body Jacobian and drift of the scalar kernel against the reference formulas
    with Pinocchio's anchor velocities and classical accelerations (Eqs. 2.29, 2.60, 2.78)."""
    plat, pul = robot_rpy.platform, robot_rpy.pulleys
    for zeta in random_poses(robot_rpy, rng, 4):
        q, v_b = robot_rpy.configuration(zeta), rng.normal(size=6)
        R = robot_rpy.orientation.matrix(zeta[3:])
        L, J, drift = robot_rpy.fast_kinematics.locked_cables(R.tolist(), zeta[:3].tolist(), v_b)
        plat.update(q, v_b, np.zeros(6))  # zero body acceleration: a_ddot is the drift part
        g = cables.geometry(plat.anchor_positions(), pul.p_WD, pul.R_WD, pul.radius)
        a_dot, a_ddot = plat.anchor_velocities(), plat.anchor_accelerations()
        s_d, p_d, l_d = cables.first_derivatives(g, a_dot)
        np.testing.assert_allclose(L, g.lengths, atol=1e-14)
        np.testing.assert_allclose(np.reshape(J, (-1, 6)) @ v_b, l_d, atol=1e-13)
        np.testing.assert_allclose(
            drift, cables.length_accelerations(g, (s_d, p_d), a_ddot), atol=1e-12
        )


def test_orientation_D_and_conversions(rng):
    for name in orientation.names():
        p = orientation.get(name)
        eps = np.array([0.3, 0.7, -0.4])
        D = p.D(eps)
        np.testing.assert_array_equal(D[:3, :3], np.eye(3))
        np.testing.assert_array_equal(D[3:, 3:], p.H(eps))
        assert not D[:3, 3:].any() and not D[3:, :3].any()
        batch = rng.uniform(-0.5, 0.5, (4, 2, 3)) + np.array([0.0, 0.6, 0.0])
        np.testing.assert_allclose(p.D(batch)[..., 3:, 3:], p.H(batch), atol=0)
        rpy = orientation.to_rpy(batch, name)
        np.testing.assert_allclose(orientation.get("rpy").matrix(rpy), p.matrix(batch), atol=1e-14)
        back = orientation.from_rpy(rpy, name, reference=batch)
        np.testing.assert_allclose(back, batch, atol=1e-12)
        zeta = np.concatenate([rng.normal(size=3), eps])
        conv = orientation.convert_pose(zeta, name, "rpy")
        np.testing.assert_array_equal(conv[:3], zeta[:3])
    shifted = orientation.convert([0.1, 0.2, 0.3], "rpy", "rpy", reference=[0, 0, 2 * np.pi])
    np.testing.assert_allclose(shifted, [0.1, 0.2, 0.3 + 2 * np.pi])


def test_length_fit_recovers_controlled_coordinates(any_robot, rng):
    poses = random_poses(any_robot, rng, 5)
    lengths = any_robot.inverse_kinematics_batch(poses).lengths
    start = poses.copy()
    start[:, list(any_robot.controlled)] += rng.uniform(-0.02, 0.02, (5, 4))
    fit = fit_controlled(any_robot, start, lengths)
    assert fit.ok and fit.converged.all() and np.all(fit.residual <= 1e-12)
    assert fit.status == ("converged",) * 5 and np.all(fit.iterations >= 1)
    np.testing.assert_allclose(fit.zeta, poses, atol=1e-9)
    one = fit_controlled(any_robot, start[0], lengths[0])  # the single-pose path
    np.testing.assert_allclose(one.zeta[0], poses[0], atol=1e-9)


def test_length_fit_reports_failure():
    robot = cdpr_pin.thesis_robot()
    lengths = np.full(4, 0.05)  # far too short: no pose reaches them
    fit = fit_controlled(robot, robot.home_pose, lengths, max_iter=20)
    assert not fit.ok and fit.status[0].startswith("not converged") and fit.residual[0] > 1e-3
    with pytest.raises(ConvergenceError) as info:
        fit_controlled(robot, robot.home_pose, lengths, max_iter=20, raise_on_failure=True)
    assert info.value.diagnostics is not None


# -- robots with any number of cables --------------------------------------------------------
def _axes_towards(d, down: bool):
    """Pulley axes: z vertical (down for pulleys above the platform), x towards the centre."""
    z = np.array([0.0, 0.0, -1.0 if down else 1.0])
    x = -np.array([d[0], d[1], 0.0])
    x /= np.linalg.norm(x)
    return {"x": x.tolist(), "y": np.cross(z, x).tolist(), "z": z.tolist()}


def write_robot(tmp_path, points, anchors, radii, name):
    cables_ = []
    for i, (d, a, r) in enumerate(zip(points, anchors, radii)):
        cables_.append(
            {
                "name": f"cable_{i + 1}",
                "anchor": {"parent_frame": "platform", "position": list(a)},
                "pulley_point": list(d),
                "radius": r,
                "axes": _axes_towards(d, down=d[2] > -1.0),
            }
        )
    urdf = robots_dir() / "thesis" / "platform.urdf"
    data = {"name": name, "urdf": str(urdf), "home_pose": [0, 0, -1.0, 0, 0, 0], "cables": cables_}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return cdpr_pin.load_robot(None, path)


@pytest.fixture(scope="module")
def robot3(tmp_path_factory):
    points = [[1.2, 0.0, 0.0], [-0.6, 1.0, 0.1], [-0.6, -1.0, 0.05]]
    anchors = [[0.1, 0.0, 0.15], [-0.05, 0.1, 0.15], [-0.05, -0.1, 0.15]]
    return write_robot(tmp_path_factory.mktemp("r3"), points, anchors, [0.04, 0.025, 0.03], "r3")


@pytest.fixture(scope="module")
def robot8(tmp_path_factory):
    sx, sy = (1, 1, -1, -1), (1, -1, -1, 1)
    points = [[1.5 * a, 1.0 * b, h] for h in (0.0, -2.0) for a, b in zip(sx, sy)]
    # cables crossed in y (as on 8-cable cube frames): well-conditioned in rotation
    anchors = [[0.1 * a, -0.15 * b, h] for h in (0.15, -0.15) for a, b in zip(sx, sy)]
    radii = [0.0, 0.02, 0.03, 0.0, 0.025, 0.0, 0.02, 0.03]
    return write_robot(tmp_path_factory.mktemp("r8"), points, anchors, radii, "r8")


@pytest.fixture(params=["robot3", "robot8"])
def any_n_robot(request):
    return request.getfixturevalue(request.param)


def test_any_n_coordinates(robot3, robot8):
    assert robot3.n_cables == 3 and robot3.controlled == (0, 1, 2) and robot3.n_free == 3
    assert robot8.n_cables == 8 and robot8.controlled == tuple(range(6)) and robot8.n_free == 0
    assert robot3.under_actuated and not robot8.under_actuated


def test_any_n_kinematics_against_fd_and_pinocchio(any_n_robot, rng):
    robot = any_n_robot
    n = robot.n_cables
    for zeta in robot.home_pose + rng.uniform(-0.1, 0.1, (4, 6)):
        ik, jac = robot.kinematics(zeta)
        assert ik.lengths.shape == (n,) and jac.lengths.shape == (n, 6)
        for f in FIELDS:
            fd = jacobian(lambda z, f=f: getattr(robot.inverse_kinematics(z), f), zeta,
                          wrap=f != "lengths")  # fmt: skip
            np.testing.assert_allclose(getattr(jac, f), fd, atol=1e-7, err_msg=f)
        g, _, J = reference(robot, zeta)  # Pinocchio anchors + numpy reference
        np.testing.assert_allclose(ik.lengths, g.lengths, atol=1e-13)
        np.testing.assert_allclose(ik.swivel, g.swivel, atol=1e-13)
        for f in FIELDS:
            np.testing.assert_allclose(getattr(jac, f), J[f], atol=1e-12)
        R = robot.orientation.matrix(zeta[3:])
        rates = np.stack([g.w / g.varrho_u[:, None], g.n / g.rho_norm[:, None], g.t], axis=1)
        xi_pin = rates @ robot.platform.anchor_jacobians(R)
        np.testing.assert_allclose(jac.xi_lengths, xi_pin[:, 2], atol=1e-12)
    poses = robot.home_pose + rng.uniform(-0.1, 0.1, (3, 6))
    ik_b, jac_b = robot.kinematics_batch(poses)
    for k, zeta in enumerate(poses):
        ik, jac = robot.kinematics(zeta)
        np.testing.assert_allclose(ik_b.lengths[k], ik.lengths, atol=1e-13)
        np.testing.assert_allclose(jac_b.swivel[k], jac.swivel, atol=1e-12)


def test_any_n_free_controlled_split(robot3, robot8, rng):
    zeta = robot3.home_pose + rng.uniform(-0.05, 0.05, 6)
    split = robot3.free_controlled(zeta)
    assert split.nullspace.shape == (6, 3)
    np.testing.assert_allclose(robot3.jacobians(zeta).lengths @ split.nullspace, 0, atol=1e-12)
    split8 = robot8.free_controlled(robot8.home_pose)
    assert split8.J_c.shape == (8, 6) and split8.J_f.shape == (8, 0)
    assert split8.nullspace.shape == (6, 0) and np.isfinite(split8.condition)


def test_length_fit_with_eight_cables_is_direct_kinematics(robot8, rng):
    """n > 6: all six coordinates fitted to the lengths (least-squares Newton)."""
    zeta = robot8.home_pose + rng.uniform(-0.1, 0.1, 6)
    lengths = robot8.inverse_kinematics(zeta).lengths
    fit = fit_controlled(robot8, robot8.home_pose, lengths)
    assert fit.ok
    np.testing.assert_allclose(fit.zeta[0], zeta, atol=1e-9)


def test_methods_on_free_coordinates_refuse_six_or_more_cables(robot8):
    from cdpr_pin import simulation, statics

    lengths = robot8.inverse_kinematics(robot8.home_pose).lengths
    calls = [
        lambda: statics.direct_geometrico_static(robot8, lengths),
        lambda: statics.default_box(robot8),
        lambda: statics.natural_frequencies(robot8, robot8.home_pose),
        lambda: statics.reduced_stiffness(robot8, robot8.home_pose),
        lambda: simulation.initial_state(robot8, robot8.home_pose),
        lambda: simulation.LockedCableDynamics(robot8, lengths),
    ]
    for call in calls:
        with pytest.raises(CdprError, match="under-actuated"):
            call()


def test_directional_helper_matches_the_jacobian(robot3, rng):
    zeta, v = robot3.home_pose, rng.normal(size=6)
    fd = directional(lambda z: robot3.inverse_kinematics(z).lengths, zeta, v)
    np.testing.assert_allclose(robot3.jacobians(zeta).lengths @ v, fd, atol=1e-8)


def test_robot_in_another_parametrization():
    """with_orientation: same geometry, home pose converted (same rotation), same indices."""
    grab = cdpr_pin.embedded_robot("grab3")
    twin = grab.with_orientation("rpy")
    assert twin.orientation.name == "rpy" and grab.with_orientation("tait_bryan") is grab
    assert twin.controlled == grab.controlled and twin.tension_limits == grab.tension_limits
    np.testing.assert_allclose(
        twin.orientation.matrix(twin.home_pose[3:]),
        grab.orientation.matrix(grab.home_pose[3:]),
        atol=1e-15,
    )
    np.testing.assert_allclose(
        twin.inverse_kinematics(twin.home_pose).lengths,
        grab.inverse_kinematics(grab.home_pose).lengths,
        atol=1e-12,
    )
