"""CASPR import: cable lengths of the imported robot equal lengths computed independently,
straight from the XML attachment points (own XML reading and rotation matrices here)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from any_robots import load_yaml_robot

from cdpr_pin.exceptions import CdprError, RobotDescriptionError
from cdpr_pin.importers import caspr

DATA = Path(__file__).resolve().parent / "data" / "caspr"
LIST = DATA / "models_list.csv"
MODELS = ["CoGiRo", "IPAnema 1", "NIST RoboCrane"]


# -- independent reference: CASPR semantics re-implemented from the XML -------------------------
def _rot(axis: int, angle: float) -> np.ndarray:
    """Rotation about the x (0), y (1) or z (2) axis, right-handed."""
    c, s = np.cos(angle), np.sin(angle)
    if axis == 0:
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == 1:
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _floats(text) -> np.ndarray:
    return np.array([float(v) for v in text.split()])


def xml_lengths(bodies_xml, cables_xml, q, cable_set=None) -> np.ndarray:
    """Polyline lengths through the attachments at CASPR coordinates q: world points for link
    0, ``location + q[:3] + Rx(a) Ry(b) Rz(g) (loc [+ com if 'com'])`` for link 1."""
    link = ET.parse(bodies_xml).getroot().find(".//link_rigid")
    origin = _floats(link.find("parent/location").text) + q[:3]
    com = _floats(link.find("physical/com_location").text)
    R = _rot(0, q[3]) @ _rot(1, q[4]) @ _rot(2, q[5])
    root = ET.parse(cables_xml).getroot()
    wanted = cable_set or root.get("default_cable_set")
    cable_set = next(s for s in root.findall("cable_set") if s.get("id") == wanted)
    out = []
    for cable in cable_set:
        points = []
        for att in cable.find("attachments"):
            loc = _floats(att.find("location").text)
            if int(att.find("link").text) == 0:
                points.append(loc)
            else:
                ref = com if cable.get("attachment_reference") == "com" else 0.0
                points.append(origin + R @ (loc + ref))
        out.append(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
    return np.array(out)


def _poses(q0, count=6, seed=0):
    rng = np.random.default_rng(seed)
    spread = np.array([0.4, 0.4, 0.3, 0.25, 0.25, 0.4])
    return [q0] + [q0 + rng.uniform(-1, 1, 6) * spread for _ in range(count)]


def _import(tmp_path, bodies, cables, cable_set=None):
    report = caspr.convert(caspr.read_model(bodies, cables, cable_set), tmp_path)
    return load_yaml_robot(report.yaml), report


def _zeta(model, q):
    body = model.bodies[0]
    return np.concatenate([body.p_parent + q[:3], q[3:]])


@pytest.mark.parametrize("name", MODELS)
def test_lengths_equal_the_xml_attachment_points(tmp_path, name):
    bodies, cables = caspr.find_model(LIST, name)
    robot, report = _import(tmp_path, bodies, cables)
    model = caspr.read_model(bodies, cables)
    assert robot.n_cables == len(model.cables) >= 6
    np.testing.assert_allclose(robot.home_pose, _zeta(model, model.bodies[0].q_initial))
    for q in _poses(model.bodies[0].q_initial):
        lengths = robot.inverse_kinematics(_zeta(model, q)).lengths + report.length_offsets
        np.testing.assert_allclose(lengths, xml_lengths(bodies, cables, q), rtol=0, atol=1e-12)


def test_ipanema_second_cable_set(tmp_path):
    bodies, cables = caspr.find_model(LIST, "IPAnema 1")
    robot, report = _import(tmp_path, bodies, cables, "IROS_CASPR_2016")
    assert report.tension_limits == (0.0, 200.0)  # one cable has force_max 200 N
    assert report.force_limits.shape == (8, 2)
    assert any("per-cable force limits differ" in n for n in report.notes)
    for q in _poses(np.array([0, 0, 1.0, 0, 0, 0]), seed=4):
        np.testing.assert_allclose(
            robot.inverse_kinematics(q).lengths,
            xml_lengths(bodies, cables, q, "IROS_CASPR_2016"),
            atol=1e-12,
        )


def test_inertial_parameters(tmp_path):
    bodies, cables = caspr.find_model(LIST, "CoGiRo")
    robot, _ = _import(tmp_path, bodies, cables)
    assert robot.platform.mass == pytest.approx(91.058)
    np.testing.assert_allclose(robot.platform.p_PG, [-0.034, -0.013, 0.264])
    I_G = [[36.598, -0.453, 3.012], [-0.453, 35.982, -1.539], [3.012, -1.539, 25.439]]
    np.testing.assert_allclose(robot.platform.I_G, I_G)
    assert robot.n_cables == 8 and robot.orientation.name == "tait_bryan"
    np.testing.assert_allclose(robot.platform.gravity, [0.0, 0.0, -9.81])


def test_euler_xyz_is_tait_bryan(rng):
    from cdpr_pin.kinematics.orientation import get

    for e in rng.uniform(-1.5, 1.5, (5, 3)):
        R = _rot(0, e[0]) @ _rot(1, e[1]) @ _rot(2, e[2])
        np.testing.assert_allclose(get("tait_bryan").matrix(e), R, atol=1e-14)


def test_names_are_matched_case_insensitively():
    bodies, _ = caspr.find_model(LIST, "nist robocrane")  # CSV: NIST_RoboCrane; NIST_ROBOCRANE
    assert bodies.parent.name == "NIST_ROBOCRANE" and bodies.name == "NIST_RoboCrane_bodies.xml"
    with pytest.raises(caspr.CasprImportError, match="no model named"):
        caspr.find_model(LIST, "no such robot")


def _edit(src: Path, dst: Path, old: str, new: str) -> Path:
    text = src.read_text()
    assert old in text
    dst.write_text(text.replace(old, new, 1))
    return dst


def test_com_reference_and_inertia_about_the_joint(tmp_path):
    bodies, cables = caspr.find_model(LIST, "CoGiRo")
    model = caspr.read_model(bodies, cables)
    body = model.bodies[0]
    loc = np.array([0.5032, -0.4928, 0.0]) - body.p_PG  # cable 1 measured from the COG
    c2 = _edit(
        cables,
        tmp_path / "c.xml",
        '<cable_ideal name="cable 1" attachment_reference="joint">',
        '<cable_ideal name="cable 1" attachment_reference="com">',
    )
    new = "<location>{:.17g} {:.17g} {:.17g}</location>".format(*loc)
    c2 = _edit(c2, c2, "<location>0.5032 -0.4928 0.0</location>", new)
    r = body.p_PG
    I_O = body.I_G + body.mass * (r @ r * np.eye(3) - np.outer(r, r))  # parallel axes
    text = bodies.read_text().replace('ref="com"', 'ref="joint"')
    tags = {"Ixx": (0, 0), "Iyy": (1, 1), "Izz": (2, 2), "Ixy": (0, 1), "Ixz": (0, 2)}
    for tag, (i, j) in {**tags, "Iyz": (1, 2)}.items():
        start, end = text.index(f"<{tag}>"), text.index(f"</{tag}>")
        text = text[:start] + f"<{tag}>{I_O[i, j]:.17g}" + text[end:]
    b2 = tmp_path / "b.xml"
    b2.write_text(text)
    robot, _ = _import(tmp_path / "out", b2, c2)
    np.testing.assert_allclose(robot.platform.I_G, body.I_G, atol=1e-10)
    for q in _poses(body.q_initial):
        np.testing.assert_allclose(
            robot.inverse_kinematics(q).lengths, xml_lengths(bodies, cables, q), atol=1e-12
        )
        np.testing.assert_allclose(
            robot.inverse_kinematics(q).lengths, xml_lengths(b2, c2, q), atol=1e-12
        )


def test_eyelet_chain_gives_a_length_offset(tmp_path):
    """A cable through a fixed eyelet [base, base, platform]: D = the eyelet, offset = the
    constant segment."""
    bodies, cables = caspr.find_model(LIST, "NIST RoboCrane")
    eyelet = (
        "<attachment>\n          <link>0</link>\n          <location>-3.0 -1.7321 3.0</location>"
        "\n        </attachment>"
    )
    extra = eyelet.replace("-3.0 -1.7321 3.0", "-3.5 -2.0 3.2")
    c2 = _edit(cables, tmp_path / "c.xml", eyelet, extra + "\n        " + eyelet)
    robot, report = _import(tmp_path / "out", bodies, c2)
    expected = np.linalg.norm(np.array([-3.5, -2.0, 3.2]) - [-3.0, -1.7321, 3.0])
    assert report.length_offsets[0] == pytest.approx(expected, abs=1e-15)
    assert np.all(report.length_offsets[1:] == 0.0)
    assert any("length offset" in n for n in report.notes)
    for q in _poses(np.array([0, 0, 1.5, 0, 0, 0])):
        lengths = robot.inverse_kinematics(q).lengths + report.length_offsets
        np.testing.assert_allclose(lengths, xml_lengths(bodies, c2, q), atol=1e-12)


def _three_cables(tmp_path) -> Path:
    """NIST RoboCrane with cables 4-6 removed (an under-actuated CASPR model)."""
    _, cables = caspr.find_model(LIST, "NIST RoboCrane")
    root = ET.parse(cables).getroot()
    cable_set = root.find("cable_set")
    for cable in list(cable_set)[3:]:
        cable_set.remove(cable)
    path = tmp_path / "three.xml"
    ET.ElementTree(root).write(path)
    return path


def test_load_caspr_returns_a_robot(tmp_path):
    bodies, _ = caspr.find_model(LIST, "NIST RoboCrane")
    robot, report = caspr.load_caspr(bodies, _three_cables(tmp_path), tmp_path / "out")
    assert robot.n_cables == 3 and robot.free == (3, 4, 5)
    q = np.array([0.1, -0.2, 1.4, 0.05, 0.0, 0.1])
    np.testing.assert_allclose(
        robot.inverse_kinematics(q).lengths,
        xml_lengths(bodies, _three_cables(tmp_path), q),
        atol=1e-12,
    )
    assert report.urdf.is_file() and report.yaml.is_file()


def test_load_caspr_with_eight_cables(tmp_path):
    bodies, cables = caspr.find_model(LIST, "IPAnema 1")
    robot, _ = caspr.load_caspr(bodies, cables, tmp_path)
    assert robot.n_cables == 8


def test_unsupported_models_are_refused(tmp_path):
    assert issubclass(caspr.CasprImportError, RobotDescriptionError)
    assert issubclass(caspr.CasprImportError, CdprError)
    bodies, cables = caspr.find_model(LIST, "IPAnema 1")
    text = bodies.read_text()
    link = text[text.index("<link_rigid") : text.index("</link_rigid>") + len("</link_rigid>")]
    (tmp_path / "two.xml").write_text(text.replace(link, link + "\n" + link))
    with pytest.raises(caspr.CasprImportError, match="2 links"):
        caspr.convert(caspr.read_model(tmp_path / "two.xml", cables), tmp_path / "o1")
    (tmp_path / "planar.xml").write_text(text.replace("SPATIAL_EULER_XYZ", "PLANAR_XY"))
    with pytest.raises(caspr.CasprImportError, match="joint type 'PLANAR_XY'"):
        caspr.convert(caspr.read_model(tmp_path / "planar.xml", cables), tmp_path / "o2")
    elastic = tmp_path / "elastic.xml"
    elastic.write_text(cables.read_text().replace("cable_ideal", "cable_linear_spring"))
    model = caspr.read_model(bodies, elastic)
    with pytest.raises(caspr.CasprImportError, match="not an ideal cable"):
        caspr.convert(model, tmp_path / "o3")
    report = caspr.convert(model, tmp_path / "o4", allow_elastic=True)
    assert any("rigid cable" in n for n in report.notes)
    with pytest.raises(caspr.CasprImportError, match="cable set 'nope' not found"):
        caspr.read_model(bodies, cables, "nope")
    (tmp_path / "bad.xml").write_text("<bodies_system><links>")
    with pytest.raises(caspr.CasprImportError, match="cannot read"):
        caspr.read_model(tmp_path / "bad.xml", cables)
