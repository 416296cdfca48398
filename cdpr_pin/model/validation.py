"""Checks shared by the robot readers (pulley YAML, URDF, Bologna JSON).

Numbers must be real numbers (YAML/JSON ``true`` or ``"0.1"`` are rejected, not read as 1
or 0.1); inertias must be physical (principal moments >= 0 satisfying the triangle
inequality ``I1 + I2 >= I3``); gravity must be non-zero with a plausible magnitude; the
scale of a robot must be plausible in metres (pulley coordinates in millimetres are
caught). Every error is a :class:`RobotDescriptionError` naming the file and the entry.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from cdpr_pin.exceptions import RobotDescriptionError

if TYPE_CHECKING:
    from cdpr_pin.model.platform import Platform
    from cdpr_pin.model.robot import Robot


GRAVITY_RANGE = (0.1, 100.0)  # [m/s^2] plausible |g| (the Moon to 10 g)
SCALE_RATIO_MAX = 1000.0  # pulley span / platform size above which metres are implausible
INERTIA_RTOL = 1e-9


def is_real(value: Any) -> bool:
    """A real number (int or float, numpy scalars included), not a bool or a string."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )


def real_number(
    value: Any,
    where: str,
    minimum: float | None = None,
    positive: bool = False,
    error: type[Exception] = RobotDescriptionError,
) -> float:
    """A finite real number (``minimum`` inclusive, ``positive``: > 0); ``error`` is the
    exception class raised."""
    if not is_real(value) or not np.isfinite(value):
        raise error(f"{where}: expected a finite number, got {value!r}")
    if minimum is not None and value < minimum:
        raise error(f"{where}: must be >= {minimum}, got {value!r}")
    if positive and value <= 0:
        raise error(f"{where}: must be > 0, got {value!r}")
    return float(value)


def _flatten(value: Any, where: str) -> list:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (list, tuple)):
        return [value]
    return [x for item in value for x in _flatten(item, where)]


def real_array(
    value: Any,
    where: str,
    size: int | None,
    hint: str = "",
    error: type[Exception] = RobotDescriptionError,
) -> np.ndarray:
    """``size`` (None: any number of) finite real numbers from a (possibly nested) list, as
    a flat array; ``error`` is the exception class raised."""
    items = _flatten(value, where) if isinstance(value, (list, tuple, np.ndarray)) else None
    expected = f"{size or 'one or more'} finite numbers{hint}"
    if (
        items is None
        or not items
        or (size is not None and len(items) != size)
        or not all(is_real(x) for x in items)
    ):
        raise error(f"{where}: expected {expected}, got {value!r:.200}")
    arr = np.array(items, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise error(f"{where}: expected {expected}, got {value!r:.200}")
    return arr


def check_gravity(g: ArrayLike, where: str = "gravity") -> np.ndarray:
    """A gravity vector [m/s^2] with ``GRAVITY_RANGE[0] <= |g| <= GRAVITY_RANGE[1]``."""
    g = np.asarray(g, dtype=float)
    norm = float(np.linalg.norm(g))
    lo, hi = GRAVITY_RANGE
    if not lo <= norm <= hi:
        raise RobotDescriptionError(
            f"{where}: |g| = {norm:g} m/s^2 is not plausible; expected a vector in m/s^2 with "
            f"{lo:g} <= |g| <= {hi:g}, e.g. [0, 0, -9.81] (a robot hangs under gravity)"
        )
    return g


def check_inertia(mass: float, inertia: ArrayLike, where: str, triangle: bool = True) -> None:
    """Mass >= 0, finite symmetric inertia whose principal moments are >= 0 and (with
    ``triangle``) satisfy the triangle inequality (each <= the sum of the two others)."""
    I = np.asarray(inertia, dtype=float)
    if not np.isfinite(mass) or mass < 0:
        raise RobotDescriptionError(f"{where}: mass must be >= 0 kg, got {mass!r}")
    if I.shape != (3, 3) or not np.all(np.isfinite(I)):
        raise RobotDescriptionError(f"{where}: inertia must be a finite 3x3 matrix [kg m^2]")
    scale = max(np.abs(I).max(), 1e-300)
    tol = INERTIA_RTOL * scale
    if np.abs(I - I.T).max() > tol:
        raise RobotDescriptionError(f"{where}: inertia is not symmetric: {I.tolist()}")
    moments = np.linalg.eigvalsh(0.5 * (I + I.T))
    shown = ", ".join(f"{m:.6g}" for m in moments)
    if moments.min() < -tol:
        raise RobotDescriptionError(
            f"{where}: inertia has a negative principal moment (principal moments {shown} "
            "kg m^2); all must be >= 0"
        )
    if triangle and moments[2] > moments[0] + moments[1] + tol:
        raise RobotDescriptionError(
            f"{where}: inertia violates the triangle inequality I1 + I2 >= I3 (principal "
            f"moments {shown} kg m^2): no rigid body has it"
        )


def _inertial(link: Any, where: str) -> tuple[float, np.ndarray] | None:
    """(mass, inertia) of a URDF ``<link>`` element, or None without ``<inertial>``."""
    inertial = link.find("inertial")
    if inertial is None:
        return None
    mass = inertial.find("mass")
    tensor = inertial.find("inertia")
    try:
        m = float(mass.get("value", "0")) if mass is not None else 0.0
        get = (lambda k: float(tensor.get(k, "0"))) if tensor is not None else (lambda k: 0.0)
        ixx, ixy, ixz, iyy, iyz, izz = (get(k) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
    except ValueError as exc:
        raise RobotDescriptionError(f"{where}: inertial values must be numbers: {exc}") from None
    return m, np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def check_urdf_inertials(urdf_path: str | Path) -> None:
    """Check the ``<inertial>`` of every link of a URDF (mass, inertia), naming the link.

    Per link: masses and principal moments >= 0; the triangle inequality is checked on the
    rigid body the platform makes with its joints locked (:func:`check_platform_inertia`),
    since real URDFs carry degenerate placeholder inertias on tiny links (Go1's ``base``).

    The file is parsed strictly (``xml.etree``): malformed XML or bytes that are not in the
    declared encoding are reported here, before Pinocchio reads the file.
    """
    from xml.etree import ElementTree

    path = Path(urdf_path)
    try:
        root = ElementTree.parse(path).getroot()
    except (ElementTree.ParseError, OSError) as exc:
        raise RobotDescriptionError(f"{path}: cannot parse the URDF: {exc}") from None
    if root.tag != "robot":
        raise RobotDescriptionError(f"{path}: not a URDF (root element <{root.tag}>, not <robot>)")
    for link in root.iter("link"):
        where = f"{path}: link {link.get('name')!r}"
        found = _inertial(link, where)
        if found is not None:
            check_inertia(*found, where, triangle=False)


def check_platform_inertia(platform: Platform, where: str) -> None:
    """The locked platform is a physical rigid body: mass > 0, inertia about its COG with
    principal moments >= 0 that satisfy the triangle inequality."""
    check_inertia(platform.mass, platform.I_G, f"{where}: platform (joints locked)")


def check_scale(robot: Robot, where: str) -> None:
    """Reject a robot whose pulley span is implausibly large for its platform (a robot
    written in millimetres: 1.8 km cables) or whose platform is far larger than its mass
    distribution (anchors in millimetres)."""
    platform = robot.platform
    p_WD = robot.pulleys.p_WD
    span = float(np.max(np.linalg.norm(p_WD[:, None] - p_WD[None], axis=-1)))
    anchors = float(np.max(np.linalg.norm(robot.p_PA - platform.p_PG, axis=1)))
    gyration = float(np.sqrt(max(np.linalg.eigvalsh(platform.I_G).max(), 0.0) / platform.mass))
    size = max(anchors, gyration)
    if size > 0 and span > SCALE_RATIO_MAX * size:
        raise RobotDescriptionError(
            f"{where}: the pulley points span {span:.4g} m but the platform is {size:.3g} m "
            f"across ({span / size:.0f} times): are the pulley coordinates in millimetres? "
            "All lengths are in metres"
        )
    if gyration > 0 and anchors > SCALE_RATIO_MAX * gyration:
        raise RobotDescriptionError(
            f"{where}: anchors up to {anchors:.4g} m from the COG for a radius of gyration of "
            f"{gyration:.3g} m: are the anchor coordinates in millimetres? Lengths are in metres"
        )
