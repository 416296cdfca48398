"""Triangle meshes of the platform's URDF visuals, in the platform frame P.

The URDF is parsed with ``yourdfpy``; boxes, cylinders and spheres are meshed and mesh files
loaded with ``trimesh``. ``package://`` URIs are resolved against the installed
example-robot-data (``package://example-robot-data/robots/...``), its ``share`` folder
(``package://<name>/...``) and the URDF's folder. The link transforms come from the platform's
locked Pinocchio model: after :func:`pinocchio.buildReducedModel`, every link is a frame of the
free-flyer joint whose placement is ``T_P,link`` at the locked joint values (``locked_joints``
of the YAML), i.e. exactly the configuration whose lumped inertia the dynamics use.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cdpr_pin.exceptions import CdprError

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


class VisualsUnavailable(CdprError):
    """The URDF visuals cannot be drawn (no URDF, no visual, unresolved mesh file)."""


@dataclass(frozen=True)
class VisualMesh:
    """One URDF visual: ``vertices`` (N, 3) [m] in its link frame (scaled), ``faces`` (M, 3)."""

    link: str
    vertices: np.ndarray
    faces: np.ndarray
    origin: np.ndarray  # (4, 4) T_link,visual
    rgba: tuple | None  # material colour in [0, 1], None when the URDF gives none


def resolve_uri(filename: str, urdf_dir: Path) -> Path:
    """Local path of a URDF mesh ``filename`` (``package://``, ``file://`` or relative)."""
    if filename.startswith("file://"):
        return Path(filename[len("file://") :])
    candidates = []
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://") :].partition("/")
        try:
            from cdpr_pin.resources import example_robot_data_dir

            share = example_robot_data_dir().parent.parent
            candidates += [share / package / rest]
        except CdprError:
            pass
        candidates += [urdf_dir / rest, urdf_dir.parent / rest]
    else:
        candidates += [urdf_dir / filename]
    for path in candidates:
        if path.is_file():
            return path
    tried = ", ".join(str(c) for c in candidates)
    raise VisualsUnavailable(f"mesh file {filename!r} not found (tried {tried})")


def _rgba(material: Any, materials: Any) -> tuple | None:
    if material is None:
        return None
    if material.color is None and material.name in materials:
        material = materials[material.name]
    if material.color is None or material.color.rgba is None:
        return None
    return tuple(float(c) for c in material.color.rgba)


def _trimesh(geometry: Any, urdf_dir: Path) -> Any:
    import trimesh

    if geometry.box is not None:
        return trimesh.creation.box(extents=np.asarray(geometry.box.size, dtype=float))
    if geometry.cylinder is not None:
        return trimesh.creation.cylinder(geometry.cylinder.radius, geometry.cylinder.length)
    if geometry.sphere is not None:
        return trimesh.creation.icosphere(subdivisions=2, radius=geometry.sphere.radius)
    if geometry.mesh is not None:
        path = resolve_uri(geometry.mesh.filename, urdf_dir)
        try:
            mesh = trimesh.load(str(path), force="mesh")
        except Exception as exc:  # trimesh raises many types on broken files
            raise VisualsUnavailable(f"cannot load mesh {path}: {exc}") from exc
        if geometry.mesh.scale is not None:
            mesh.apply_scale(np.broadcast_to(np.asarray(geometry.mesh.scale, float), (3,)))
        return mesh
    raise VisualsUnavailable("visual without a box, cylinder, sphere or mesh geometry")


@functools.lru_cache(maxsize=8)
def urdf_visuals(urdf_path: str) -> tuple[VisualMesh, ...]:
    """Every visual of the URDF (cached per path); raises :class:`VisualsUnavailable`."""
    import yourdfpy

    urdf_dir = Path(urdf_path).resolve().parent
    try:
        urdf = yourdfpy.URDF.load(
            urdf_path, build_scene_graph=False, load_meshes=False, load_collision_meshes=False
        )
    except Exception as exc:
        raise VisualsUnavailable(f"yourdfpy cannot parse {urdf_path}: {exc}") from exc
    materials = {m.name: m for m in urdf.robot.materials if m.name}
    out = []
    for link in urdf.robot.links:
        for visual in link.visuals:
            mesh = _trimesh(visual.geometry, urdf_dir)
            origin = np.eye(4) if visual.origin is None else np.asarray(visual.origin, float)
            out.append(
                VisualMesh(
                    link.name,
                    np.asarray(mesh.vertices, dtype=np.float32),
                    np.asarray(mesh.faces, dtype=np.uint32),
                    origin,
                    _rgba(visual.material, materials),
                )
            )
    if not out:
        raise VisualsUnavailable(f"{urdf_path} has no visual")
    return tuple(out)


def link_placements(model: Any) -> dict[str, np.ndarray]:
    """``{link: T_P,link}`` (4, 4) of the BODY frames of the locked model (P = root joint)."""
    import pinocchio as pin

    out = {}
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint == 1:
            out[frame.name] = np.asarray(frame.placement.homogeneous)
    return out


def platform_visuals(robot: Robot) -> list[tuple[VisualMesh, np.ndarray]]:
    """``[(visual, T_P,visual)]`` of the robot's URDF; raises :class:`VisualsUnavailable`."""
    urdf_path = getattr(robot, "urdf_path", None)
    if urdf_path is None:
        raise VisualsUnavailable("the robot keeps no URDF path")
    placements = link_placements(robot.platform.model)
    out = []
    for visual in urdf_visuals(str(urdf_path)):
        if visual.link not in placements:
            raise VisualsUnavailable(f"link {visual.link!r} is not a frame of the platform model")
        out.append((visual, placements[visual.link] @ visual.origin))
    return out
