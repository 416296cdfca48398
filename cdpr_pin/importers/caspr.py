"""Import of CASPR robot models (darwinlau/CASPR ``data/model_config``) as URDF + pulley YAML.

CASPR's files, as its MATLAB sources read them: ``models_list.csv`` rows ``name, folder,
bodies.xml, cables.xml, ...`` (:func:`find_model`, case-insensitive); ``*_bodies.xml``
``<links><link_rigid>`` with ``<joint type q_initial>``, ``<physical>`` (``mass``,
``com_location`` = COG in the joint frame, ``<inertia ref="com"|"joint">``) and ``<parent>
<num><location>``; ``*_cables.xml`` ``<cable_set id>`` of ``<cable_ideal
attachment_reference="joint"|"com">`` with ``<properties>`` (``force_min``, ``force_max``)
and a chain of ``<attachment><link><location>`` (link 0 = the world): the cable is the
polyline through them, ``"com"`` locations are measured from the COG. ``SPATIAL_EULER_XYZ``:
``q = [x, y, z, a, b, g]``, ``R = Rx(a) Ry(b) Rz(g)`` (cdpr_pin's ``tait_bryan``), joint
origin at ``location + q[:3]``; gravity 9.81 m/s^2 along -z.

What maps
---------
- one ``link_rigid`` on the base with a ``SPATIAL_EULER_XYZ`` joint -> the platform link
  (frame P = the joint frame; inertia about the COG, ``ref="joint"`` converted with the
  parallel-axis theorem as CASPR does); ``q_initial`` -> ``home_pose``;
- point attachments, base points then platform points: D_i = the last base point, A_i = the
  first platform point; the other (constant) segments -> :attr:`CasprImport.length_offsets`
  (CASPR length = cdpr_pin length + offset); radius 0 (CASPR cables are point to point),
  pulley axes from :func:`~cdpr_pin.model.pulley_check.default_axes`;
- ``[max force_min, min force_max]`` -> ``tension_limits`` (one pair in cdpr_pin; the
  per-cable values are in :attr:`CasprImport.force_limits`, with a note);
- elastic cable types with ``allow_elastic=True`` (the stiffness is dropped, with a note).

What does not map (:class:`CasprImportError`): several links (MCDM/HCDM arms), other joints
(planar, spherical, prismatic), non-point attachments (``attachment_base_pulley``), cables
routed over several body segments, elastic cables without ``allow_elastic``. Ignored:
trajectories, operational spaces, variable-stiffness devices.
"""

from __future__ import annotations

import csv
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml
from numpy.typing import NDArray

from cdpr_pin.exceptions import RobotDescriptionError
from cdpr_pin.importers.grab_json import platform_urdf
from cdpr_pin.kinematics.orientation import get as get_parametrization
from cdpr_pin.model.pulley_check import default_axes

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


__all__ = [
    "CasprImport",
    "CasprImportError",
    "CasprModel",
    "convert",
    "find_model",
    "load_caspr",
    "read_model",
]

GRAVITY = 9.81  # [m/s^2], CASPR's SystemModel.GRAVITY_CONSTANT
JOINTS = {"SPATIAL_EULER_XYZ": "tait_bryan"}
IDEAL = "cable_ideal"
ELASTIC = (
    "cable_linear_spring",
    "cable_passive_linear_spring",
    "cable_vsd_flexure_linear",
    "cable_vsd_torsion_spring",
    "cable_vsd_polynomial",
)
_INERTIA_TAGS = {
    "Ixx": (0, 0),
    "Iyy": (1, 1),
    "Izz": (2, 2),
    "Ixy": (0, 1),
    "Ixz": (0, 2),
    "Iyz": (1, 2),
}


class CasprImportError(RobotDescriptionError):
    """A CASPR file that cannot be read or a model that cannot be mapped onto a cdpr_pin robot."""


@dataclass(frozen=True)
class CasprBody:
    """One ``link_rigid``: joint, inertial parameters (COG frame) and parent location."""

    name: str
    joint_type: str
    q_initial: np.ndarray  # (6,) CASPR joint coordinates [m, rad]
    mass: float  # [kg]
    p_PG: np.ndarray  # (3,) COG in the joint frame [m]
    I_G: np.ndarray  # (3, 3) about the COG, joint-frame axes [kg m^2]
    parent: int
    p_parent: np.ndarray  # (3,) joint location in the parent frame [m]


@dataclass(frozen=True)
class CasprCable:
    """One cable: XML tag, attachment reference, force limits [N] and attachment chain."""

    name: str
    kind: str
    reference: str  # "joint" or "com"
    force_limits: tuple[float, float]
    attachments: tuple  # ((tag, link, location (3,) or None), ...)


@dataclass(frozen=True)
class CasprModel:
    name: str
    bodies: tuple[CasprBody, ...]
    cable_set: str
    cables: tuple[CasprCable, ...]


@dataclass(frozen=True)
class CasprImport:
    """What :func:`convert` wrote and mapped, and every approximation (``notes``)."""

    urdf: Path
    yaml: Path
    home_pose: np.ndarray  # (6,) tait_bryan [m, rad]
    tension_limits: tuple[float, float]  # [N]
    force_limits: np.ndarray  # (n, 2) CASPR [force_min, force_max] per cable [N]
    length_offsets: np.ndarray  # (n,) [m]: CASPR length = cdpr_pin length + offset
    notes: tuple[str, ...] = field(default_factory=tuple)


# -- reading ---------------------------------------------------------------------------------
def _numbers(text: str, where: str, size: int | None = 3) -> np.ndarray:
    try:
        arr = np.array([float(v) for v in str(text).split()])
    except ValueError as exc:
        raise CasprImportError(f"{where}: expected numbers, got {text!r}") from exc
    if (size is not None and arr.size != size) or not np.all(np.isfinite(arr)):
        raise CasprImportError(f"{where}: expected {size} finite numbers, got {text!r}")
    return arr


def _text(elem: Any, tag: str, where: str) -> str:
    child = elem.find(tag)
    if child is None or child.text is None:
        raise CasprImportError(f"{where}: missing <{tag}>")
    return child.text.strip()


def _parse(path: Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise CasprImportError(f"cannot read CASPR file {path}: {exc}") from exc


def _inertia_about_cog(
    inertia: ET.Element, mass: float, p_PG: NDArray[np.float64], where: str
) -> np.ndarray:
    I = np.zeros((3, 3))
    for tag, (i, j) in _INERTIA_TAGS.items():
        I[i, j] = I[j, i] = _numbers(_text(inertia, tag, where), f"{where}.{tag}", 1)[0]
    ref = inertia.get("ref", "")
    if ref == "joint":  # CASPR BodyModelRigid: I_G = I_O - m (|r|^2 I - r r^T)
        return I - mass * (p_PG @ p_PG * np.eye(3) - np.outer(p_PG, p_PG))
    if ref != "com":
        raise CasprImportError(f"{where}: inertia ref must be 'com' or 'joint', got {ref!r}")
    return I


def _body(link: Any, where: str) -> CasprBody:
    if link.tag != "link_rigid":
        raise CasprImportError(f"{where}: unsupported link type <{link.tag}>")
    joint, physical, parent = (link.find(t) for t in ("joint", "physical", "parent"))
    for elem, tag in ((joint, "joint"), (physical, "physical"), (parent, "parent")):
        if elem is None:
            raise CasprImportError(f"{where}: missing <{tag}>")
    q0 = joint.get("q_initial")
    mass = _numbers(_text(physical, "mass", where), f"{where}.mass", 1)[0]
    p_PG = _numbers(_text(physical, "com_location", where), f"{where}.com_location")
    inertia = physical.find("inertia")
    if inertia is None:
        raise CasprImportError(f"{where}: missing <inertia>")
    return CasprBody(
        name=link.get("name", where),
        joint_type=joint.get("type", ""),
        q_initial=np.zeros(6) if q0 is None else _numbers(q0, f"{where}.q_initial", None),
        mass=float(mass),
        p_PG=p_PG,
        I_G=_inertia_about_cog(inertia, mass, p_PG, f"{where}.inertia"),
        parent=int(_text(parent, "num", f"{where}.parent")),
        p_parent=_numbers(_text(parent, "location", where), f"{where}.parent.location"),
    )


def read_bodies(path: str | Path) -> tuple[CasprBody, ...]:
    """Rigid links of a ``*_bodies.xml`` (``<bodies_system><links>`` or ``<links>`` root)."""
    path = Path(path)
    root = _parse(path)
    links = root if root.tag == "links" else root.find("links")
    if links is None:
        raise CasprImportError(f"{path}: no <links> element (root <{root.tag}>)")
    return tuple(_body(link, f"{path.name}: links[{k}]") for k, link in enumerate(links))


def _cable(elem: Any, where: str) -> CasprCable:
    props = elem.find("properties")
    values = {} if props is None else {c.tag: (c.text or "").strip() for c in props}
    limits = []
    for key in ("force_min", "force_max"):
        text = values.get(key)
        limits.append(np.nan if text is None else _numbers(text, f"{where}.{key}", 1)[0])
    atts = elem.find("attachments")
    if atts is None:
        raise CasprImportError(f"{where}: missing <attachments>")
    chain = []
    for a in atts:
        loc = a.find("location")
        link = int(_text(a, "link", where)) if a.find("link") is not None else -1
        chain.append((a.tag, link, None if loc is None else _numbers(loc.text, where)))
    return CasprCable(
        name=elem.get("name", where),
        kind=elem.tag,
        reference=elem.get("attachment_reference", ""),
        force_limits=(float(limits[0]), float(limits[1])),
        attachments=tuple(chain),
    )


def read_cables(
    path: str | Path, cable_set: str | None = None
) -> tuple[str, tuple[CasprCable, ...]]:
    """``(set id, cables)`` of a ``*_cables.xml`` (default: its ``default_cable_set``)."""
    path = Path(path)
    root = _parse(path)
    if root.tag != "cables":
        raise CasprImportError(f"{path}: root element is <{root.tag}>, expected <cables>")
    wanted = cable_set or root.get("default_cable_set")
    sets = {s.get("id"): s for s in root.findall("cable_set")}
    if wanted not in sets:
        raise CasprImportError(f"{path}: cable set {wanted!r} not found; have {sorted(sets)}")  # type: ignore[type-var]
    where = f"{path.name}[{wanted}]"
    return wanted, tuple(_cable(e, f"{where} cable {k + 1}") for k, e in enumerate(sets[wanted]))  # type: ignore[return-value]


def read_model(
    bodies_xml: str | Path, cables_xml: str | Path, cable_set: str | None = None
) -> CasprModel:
    """A CASPR model from its bodies and cables XML files."""
    set_id, cables = read_cables(cables_xml, cable_set)
    name = Path(bodies_xml).name.removesuffix(".xml").removesuffix("_bodies")
    return CasprModel(name, read_bodies(bodies_xml), set_id, cables)


def find_model(
    models_list_csv: str | Path, name: str, root: str | Path | None = None
) -> tuple[Path, Path]:
    """(bodies XML, cables XML) of model ``name`` listed in CASPR's ``models_list.csv``.

    ``root``: folder the CSV's paths are relative to (default: the CSV's folder). Model,
    folder and file names are matched case-insensitively; a folder missing on the listed path
    is also looked up by its last component directly under ``root``.
    """
    csv_path = Path(models_list_csv)
    root = csv_path.parent if root is None else Path(root)
    try:
        with csv_path.open(newline="") as fh:
            rows = [r for r in csv.reader(fh) if len(r) >= 4]
    except OSError as exc:
        raise CasprImportError(f"cannot read {csv_path}: {exc}") from exc
    for row in rows:
        if row[0].strip().lower() == name.strip().lower():
            folder = _find(root, [p for p in row[1].strip().split("/") if p])
            return _find(folder, [row[2].strip()]), _find(folder, [row[3].strip()])
    raise CasprImportError(f"{csv_path}: no model named {name!r}; have {[r[0] for r in rows]}")


def _find(root: Path, parts: list[str]) -> Path:
    cur = root
    for part in parts:
        hits = [p for p in cur.iterdir() if p.name.lower() == part.lower()] if cur.is_dir() else []
        if not hits:
            direct = [p for p in root.iterdir() if p.name.lower() == parts[-1].lower()]
            if direct:
                return direct[0]
            raise CasprImportError(f"{'/'.join(parts)!r} not found under {root}")
        cur = hits[0]
    return cur


# -- mapping ---------------------------------------------------------------------------------
def platform_body(model: CasprModel) -> CasprBody:
    """The single free-flying body of ``model``, or :class:`CasprImportError`."""
    if len(model.bodies) != 1:
        raise CasprImportError(
            f"{model.name}: {len(model.bodies)} links; cdpr_pin has one rigid platform "
            "(multi-link CASPR models (MCDM/HCDM) are not mapped)"
        )
    body = model.bodies[0]
    if body.parent != 0:
        raise CasprImportError(f"{model.name}: the link's parent is {body.parent}, not the base")
    if body.joint_type not in JOINTS:
        raise CasprImportError(
            f"{model.name}: joint type {body.joint_type!r} not mapped; only {sorted(JOINTS)} "
            "(a free 6-DoF platform)"
        )
    if body.q_initial.size != 6:
        raise CasprImportError(f"{model.name}: q_initial needs 6 values, got {body.q_initial}")
    return body


def _chain(cable: CasprCable, body: CasprBody, notes: list, allow_elastic: bool) -> tuple[Any, ...]:
    """(D (3,), a' (3,), constant length [m]) of one cable."""
    if cable.kind != IDEAL:
        if cable.kind not in ELASTIC or not allow_elastic:
            raise CasprImportError(
                f"{cable.name}: cable model <{cable.kind}> is not an ideal cable; cdpr_pin "
                "cables are inextensible (allow_elastic=True drops the elasticity)"
            )
        notes.append(f"{cable.name}: <{cable.kind}> imported as a rigid cable")
    if {tag for tag, _, _ in cable.attachments} != {"attachment"}:
        raise CasprImportError(f"{cable.name}: only point <attachment>s map onto cdpr_pin")
    links = [link for _, link, _ in cable.attachments]
    if links[0] != 0 or set(links) != {0, 1} or links != sorted(links):
        raise CasprImportError(
            f"{cable.name}: attachment links {links}; need base points (link 0) then platform "
            "points (link 1): one cable segment between base and platform"
        )
    if cable.reference not in ("joint", "com"):
        raise CasprImportError(f"{cable.name}: attachment_reference {cable.reference!r}")
    shift = body.p_PG if cable.reference == "com" else np.zeros(3)
    base = np.array([loc for _, link, loc in cable.attachments if link == 0])
    plat = np.array([loc + shift for _, link, loc in cable.attachments if link == 1])
    offset = float(sum(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum() for pts in (base, plat)))
    if len(base) + len(plat) > 2:
        notes.append(f"{cable.name}: constant segments, length offset {offset:.6g} m")
    return base[-1], plat[0], offset


def _urdf_text(name: str, body: CasprBody, p_PA: NDArray[np.float64], header: str) -> str:
    """The platform URDF (the writer of the Bologna import, with this file's header)."""
    fields = SimpleNamespace(name=name, mass=body.mass, p_PG=body.p_PG, I_G=body.I_G, p_PA=p_PA)
    lines = platform_urdf(fields).splitlines()  # type: ignore[arg-type]
    comment = ["<!--", *[f"  {h}" for h in header.splitlines()], "-->"]
    return "\n".join([lines[0], *comment, *lines[2:], ""])


def _tension_limits(force_limits: np.ndarray, notes: list) -> tuple[float, float]:
    lo, hi = force_limits[:, 0], force_limits[:, 1]
    limits = (
        float(np.nanmax(lo)) if np.isfinite(lo).any() else 0.0,
        float(np.nanmin(hi)) if np.isfinite(hi).any() else float("inf"),
    )
    if not (np.all(lo == lo[0]) and np.all(hi == hi[0])):
        notes.append(
            f"per-cable force limits differ ({lo.tolist()} .. {hi.tolist()} N); "
            f"tension_limits = [max force_min, min force_max] = {list(limits)}"
        )
    if not 0.0 <= limits[0] < limits[1]:
        raise CasprImportError(f"force limits {list(limits)} N: need 0 <= force_min < force_max")
    return limits


def _rounded(v: NDArray[np.float64]) -> list[float]:
    return [round(float(x), 12) + 0.0 for x in v]  # + 0.0: no negative zeros


def _yaml_text(name: str, D: Any, axes: Any, home: Any, limits: Any, header: str) -> str:
    cables = [
        {
            "name": f"cable_{i + 1}",
            "anchor_frame": f"anchor_{i + 1}",
            "pulley_point": [float(v) for v in D[i]],
            "radius": 0.0,
            "axes": {k: _rounded(axes[i][:, c]) for c, k in enumerate("xyz")},
        }
        for i in range(len(D))
    ]
    data = {
        "name": name,
        "urdf": "platform.urdf",
        "orientation": "tait_bryan",
        "gravity": [0.0, 0.0, -GRAVITY],
        "home_pose": [float(v) for v in home],
        "tension_limits": list(limits) if np.isfinite(limits[1]) else None,
        "cables": cables,
    }
    if data["tension_limits"] is None:
        del data["tension_limits"]
    text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None)
    return "".join(f"# {line}\n" for line in header.splitlines()) + text


def convert(
    model: CasprModel,
    out_dir: str | Path,
    name: str | None = None,
    source: str = "",
    allow_elastic: bool = False,
) -> CasprImport:
    """Write ``platform.urdf`` and ``pulleys.yaml`` of ``model`` into ``out_dir``.

    ``source``: provenance text for the file headers (repository, path, commit, license).
    """
    body = platform_body(model)
    name = name or model.name
    notes: list[str] = []
    parts = [_chain(c, body, notes, allow_elastic) for c in model.cables]
    D = np.array([p[0] for p in parts])
    p_PA = np.array([p[1] for p in parts])
    offsets = np.array([p[2] for p in parts])
    force_limits = np.array([c.force_limits for c in model.cables], dtype=float)
    limits = _tension_limits(force_limits, notes)
    q0 = body.q_initial
    home = np.concatenate([body.p_parent + q0[:3], q0[3:]])
    R0 = get_parametrization("tait_bryan").matrix(home[3:])
    axes = default_axes(D, home[:3] + p_PA @ R0.T, home[:3])
    notes.append(f"gravity {GRAVITY} m/s^2 along -z (CASPR); pulley radii 0 (point to point)")
    header = (
        f"Imported by cdpr_pin.importers.caspr from the CASPR model {model.name!r}, cable set "
        f"{model.cable_set!r}.\n{source}\nMass {body.mass:g} kg, COG {body.p_PG.tolist()} m in "
        "P (com_location);\nframe P = the CASPR joint frame of the link.\nPulley axes: "
        "cdpr_pin.model.pulley_check.default_axes (r = 0: they change no length).\n"
        + "".join(f"Note: {n}\n" for n in notes)
    )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    urdf, yaml_path = out / "platform.urdf", out / "pulleys.yaml"
    urdf.write_text(_urdf_text(name, body, p_PA, header))
    yaml_path.write_text(_yaml_text(name, D, axes, home, limits, header))
    return CasprImport(urdf, yaml_path, home, limits, force_limits, offsets, tuple(notes))


def load_caspr(
    bodies_xml: str | Path,
    cables_xml: str | Path,
    out_dir: str | Path,
    cable_set: str | None = None,
    **options: Any,
) -> tuple[Robot, CasprImport]:
    """Convert a CASPR model into ``out_dir`` and load it: ``(Robot, CasprImport)``.

    ``options``: ``name``, ``source``, ``allow_elastic`` of :func:`convert`.
    """
    from cdpr_pin.model.loader import load_robot

    report = convert(read_model(bodies_xml, cables_xml, cable_set), out_dir, **options)
    return load_robot(None, report.yaml), report
