"""Robot description: YAML validation, URDF errors, embedded robots, any-URDF platforms."""

import textwrap
from pathlib import Path

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin.exceptions import CdprError, FrameNotFound, RobotDescriptionError
from cdpr_pin.model.loader import embedded_paths
from cdpr_pin.resources import bologna_robot_json, example_robot_data_dir, robots_dir

THESIS_URDF, THESIS_YAML = embedded_paths("thesis")

CABLE = """
  - name: c{i}
    anchor_frame: anchor_{i}
    pulley_point: [{x}, {y}, 0.0]
    radius: 0.0
    axes: {{x: [1, 0, 0], y: [0, 1, 0], z: [0, 0, 1]}}
"""


def four_cables(**override):
    pts = [(1.5, 1.0), (1.5, -1.0), (-1.5, -1.0), (-1.5, 1.0)]
    text = "cables:" + "".join(CABLE.format(i=i + 1, x=x, y=y) for i, (x, y) in enumerate(pts))
    for old, new in override.items():
        text = text.replace(old, new, 1)
    return text


def write(tmp_path, text, name="p.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_embedded_files_ship_with_the_package():
    assert (robots_dir() / "thesis" / "platform.urdf").is_file()
    assert set(cdpr_pin.embedded_names()) >= {"thesis", "offset"}


def test_thesis_robot_matches_tables_3_1_3_2():
    robot = cdpr_pin.thesis_robot(orientation="rpy")
    assert robot.n_cables == 4
    np.testing.assert_allclose(robot.pulleys.p_WD[0], [1.5, 1.0, 0.0])
    np.testing.assert_allclose(robot.p_PA[2], [-0.10, -0.15, 0.15])
    np.testing.assert_allclose(robot.pulleys.radius, 0)
    # axes re-orthonormalized within the printed 3 decimals
    R = robot.pulleys.R_WD
    np.testing.assert_allclose(
        R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12
    )
    np.testing.assert_allclose(R[0, :, 0], [-0.018, 1.0, 0.018], atol=2e-3)
    assert robot.platform.mass == pytest.approx(1.0)
    np.testing.assert_allclose(robot.platform.p_PG, 0)


def test_offset_robot_has_radius_and_cog_offset():
    robot = cdpr_pin.embedded_robot("offset")
    assert np.all(robot.pulleys.radius > 0.0)
    assert np.linalg.norm(robot.platform.p_PG) > 0.01


def test_load_robot_with_explicit_paths_and_orientation():
    robot = cdpr_pin.load_robot(THESIS_URDF, THESIS_YAML, orientation="tilt_torsion")
    assert robot.orientation.name == "tilt_torsion"
    assert robot.controlled == (0, 1, 2, 5)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ({"name: c1": "name: c1\n    colour: red"}, "unknown keys"),
        ({"radius: 0.0": "radius: -0.01"}, "radius"),
        ({"anchor_frame: anchor_1": "anchor_frame: nowhere"}, "not found"),
        ({"x: [1, 0, 0]": "x: [1, 0.2, 0]"}, "not orthonormal"),
        ({"z: [0, 0, 1]": "z: [0, 0, -1]"}, "left-handed"),
        ({"name: c2": "name: c1"}, "duplicated"),
        ({"pulley_point: [1.5, 1.0, 0.0]": "pulley_point: [1.5, one]"}, "pulley_point"),
    ],
)
def test_bad_pulley_yaml_raises_clear_errors(tmp_path, override, message):
    path = write(tmp_path, four_cables(**override))
    with pytest.raises(RobotDescriptionError, match=message):
        cdpr_pin.load_robot(THESIS_URDF, path)


def test_duplicate_cable_same_anchor_and_pulley(tmp_path):
    text = four_cables(
        **{
            "anchor_frame: anchor_2": "anchor_frame: anchor_1",
            "pulley_point: [1.5, -1.0, 0.0]": "pulley_point: [1.5, 1.0, 0.0]",
        }
    )
    with pytest.raises(RobotDescriptionError, match="duplicates"):
        cdpr_pin.load_robot(THESIS_URDF, write(tmp_path, text))


def test_missing_frame_error_lists_frames(tmp_path):
    path = write(tmp_path, four_cables(**{"anchor_frame: anchor_3": "anchor_frame: A3"}))
    with pytest.raises(FrameNotFound) as info:
        cdpr_pin.load_robot(THESIS_URDF, path)
    assert "anchor_1" in info.value.frames


def test_unknown_top_level_key_and_bad_yaml(tmp_path):
    with pytest.raises(RobotDescriptionError, match="unknown keys"):
        cdpr_pin.load_robot(THESIS_URDF, write(tmp_path, "colour: red\n" + four_cables()))
    with pytest.raises(RobotDescriptionError, match="invalid YAML"):
        cdpr_pin.load_robot(THESIS_URDF, write(tmp_path, "cables: [ {"))
    with pytest.raises(RobotDescriptionError, match="non-empty list"):
        cdpr_pin.load_robot(THESIS_URDF, write(tmp_path, "cables: []"))


def test_wrong_controlled_set(tmp_path):
    path = write(tmp_path, "controlled: [x, y, z]\n" + four_cables())
    with pytest.raises(RobotDescriptionError, match="distinct"):
        cdpr_pin.load_robot(THESIS_URDF, path)


def test_malformed_or_missing_urdf(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot")
    path = write(tmp_path, four_cables())
    with pytest.raises(RobotDescriptionError):
        cdpr_pin.load_robot(bad, path)
    with pytest.raises(RobotDescriptionError, match="not found"):
        cdpr_pin.load_robot(tmp_path / "missing.urdf", path)
    massless = tmp_path / "massless.urdf"
    massless.write_text(
        Path(THESIS_URDF).read_text().replace('<mass value="1.0"/>', '<mass value="0.0"/>')
    )
    with pytest.raises(RobotDescriptionError, match="mass"):
        cdpr_pin.load_robot(massless, path)


def test_errors_share_one_root():
    assert issubclass(RobotDescriptionError, CdprError)
    assert issubclass(FrameNotFound, CdprError)


def test_example_robot_data_platform_with_locked_joints(tmp_path):
    """A quadruped from example-robot-data hung from 4 cables, legs locked."""
    urdf = example_robot_data_dir() / "solo_description" / "robots" / "solo12.urdf"
    if not urdf.is_file():
        pytest.skip("solo12 not shipped")
    text = "locked_joints: {FL_KFE: -1.2, FR_KFE: -1.2}\ncables:\n"
    corners = [(0.2, 0.1), (0.2, -0.1), (-0.2, -0.1), (-0.2, 0.1)]
    for i, (x, y) in enumerate(corners):
        text += textwrap.dedent(f"""\
          - name: c{i}
            anchor: {{parent_frame: base_link, position: [{x}, {y}, 0.05]}}
            pulley_point: [{8 * x}, {12 * y}, 0.0]
            radius: 0.02
            axes: {{x: [1, 0, 0], y: [0, -1, 0], z: [0, 0, -1]}}
        """)  # z_i down: the cables arrive travelling down to the platform below
    robot = cdpr_pin.load_robot(urdf, write(tmp_path, text))
    assert robot.platform.model.nv == 6
    assert robot.platform.mass > 1.0  # the whole robot's mass, from its URDF
    np.testing.assert_allclose(robot.p_PA[1], [0.2, -0.1, 0.05], atol=1e-12)
    ik = robot.inverse_kinematics([0, 0, -1.0, 0, 0, 0])
    assert np.all(ik.lengths > 0)


def test_embedded_solo12_from_example_robot_data():
    robot = cdpr_pin.embedded_robot("solo12")
    assert robot.n_cables == 4 and robot.platform.model.nv == 6
    urdf = example_robot_data_dir() / "solo_description" / "robots" / "solo12.urdf"
    assert robot.platform.mass == pytest.approx(_urdf_mass(urdf), rel=1e-9)


def _urdf_mass(path):
    import re

    return sum(float(m) for m in re.findall(r'<mass value="([0-9.eE+-]+)"', path.read_text()))


def test_shipped_bologna_json_is_located_and_loads():
    import warnings

    path = bologna_robot_json("irma4u")
    assert path.read_bytes() == (Path(__file__).parent / "data" / "irma4u_robot.json").read_bytes()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the JSON's documented pulley-frame warning
        robot = cdpr_pin.load_grab_json(path)
    assert robot.n_cables == 4
    with pytest.raises(RobotDescriptionError, match="irma4u"):
        bologna_robot_json("no_such_robot")
