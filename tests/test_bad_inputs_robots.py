"""Bad-input corpus (issue 10), robot descriptions: pulley YAML, URDF, Bologna JSON.

Every case must raise the named CdprError subclass (any other exception fails the test)
with a message that names the file, the entry at fault and what is expected.
"""

from __future__ import annotations

import copy
import json
import re
import shutil
from pathlib import Path

import pytest
import yaml
from bad_input_helpers import expect

import cdpr_pin
from cdpr_pin.exceptions import FrameNotFound, RobotDescriptionError
from cdpr_pin.model.loader import embedded_paths, load_robot

DATA = Path(__file__).parent / "data"


# -- pulley YAML ----------------------------------------------------------------------------
@pytest.fixture
def thesis_files(tmp_path):
    urdf, yaml_path = embedded_paths("thesis")
    shutil.copy(urdf, tmp_path / "platform.urdf")
    return tmp_path, yaml.safe_load(yaml_path.read_text())


def _cable(key, value, index=0):
    def edit(data):
        data["cables"][index][key] = value

    return edit


def _top(key, value):
    def edit(data):
        data[key] = value

    return edit


def _delete(*keys):
    def edit(data):
        target = data
        for k in keys[:-1]:
            target = target[k]
        del target[keys[-1]]

    return edit


def _scale_pulleys(factor):
    def edit(data):
        for cable in data["cables"]:
            cable["pulley_point"] = [factor * v for v in cable["pulley_point"]]

    return edit


YAML_CASES = {
    "unknown_key": (_top("colour", "red"), r"unknown keys \['colour'\]"),
    "missing_cables": (_delete("cables"), r"missing 'cables'"),
    "empty_cables": (_top("cables", []), r"cables: expected a non-empty list"),
    "cable_not_mapping": (_top("cables", [[1, 2]]), r"cables\[0\]: expected a mapping"),
    "radius_string": (_cable("radius", "0.1"), r"cables\[0\]\.radius.*finite number.*'0\.1'"),
    "radius_true": (_cable("radius", True), r"cables\[0\]\.radius.*finite number.*True"),
    "radius_negative": (_cable("radius", -0.01), r"cables\[0\]\.radius.*>= 0"),
    "radius_nan": (_cable("radius", float("nan")), r"cables\[0\]\.radius.*finite"),
    "missing_radius": (_delete("cables", 1, "radius"), r"cables\[1\]: missing 'radius'"),
    "point_string": (_cable("pulley_point", ["1.5", 1.0, 0.0]), r"pulley_point.*3 finite"),
    "point_two_values": (_cable("pulley_point", [1.5, 1.0]), r"pulley_point.*3 finite"),
    "point_null": (_cable("pulley_point", [1.5, None, 0.0]), r"pulley_point.*3 finite"),
    "axes_missing_z": (_cable("axes", {"x": [1, 0, 0], "y": [0, 1, 0]}), r"missing \['z'\]"),
    "axes_skewed": (
        _cable("axes", {"x": [1, 0, 0], "y": [0.5, 1, 0], "z": [0, 0, 1]}),
        r"cables\[0\].*not orthonormal.*tolerance",
    ),
    "axes_left_handed": (
        _cable("axes", {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, -1]}),
        r"cables\[0\].*left-handed",
    ),
    "axes_and_rotation": (
        _cable("rotation", [[1, 0, 0], [0, 1, 0], [0, 0, 1]]),
        r"cables\[0\]: give exactly one of 'axes' or 'rotation'",
    ),
    "axes_string": (
        _cable("axes", {"x": ["1", 0, 0], "y": [0, 1, 0], "z": [0, 0, 1]}),
        r"axes\.x.*3 finite",
    ),
    "tolerance_nan": (_top("axes_tolerance", float("nan")), r"axes_tolerance.*finite number"),
    "tolerance_negative": (_top("axes_tolerance", -1.0), r"axes_tolerance.*> 0"),
    "tolerance_string": (_top("axes_tolerance", "loose"), r"axes_tolerance.*'loose'"),
    "orientation_unknown": (
        _top("orientation", "quaternion"),
        r"orientation: unknown parametrization 'quaternion'.*rpy",
    ),
    "controlled_string": (_top("controlled", "xyz"), r"controlled: expected a list.*'xyz'"),
    "controlled_too_few": (_top("controlled", ["x", "y", "z"]), r"need 4 distinct"),
    "controlled_unknown": (_top("controlled", ["x", "y", "z", "w"]), r"unknown coordinate 'w'"),
    "gravity_zero": (_top("gravity", [0, 0, 0]), r"gravity: \|g\| = 0 .*m/s\^2"),
    "gravity_mm": (_top("gravity", [0, 0, -9810.0]), r"gravity: \|g\| = 9810.*plausible"),
    "gravity_strings": (_top("gravity", ["0", "0", "-9.81"]), r"gravity.*3 finite numbers"),
    "home_pose_short": (_top("home_pose", [0, 0, -1, 0, 0]), r"home_pose.*6 finite"),
    "tension_limits_order": (_top("tension_limits", [5.0, 1.0]), r"tension_limits.*min < max"),
    "tension_limits_string": (_top("tension_limits", ["a", 1.0]), r"tension_limits.*2 finite"),
    "locked_not_mapping": (_top("locked_joints", [1, 2]), r"locked_joints: expected a mapping"),
    "locked_string": (_top("locked_joints", {"j1": "bent"}), r"locked_joints\.j1.*'bent'"),
    "locked_unknown_joint": (_top("locked_joints", {"j1": 0.1}), r"unknown joints \['j1'\]"),
    "anchor_frame_unknown": (_cable("anchor_frame", "nope"), r"frame 'nope' not found"),
    "anchor_both": (
        _cable("anchor", {"parent_frame": "platform", "position": [0, 0, 0]}),
        r"exactly one of 'anchor_frame' or 'anchor'",
    ),
    "cable_name_number": (_cable("name", 5), r"cables\[0\]\.name: expected a non-empty string"),
    "duplicate_names": (_cable("name", "cable_2"), r"duplicated cable names"),
    "pulleys_in_mm": (_scale_pulleys(1000.0), r"span .* m .*millimetres"),
    "urdf_missing": (_top("urdf", "missing.urdf"), r"URDF file not found.*missing\.urdf"),
    "six_cables_four_controlled": (
        lambda d: d["cables"].extend(
            [dict(d["cables"][0], name=f"c{k}", pulley_point=[k, 3.0, 0.0]) for k in (5, 6)]
        ),
        r"controlled: need 6 distinct coordinates \(all six with 6 cables\)",
    ),
    "far_side_wrap_not_bool": (
        _cable("far_side_wrap", "yes"),
        r"cables\[0\]\.far_side_wrap: expected true or false",
    ),
}


def _duplicate(data):
    data["cables"][1] = dict(data["cables"][0], name="other")


YAML_CASES["duplicate_cables"] = (_duplicate, r"'cable_1' and 'other' are duplicates")
EXCEPTIONS = {"anchor_frame_unknown": FrameNotFound}


@pytest.mark.parametrize("case", sorted(YAML_CASES))
def test_bad_pulley_yaml(thesis_files, case):
    folder, data = thesis_files
    edit, pattern = YAML_CASES[case]
    data = copy.deepcopy(data)
    edit(data)
    path = folder / "pulleys.yaml"
    path.write_text(yaml.safe_dump(data))
    exc = EXCEPTIONS.get(case, RobotDescriptionError)
    expect(lambda: load_robot(None, path), exc, re.escape(str(path)), pattern)


@pytest.mark.parametrize(
    ("content", "pattern"),
    [
        (b"name: caf\xe9\ncables: []\n", r"not UTF-8 text"),
        (b"cables: [\n", r"invalid YAML"),
        (b"- 1\n- 2\n", r"top level must be a mapping"),
        (b"", r"top level must be a mapping"),
    ],
    ids=["latin1", "syntax", "list", "empty"],
)
def test_unreadable_pulley_yaml(tmp_path, content, pattern):
    path = tmp_path / "pulleys.yaml"
    path.write_bytes(content)
    expect(lambda: load_robot(None, path), RobotDescriptionError, re.escape(str(path)), pattern)


def test_missing_or_folder_yaml(tmp_path):
    expect(lambda: load_robot(None, tmp_path / "no.yaml"), RobotDescriptionError, "cannot read")
    expect(lambda: load_robot(None, tmp_path), RobotDescriptionError, "cannot read")
    expect(lambda: load_robot("x.urdf", None), RobotDescriptionError, "pulley YAML .*required")


# -- URDF -----------------------------------------------------------------------------------
URDF_CASES = {
    "negative_inertia": (
        ('ixx="0.015"', 'ixx="-0.015"'),
        r"link 'platform'.*negative principal moment.*>= 0",
    ),
    "triangle_inequality": (
        ('ixx="0.015"', 'ixx="0.5"'),
        r"platform \(joints locked\).*triangle inequality I1 \+ I2 >= I3",
    ),
    "negative_mass": (('<mass value="1.0"/>', '<mass value="-1.0"/>'), r"mass must be >= 0"),
    "zero_mass": (('<mass value="1.0"/>', '<mass value="0.0"/>'), r"no mass.*inertials"),
    "nan_inertia": (('iyy="0.0108333333"', 'iyy="nan"'), r"inertia must be a finite 3x3"),
    "malformed_xml": (("</robot>", "</robt>"), r"cannot parse the URDF: mismatched tag"),
    "latin1_bytes": (("<robot", "<!-- caf\xe9 --><robot"), r"cannot parse the URDF: not well"),
}


@pytest.mark.parametrize("case", sorted(URDF_CASES))
def test_bad_urdf(thesis_files, case):
    folder, data = thesis_files
    (old, new), pattern = URDF_CASES[case]
    urdf = folder / "platform.urdf"
    text = urdf.read_text()
    assert old in text
    encoding = "latin-1" if case == "latin1_bytes" else "utf-8"
    urdf.write_bytes(text.replace(old, new, 1).encode(encoding))
    (folder / "pulleys.yaml").write_text(yaml.safe_dump(data))
    expect(lambda: load_robot(None, folder / "pulleys.yaml"), RobotDescriptionError,
           re.escape(urdf.name), pattern)  # fmt: skip


def test_anchors_in_millimetres(thesis_files):
    folder, data = thesis_files
    urdf = folder / "platform.urdf"
    text = urdf.read_text()
    scaled = re.sub(
        r'(<joint name="anchor_\d_joint".*?<origin xyz=")([^"]+)"',
        lambda m: m.group(1) + " ".join(str(1000 * float(v)) for v in m.group(2).split()) + '"',
        text,
        flags=re.S,
    )
    assert scaled != text
    urdf.write_text(scaled)
    (folder / "pulleys.yaml").write_text(yaml.safe_dump(data))
    expect(lambda: load_robot(None, folder / "pulleys.yaml"), RobotDescriptionError,
           "pulleys.yaml", r"anchor coordinates in millimetres")  # fmt: skip


# -- Bologna JSON ---------------------------------------------------------------------------
def _at(data, keys):
    for k in keys[:-1]:
        data = data[k]
    return data, keys[-1]


def _set(keys, value):
    def edit(data):
        target, key = _at(data, keys)
        target[key] = value

    return edit


def _remove(keys):
    def edit(data):
        target, key = _at(data, keys)
        del target[key]

    return edit


def _pulleys_mm(data):
    for act in data["actuator"]:
        act["pulley"]["pos_OD_glob"] = [[1000 * v[0]] for v in act["pulley"]["pos_OD_glob"]]


def _inactive(data):
    for act in data["actuator"]:
        act["active"] = False


JSON_CASES = {
    "parametrization": (
        _set(["rotation_parametrization"], "QUATERNION"),
        r"unknown rotation_parametrization 'QUATERNION'",
    ),
    "missing_platform": (_remove(["platform"]), r"missing 'platform'"),
    "mass_string": (_set(["platform", "mass"], "1.0"), r"platform\.mass.*finite number"),
    "mass_true": (_set(["platform", "mass"], True), r"platform\.mass.*True"),
    "inertia_negative": (
        _set(["platform", "inertia_mat_G_loc"], [[-1, 0, 0], [0, 1, 0], [0, 0, 1]]),
        r"inertia_mat_G_loc.*negative principal moment",
    ),
    "inertia_triangle": (
        _set(["platform", "inertia_mat_G_loc"], [[3, 0, 0], [0, 1, 0], [0, 0, 1]]),
        r"inertia_mat_G_loc.*triangle inequality",
    ),
    "inertia_2x2": (_set(["platform", "inertia_mat_G_loc"], [[1, 0], [0, 1]]), r"3x3"),
    "cog_strings": (
        _set(["platform", "pos_PG_loc"], [["0"], ["0"], ["0"]]),
        r"pos_PG_loc.*3 finite numbers",
    ),
    "grav_ax_not_unit": (_set(["platform", "grav_ax"], [[0], [0], [2.0]]), r"unit vector"),
    "ext_force": (_set(["platform", "ext_force_loc"], [[0], [1.0], [0]]), r"ext_force_loc"),
    "actuators_empty": (_set(["actuator"], []), r"'actuator' must be a non-empty list"),
    "actuator_not_object": (_set(["actuator", 0], 7), r"actuator\[0\]: expected an object"),
    "active_string": (_set(["actuator", 0, "active"], "yes"), r"active must be true or false"),
    "missing_winch": (_remove(["actuator", 1, "winch"]), r"actuator\[1\]: missing 'winch'"),
    "radius_negative": (_set(["actuator", 0, "pulley", "radius"], -0.1), r"radius.*>= 0"),
    "radius_string": (_set(["actuator", 0, "pulley", "radius"], "0"), r"radius.*finite number"),
    "l0_negative": (_set(["actuator", 3, "winch", "l0"], -1.0), r"actuator\[3\]\.winch\.l0"),
    "axes_not_orthonormal": (
        _set(["actuator", 0, "pulley", "vers_k"], [[0.0], [0.0], [1.0]]),
        r"cables\[0\]: pulley axes.*left-handed",
    ),
    "pulleys_in_mm": (_pulleys_mm, r"millimetres"),
    "no_active": (_inactive, r"no active actuator"),
}


@pytest.mark.parametrize("case", sorted(JSON_CASES))
def test_bad_bologna_json(tmp_path, case):
    data = json.loads((DATA / "thesis_grab.json").read_text())
    edit, pattern = JSON_CASES[case]
    edit(data)
    path = tmp_path / "robot.json"
    path.write_text(json.dumps(data))
    expect(lambda: cdpr_pin.load_grab_json(path), RobotDescriptionError,
           re.escape(str(path)), pattern)  # fmt: skip


@pytest.mark.parametrize(
    ("content", "pattern"),
    [
        (b'{"platform": "caf\xe9"}', r"not UTF-8"),
        (b"{", r"invalid JSON"),
        (b"[1, 2]", r"top level must be an object"),
    ],
    ids=["latin1", "syntax", "list"],
)
def test_unreadable_bologna_json(tmp_path, content, pattern):
    path = tmp_path / "robot.json"
    path.write_bytes(content)
    expect(lambda: cdpr_pin.load_grab_json(path), RobotDescriptionError, re.escape(str(path)),
           pattern)  # fmt: skip
