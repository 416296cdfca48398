"""Robot description: the pulley YAML schema, validated into arrays (see docs/yaml_schema.md).

A robot is a URDF (the platform) plus a YAML file that lists, for every cable, the anchor
frame ``A_i`` on the platform, the pulley point ``D_i`` (world), the pulley axes
``x_i, y_i, z_i`` (world; ``z_i`` is the swivel axis) and the pulley radius ``r_i``.
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from cdpr_pin.exceptions import ParametrizationError, RobotDescriptionError
from cdpr_pin.kinematics import orientation as orientations
from cdpr_pin.model.validation import check_gravity, is_real, real_array, real_number
from cdpr_pin.resources import example_robot_data_dir

TOP_KEYS = {
    "name",
    "urdf",
    "orientation",
    "gravity",
    "controlled",
    "axes_tolerance",
    "home_pose",
    "locked_joints",
    "cables",
    "tension_limits",
}
CABLE_KEYS = {
    "name",
    "anchor_frame",
    "anchor",
    "pulley_point",
    "axes",
    "rotation",
    "radius",
    "far_side_wrap",
}
ANCHOR_KEYS = {"parent_frame", "position"}
DEFAULT_AXES_TOLERANCE = 0.01
ERD_SCHEME = "example-robot-data://"  # `urdf:` prefix for files of example-robot-data


def _resolve_urdf(urdf: str, base_dir: Path | None) -> Path:
    if urdf.startswith(ERD_SCHEME):
        return example_robot_data_dir() / urdf[len(ERD_SCHEME) :]
    return Path(urdf) if base_dir is None else base_dir / urdf


@dataclass(frozen=True)
class AnchorSpec:
    """Where cable ``i`` is attached: an existing frame, or a point in a parent frame."""

    frame: str  # name of the anchor frame in the model (created if `parent_frame` is set)
    parent_frame: str | None = None
    position: np.ndarray | None = None  # (3,) in the parent frame [m]


@dataclass(frozen=True)
class PulleySpec:
    """Pulley set of a robot, stacked over cables (n = number of cables)."""

    names: tuple[str, ...]
    anchors: tuple[AnchorSpec, ...]
    p_WD: np.ndarray  # (n, 3) pulley points D_i in world [m]
    R_WD: np.ndarray  # (n, 3, 3) columns = x_i, y_i, z_i in world
    radius: np.ndarray  # (n,) [m]
    far_side_wrap: tuple[str, ...] = ()  # cables that wrap the far side of their pulley by design

    @property
    def n_cables(self) -> int:
        return len(self.names)


@dataclass(frozen=True)
class RobotSpec:
    """Everything the YAML says about a robot besides the URDF itself."""

    name: str
    pulleys: PulleySpec
    urdf: Path | None = None
    orientation: str = "rpy"
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    controlled: tuple | None = None
    home_pose: np.ndarray | None = None
    locked_joints: dict = field(default_factory=dict)
    tension_limits: Sequence[float] | None = None


def _vector(value: Any, where: str, size: int = 3, unit: str = "m") -> np.ndarray:
    return real_array(value, where, size, f" [{unit}]")


def name_source(exc: RobotDescriptionError, source: str) -> RobotDescriptionError:
    """``exc`` (same class and attributes) with its message prefixed by ``source``."""
    if exc.args and not str(exc.args[0]).startswith(source):
        exc.args = (f"{source}: {exc.args[0]}", *exc.args[1:])
    return exc


def _string(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value:
        raise RobotDescriptionError(f"{where}: expected a non-empty string, got {value!r}")
    return value


def nearest_rotation(A: np.ndarray, where: str, tolerance: float) -> np.ndarray:
    """Nearest rotation matrix (SVD) to ``A``; reject ``A`` farther than ``tolerance``."""
    U, _, Vt = np.linalg.svd(A)
    R = U @ Vt
    if np.linalg.det(R) < 0:
        raise RobotDescriptionError(f"{where}: axes are left-handed (det < 0)")
    deviation = np.abs(A - R).max()
    if deviation > tolerance:
        raise RobotDescriptionError(
            f"{where}: axes are not orthonormal (largest deviation {deviation:.3g} from the "
            f"nearest rotation, tolerance {tolerance:g})"
        )
    return R


def _check_keys(data: dict, allowed: set, where: str) -> None:
    if not isinstance(data, dict):
        raise RobotDescriptionError(f"{where}: expected a mapping, got {type(data).__name__}")
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise RobotDescriptionError(f"{where}: unknown keys {unknown}; allowed: {sorted(allowed)}")


def _parse_axes(cable: dict, where: str, tolerance: float) -> np.ndarray:
    if ("axes" in cable) == ("rotation" in cable):
        raise RobotDescriptionError(f"{where}: give exactly one of 'axes' or 'rotation'")
    if "rotation" in cable:
        rows = cable["rotation"]
        if not isinstance(rows, list) or len(rows) != 3:
            raise RobotDescriptionError(f"{where}.rotation: expected a 3x3 matrix (3 rows)")
        A = real_array(rows, f"{where}.rotation", 9, " (a 3x3 matrix, rows)").reshape(3, 3)
    else:
        axes = cable["axes"]
        _check_keys(axes, {"x", "y", "z"}, f"{where}.axes")
        missing = {"x", "y", "z"} - set(axes)
        if missing:
            raise RobotDescriptionError(f"{where}.axes: missing {sorted(missing)}")
        A = np.column_stack([_vector(axes[k], f"{where}.axes.{k}", 3, "-") for k in "xyz"])
    return nearest_rotation(A, f"{where}: pulley axes", tolerance)


def _parse_anchor(cable: dict, where: str) -> AnchorSpec:
    if ("anchor_frame" in cable) == ("anchor" in cable):
        raise RobotDescriptionError(f"{where}: give exactly one of 'anchor_frame' or 'anchor'")
    if "anchor_frame" in cable:
        return AnchorSpec(frame=_string(cable["anchor_frame"], f"{where}.anchor_frame"))
    anchor = cable["anchor"]
    _check_keys(anchor, ANCHOR_KEYS, f"{where}.anchor")
    if "parent_frame" not in anchor or "position" not in anchor:
        raise RobotDescriptionError(f"{where}.anchor: needs 'parent_frame' and 'position'")
    name = f"{cable.get('name', where)}_anchor"
    return AnchorSpec(
        frame=name,
        parent_frame=_string(anchor["parent_frame"], f"{where}.anchor.parent_frame"),
        position=_vector(anchor["position"], f"{where}.anchor.position"),
    )


def parse_pulleys(cables: Any, tolerance: float = DEFAULT_AXES_TOLERANCE) -> PulleySpec:
    """Validate the ``cables`` list of the YAML into a :class:`PulleySpec`."""
    if not isinstance(cables, list) or not cables:
        raise RobotDescriptionError(f"cables: expected a non-empty list, got {cables!r}")
    names, anchors, points, rotations, radii, far_side = [], [], [], [], [], []
    for i, cable in enumerate(cables):
        where = f"cables[{i}]"
        _check_keys(cable, CABLE_KEYS, where)
        for key in ("pulley_point", "radius"):
            if key not in cable:
                raise RobotDescriptionError(f"{where}: missing {key!r}")
        name = _string(cable.get("name", f"cable_{i + 1}"), f"{where}.name")
        radius = real_number(cable["radius"], f"{where}.radius [m]", minimum=0.0)
        far = cable.get("far_side_wrap", False)
        if not isinstance(far, bool):
            raise RobotDescriptionError(
                f"{where}.far_side_wrap: expected true or false, got {far!r}"
            )
        if far:
            far_side.append(name)
        names.append(name)
        anchors.append(_parse_anchor(cable, where))
        points.append(_vector(cable["pulley_point"], f"{where}.pulley_point"))
        rotations.append(_parse_axes(cable, where, tolerance))
        radii.append(float(radius))
    _check_duplicates(names, anchors, points)
    return PulleySpec(
        tuple(names),
        tuple(anchors),
        np.array(points),
        np.array(rotations),
        np.array(radii),
        tuple(far_side),
    )


def _check_duplicates(names: Sequence[str], anchors: Any, points: Any) -> None:
    if len(set(names)) != len(names):
        raise RobotDescriptionError(f"duplicated cable names: {names}")
    seen: dict[Any, Any] = {}
    for name, anchor, point in zip(names, anchors, points):
        key = (anchor.frame, tuple(np.round(point, 9)))
        if key in seen:
            raise RobotDescriptionError(
                f"cables {seen[key]!r} and {name!r} are duplicates (same anchor and pulley)"
            )
        seen[key] = name


def load_yaml(path: str | Path) -> dict:
    """Read a UTF-8 YAML mapping with a clear error on I/O, encoding or syntax problems."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise RobotDescriptionError(
            f"{path}: not UTF-8 text (byte {exc.start}): save the YAML file as UTF-8"
        ) from exc
    except OSError as exc:
        raise RobotDescriptionError(f"cannot read {path}: {exc}") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise RobotDescriptionError(f"{path}: invalid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise RobotDescriptionError(f"{path}: the top level must be a mapping")
    return data


def read_robot_spec(path: str | Path) -> RobotSpec:
    """Load and validate a pulley YAML file; errors name the file."""
    path = Path(path)
    data = load_yaml(path)
    try:
        return parse_robot_spec(data, path.parent)
    except RobotDescriptionError as exc:
        name_source(exc, str(path))
        raise


def _orientation(value: Any) -> str:
    if isinstance(value, str):
        with contextlib.suppress(ParametrizationError):
            return orientations.get(value).name
    raise RobotDescriptionError(
        f"orientation: unknown parametrization {value!r}; expected one of "
        f"{list(orientations.names())}"
    )


def _controlled(value: Any) -> tuple:
    if not isinstance(value, list) or not all(
        isinstance(c, str) or (is_real(c) and float(c).is_integer()) for c in value
    ):
        raise RobotDescriptionError(
            f"controlled: expected a list of coordinate names or indices, e.g. [x, y, z, yaw], "
            f"got {value!r}"
        )
    return tuple(value)


def _locked_joints(value: Any) -> dict:
    if not isinstance(value, dict):
        raise RobotDescriptionError(
            f"locked_joints: expected a mapping joint: angle, got {value!r}"
        )
    return {str(k): real_number(v, f"locked_joints.{k} [rad or m]") for k, v in value.items()}


def _axes_tolerance(data: Any) -> float:
    value = data.get("axes_tolerance", DEFAULT_AXES_TOLERANCE)
    return real_number(value, "axes_tolerance (largest deviation from a rotation)", positive=True)


def parse_robot_spec(data: dict, base_dir: Path | None = None) -> RobotSpec:
    """Validate a whole pulley YAML mapping into a :class:`RobotSpec`."""
    _check_keys(data, TOP_KEYS, "top level")
    if "cables" not in data:
        raise RobotDescriptionError("top level: missing 'cables'")
    pulleys = parse_pulleys(data["cables"], _axes_tolerance(data))
    urdf = data.get("urdf")
    if urdf is not None:
        urdf = _resolve_urdf(_string(urdf, "urdf"), base_dir)
    spec = dict(name=_string(str(data.get("name", "robot")), "name"), pulleys=pulleys, urdf=urdf)
    if "orientation" in data:
        spec["orientation"] = _orientation(data["orientation"])
    if "gravity" in data:
        spec["gravity"] = check_gravity(_vector(data["gravity"], "gravity", 3, "m/s^2"))
    if "controlled" in data:
        spec["controlled"] = _controlled(data["controlled"])
    if "home_pose" in data:
        spec["home_pose"] = _vector(data["home_pose"], "home_pose", 6, "m, rad")
    if "locked_joints" in data:
        spec["locked_joints"] = _locked_joints(data["locked_joints"])
    if "tension_limits" in data:
        lo, hi = _vector(data["tension_limits"], "tension_limits", 2, "N")
        if not 0 <= lo < hi:
            raise RobotDescriptionError(
                f"tension_limits: need 0 <= min < max [N], got [{lo:g}, {hi:g}]"
            )
        spec["tension_limits"] = (float(lo), float(hi))
    return RobotSpec(**spec)  # type: ignore[arg-type]
