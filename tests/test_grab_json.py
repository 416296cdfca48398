"""Bologna cdpr_matlab JSON import: the thesis and offset robots written in that format."""

import copy
import json
from pathlib import Path

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin import statics
from cdpr_pin.exceptions import RobotDescriptionError
from cdpr_pin.importers import grab_json
from cdpr_pin.kinematics.orientation import get

DATA = Path(__file__).parent / "data"
CASES = {  # JSON file -> (embedded robot, orientation named in the JSON)
    "thesis_grab.json": ("thesis", "rpy"),
    "offset_grab.json": ("offset", "tait_bryan"),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def pair(request):
    name, orient = CASES[request.param]
    return cdpr_pin.load_grab_json(DATA / request.param), cdpr_pin.embedded_robot(name, orient)


def _poses(robot, rng, count=5):
    poses = robot.home_pose + rng.uniform(-0.2, 0.2, (count, 6))
    R = get("rpy").matrix(rng.uniform(-0.3, 0.3, (count, 3)))
    poses[:, 3:] = robot.orientation.from_matrix(R)
    return poses


def test_kinematics_match_the_embedded_robot(pair, rng):
    grab, ref = pair
    assert grab.orientation.name == ref.orientation.name
    assert grab.n_cables == ref.n_cables == 4
    for zeta in _poses(ref, rng):
        ik_g, jac_g = grab.kinematics(zeta)
        ik_r, jac_r = ref.kinematics(zeta)
        for name in ("lengths", "swivel", "tangency"):
            np.testing.assert_allclose(getattr(ik_g, name), getattr(ik_r, name), atol=1e-12)
            np.testing.assert_allclose(getattr(jac_g, name), getattr(jac_r, name), atol=1e-12)


def test_inertial_parameters_and_gravity(pair):
    grab, ref = pair
    assert grab.platform.mass == pytest.approx(ref.platform.mass)
    np.testing.assert_allclose(grab.platform.p_PG, ref.platform.p_PG, atol=1e-15)
    np.testing.assert_allclose(grab.platform.I_G, ref.platform.I_G, atol=1e-9)
    np.testing.assert_allclose(grab.p_PA, ref.p_PA, atol=1e-15)
    np.testing.assert_array_equal(grab.platform.gravity, [0.0, 0.0, -9.80665])
    M_g = grab.platform.mass_matrix(grab.configuration(grab.home_pose))
    M_r = ref.platform.mass_matrix(ref.configuration(ref.home_pose))
    np.testing.assert_allclose(M_g, M_r, atol=1e-9)


def test_statics_scale_with_cdpr_matlab_gravity():
    """Same equilibrium pose, tensions scaled by 9.80665 / 9.81 (the only difference)."""
    grab = cdpr_pin.load_grab_json(DATA / "thesis_grab.json")
    ref = cdpr_pin.thesis_robot()
    controlled = [0.3, -0.2, -1.1, 0.05]
    eq_g = statics.inverse_geometrico_static(grab, controlled)
    eq_r = statics.inverse_geometrico_static(ref, controlled)
    np.testing.assert_allclose(eq_g.zeta, eq_r.zeta, atol=1e-10)
    np.testing.assert_allclose(eq_g.tensions, eq_r.tensions * 9.80665 / 9.81, rtol=1e-9)


def test_inactive_actuators_are_skipped():
    desc = grab_json.read_grab_json(DATA / "thesis_grab.json")
    assert desc.actuator_indices == (0, 1, 3, 4)
    assert desc.n_cables == 4


def test_out_dir_keeps_a_loadable_description(tmp_path):
    robot = cdpr_pin.load_grab_json(DATA / "offset_grab.json", out_dir=tmp_path)
    again = cdpr_pin.load_robot(tmp_path / "platform.urdf", tmp_path / "pulleys.yaml")
    zeta = robot.home_pose + 0.05
    np.testing.assert_allclose(
        again.inverse_kinematics(zeta).lengths, robot.inverse_kinematics(zeta).lengths
    )
    override = cdpr_pin.load_grab_json(DATA / "offset_grab.json", orientation="rpy")
    assert override.orientation.name == "rpy"


def _Rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _Ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _Rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_parametrizations_match_cdpr_matlab_definitions():
    a1, a2, a3 = 0.3, -0.2, 0.7
    cases = {
        # RPY angles ordered [yaw, pitch, roll] in cdpr_matlab
        "RPY": _Rz(a1) @ _Ry(a2) @ _Rx(a3),
        "TAYT_BRYAN": _Rx(a1) @ _Ry(a2) @ _Rz(a3),
        "TILT_TORSION": _Rz(a1) @ _Ry(a2) @ _Rz(a3 - a1),
        "EULER_ZYZ": _Rz(a1) @ _Ry(a2) @ _Rz(a3),
    }
    for name, R in cases.items():
        eps = grab_json.grab_angles_to_eps(name, [a1, a2, a3])
        ours = get(grab_json.PARAMETRIZATIONS[name])
        np.testing.assert_allclose(ours.matrix(eps), R, atol=1e-15)
        np.testing.assert_allclose(grab_json.eps_to_grab_angles(name, eps), [a1, a2, a3])
    np.testing.assert_allclose(grab_json.grab_angles_to_eps("RPY", [1, 2, 3]), [3, 2, 1])
    with pytest.raises(RobotDescriptionError):
        grab_json.grab_angles_to_eps("XYZ", [0, 0, 0])


def _edited(tmp_path, edit):
    data = json.loads((DATA / "thesis_grab.json").read_text())
    data = copy.deepcopy(data)
    edit(data)
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(data))
    return path


def _set(keys, value):
    def edit(data):
        node = data
        for key in keys[:-1]:
            node = node[key]
        node[keys[-1]] = value

    return edit


def _delete(keys):
    def edit(data):
        node = data
        for key in keys[:-1]:
            node = node[key]
        del node[keys[-1]]

    return edit


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (_set(["rotation_parametrization"], "QUATERNION"), "rotation_parametrization"),
        (_delete(["platform"]), "missing 'platform'"),
        (_set(["platform", "mass"], 0.0), "mass"),
        (_set(["platform", "inertia_mat_G_loc"], [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]), "symm"),
        (_set(["platform", "inertia_mat_G_loc"], [[1, 0, 0], [0, -1, 0], [0, 0, 1]]), "negative"),
        (_set(["platform", "pos_PG_loc"], [[0.0], [0.0]]), "pos_PG_loc"),
        (_set(["platform", "grav_ax"], [[0.0], [0.0], [2.0]]), "unit"),
        (_set(["platform", "ext_force_loc"], [[0.0], [1.0], [0.0]]), "ext_force_loc"),
        (_set(["actuator", 0, "pulley", "radius"], -0.1), "radius"),
        (_delete(["actuator", 1, "winch", "pos_PA_loc"]), "pos_PA_loc"),
        (_set(["actuator", 0, "pulley", "vers_k"], [[0.0], [0.0], [1.0]]), "pulley axes"),
        (_set(["actuator", 0, "active"], "yes"), "active"),
        (_set(["actuator"], []), "non-empty"),
    ],
)
def test_bad_descriptions_are_reported(tmp_path, edit, message):
    with pytest.raises(RobotDescriptionError, match=message):
        cdpr_pin.load_grab_json(_edited(tmp_path, edit))


def test_gravity_axis_key_of_cdpr_matlab(tmp_path):
    """cdpr_matlab's PlatformParameters.m reads ``gravity_axis``: gravity = -g gravity_axis."""
    axis = [[0.0], [np.sin(0.01)], [np.cos(0.01)]]

    def renamed(value):
        def edit(data):
            del data["platform"]["grav_ax"]
            data["platform"]["gravity_axis"] = value

        return edit

    robot = cdpr_pin.load_grab_json(_edited(tmp_path, renamed(axis)))
    np.testing.assert_allclose(robot.platform.gravity, -9.80665 * np.ravel(axis), atol=1e-15)
    with pytest.raises(RobotDescriptionError, match="gravity_axis must be a unit"):
        cdpr_pin.load_grab_json(_edited(tmp_path, renamed([[0.0], [0.0], [2.0]])))

    def both(data):
        data["platform"]["gravity_axis"] = axis
        data["platform"]["grav_ax"] = [[0.0], [0.0], [1.0]]

    with pytest.raises(RobotDescriptionError, match="differ"):
        cdpr_pin.load_grab_json(_edited(tmp_path, both))


def test_no_active_actuator_and_unreadable_files(tmp_path):
    def deactivate(data):
        for act in data["actuator"]:
            act["active"] = False

    with pytest.raises(RobotDescriptionError, match="no active actuator"):
        cdpr_pin.load_grab_json(_edited(tmp_path, deactivate))
    (tmp_path / "broken.json").write_text("{not json")
    with pytest.raises(RobotDescriptionError, match="invalid JSON"):
        cdpr_pin.load_grab_json(tmp_path / "broken.json")
    with pytest.raises(RobotDescriptionError, match="cannot read"):
        cdpr_pin.load_grab_json(tmp_path / "missing.json")


def test_far_side_wrap_of_a_calibrated_source():
    """IRMA4U's calibrated frames (swivel axes along world x) wrap the far side at home: the
    import warns unless the cables are acknowledged (``far_side_wrap``)."""
    import warnings

    from cdpr_pin.warnings import PulleyFrameWarning

    path = DATA / "irma4u_robot.json"
    with pytest.warns(PulleyFrameWarning, match="far_side_wrap: true"):
        cdpr_pin.load_grab_json(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robot = cdpr_pin.load_grab_json(path, far_side_wrap=True)
        cdpr_pin.load_grab_json(path, far_side_wrap=robot.pulleys.names)
    assert robot.pulleys.far_side_wrap == ("cable_1", "cable_2", "cable_3", "cable_4")
    with pytest.raises(RobotDescriptionError, match=r"far_side_wrap: unknown cables \['cable_9'\]"):
        cdpr_pin.load_grab_json(path, far_side_wrap=["cable_9"])
