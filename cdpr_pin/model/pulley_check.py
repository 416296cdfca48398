"""The pulley-frame convention, and a load-time check that a frame follows it.

Convention (thesis Sec. 2.1, Eqs. 2.3-2.23, as :mod:`cdpr_pin.kinematics.cables` computes
it), for cable i with pulley frame ``D_i x_i y_i z_i`` (the columns of ``R_WD``) and
``varrho = a - d``:

- ``z_i`` is the swivel axis, through D_i and tangent to the pulley groove at D_i. The cable
  arrives along the swivel axis **travelling in the +z_i direction** (the winch is on the
  -z_i side).
- swivel angle ``sigma = atan2(y_i . varrho, x_i . varrho)`` (Eq. 2.10), in (-pi, pi]: zero
  when the pulley plane contains +x_i, positive from x_i towards y_i (right-handed about z_i).
  ``u = cos(sigma) x_i + sin(sigma) y_i`` points from D_i to the pulley centre
  ``C = D + r u``; ``w = -sin(sigma) x_i + cos(sigma) y_i`` is the pulley plane's normal.
- tangency angle psi (Eq. 2.18): the cable leaves the groove at ``B = C + r n``,
  ``n = cos(psi) u + sin(psi) z_i``, along ``t = sin(psi) u - cos(psi) z_i`` towards A. The
  wrapped arc D -> B covers the +z_i half of the groove, angle ``pi - psi``, length
  ``r (pi - psi)`` (Eq. 2.23): psi = pi no wrap (A straight ahead on +z_i), psi = pi/2 a
  quarter turn (the cable leaves along u), psi -> 0 half a turn (A behind the pulley).
- flipping z_i (and y_i, to stay right-handed) keeps u, C and ``|CA|`` and mirrors psi:
  ``psi' = 2 acos(r / |CA|) - psi``, ``l' - l = r (psi - psi')`` and ``sigma' = -sigma``.
  A design that wraps w degrees therefore wraps about ``180 - w`` once flipped.

:func:`check_pulleys` evaluates every cable at a pose (default the home pose) and reports:

- ``large_wrap`` (r > 0): the wrap ``pi - psi`` exceeds ``wrap_limit_deg`` (100 deg): the
  cable leaves the pulley on the side away from the platform relative to its incoming
  direction, typical of a z_i entered with the wrong sign; ``wrap_past_half`` when psi < 0;
- ``axis_away`` (r > 0, with a large wrap): z_i points away from the workspace
  (``z_i . (c - d_i) < 0``, c the centroid of the anchors at the pose);
- ``near_axis`` (any r): the anchor lies within ``axis_angle_deg`` (5 deg) of the swivel axis
  line, where sigma is ill-conditioned (undefined on the axis).

Notes only (never warned): ``perpendicular_axis`` (a wrap between 90 deg and the limit: z_i
is nearly perpendicular to the cable and the side cannot be judged), ``swivel_near_pi``
(``|sigma|`` > 170 deg: the workspace straddles the atan2 cut), and the side findings of an
r = 0 pulley (the side changes no length, tension or length Jacobian, only sigma and psi;
the thesis's own Table 3.2 has two such axes). Cables listed in ``far_side_wrap`` wrap the
far side by design: their side findings are notes too.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.kinematics import cables
from cdpr_pin.warnings import PulleyFrameWarning

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


__all__ = ["Finding", "PulleyFrameReport", "check_pulleys", "default_axes", "flipped_axis"]

WRAP_LIMIT_DEG = 100.0
AXIS_ANGLE_DEG = 5.0
SWIVEL_CUT_DEG = 170.0


@dataclass(frozen=True)
class Finding:
    """One observation about one cable; ``severity`` is "warning" or "note"."""

    cable: str
    code: str
    severity: str
    message: str


@dataclass(frozen=True)
class PulleyFrameReport:
    """Per-cable values at the checked pose (arrays (n,)) and the findings.

    ``side`` is +1 when the anchor is on the +z_i side (``varrho . z_i >= 0``), else -1;
    ``axis_cos`` is ``z_i . unit(c - d_i)``; ``axis_angle_deg`` the angle between varrho and
    the swivel axis line, in [0, 90] deg.
    """

    pose: np.ndarray  # (6,) [m, rad]
    names: tuple[str, ...]
    radius: np.ndarray  # [m]
    swivel_deg: np.ndarray  # in (-180, 180]
    tangency_deg: np.ndarray
    wrap_deg: np.ndarray  # 180 - tangency: the wrapped angle
    side: np.ndarray
    axis_cos: np.ndarray
    axis_angle_deg: np.ndarray
    findings: tuple[Finding, ...]

    @property
    def warnings(self) -> tuple[Finding, ...]:
        return tuple(f for f in self.findings if f.severity == "warning")

    @property
    def ok(self) -> bool:
        """No warning."""
        return not self.warnings

    def table(self) -> str:
        """Human-readable table (mm, deg)."""
        rows = [f"{'cable':>10} {'r[mm]':>6} {'sigma':>7} {'psi':>7} {'wrap':>7} side  z.c"]
        for k, name in enumerate(self.names):
            rows.append(
                f"{name:>10} {1e3 * self.radius[k]:6.1f} {self.swivel_deg[k]:7.1f} "
                f"{self.tangency_deg[k]:7.1f} {self.wrap_deg[k]:7.1f} {int(self.side[k]):+4d} "
                f"{self.axis_cos[k]:5.2f}"
            )
        return "\n".join(rows)


def _geometry_at(robot: Robot, pose: Any) -> tuple[Any, ...]:
    _, p_WA = robot.anchors_batch(pose[None])
    pul = robot.pulleys
    with np.errstate(divide="ignore", invalid="ignore"):
        g = cables.geometry(p_WA, pul.p_WD, pul.R_WD, pul.radius, check=False)
    return p_WA[0], g


def _cable_findings(
    name: str, r: Any, psi: Any, sigma: Any, values: Any, limits: Any, by_design: Any
) -> Any:
    """Findings of one cable: psi, sigma [rad]; ``values`` = (wrap [deg], axis_cos,
    axis angle [deg]); ``limits`` = (wrap limit, axis-angle limit) [deg]."""
    wrap, axis_cos, axis_angle = values
    wrap_limit, axis_limit = limits
    side_severity = "warning" if r > 0.0 and not by_design else "note"
    why = ""
    if side_severity == "note":
        why = " (r = 0: no length depends on the side)" if r == 0.0 else " (far_side_wrap)"
    flip = (
        "if the cable really arrives travelling along -z_i, negate z_i and y_i (if it wraps "
        "the far side by design: far_side_wrap: true)"
    )
    out = []
    if not np.isfinite(psi):
        return [Finding(name, "singular", "warning", f"{name}: geometry undefined at the pose")]
    if psi < 0.0:
        text = f"wraps {wrap:.1f} deg (> 180) around its pulley: the anchor is behind it"
        out.append(Finding(name, "wrap_past_half", side_severity, f"{name}: {text}{why}; {flip}"))
    elif wrap > wrap_limit:
        text = (
            f"wraps {wrap:.1f} deg (> {wrap_limit:g}) around its pulley (tangency "
            f"{math.degrees(psi):.1f} deg): it leaves on the side away from the platform"
        )
        out.append(Finding(name, "large_wrap", side_severity, f"{name}: {text}{why}; {flip}"))
    elif wrap > 90.0:
        text = (
            f"wrap {wrap:.1f} deg: z_i is nearly perpendicular to the cable; a sign error of "
            f"z_i would change the length by {1e3 * r * abs(2.0 * psi - math.pi):.2f} mm only"
        )
        out.append(Finding(name, "perpendicular_axis", "note", f"{name}: {text}"))
    if axis_cos < 0.0 and (wrap > wrap_limit or psi < 0.0):
        text = f"swivel axis z_i points away from the workspace (z_i . unit(c - d) {axis_cos:.2f})"
        out.append(Finding(name, "axis_away", side_severity, f"{name}: {text}{why}"))
    if axis_angle < axis_limit:
        text = (
            f"the anchor is {axis_angle:.1f} deg from the swivel axis line: the swivel angle is "
            "ill-conditioned there (undefined on the axis); choose z_i across the cable"
        )
        out.append(Finding(name, "near_axis", "warning", f"{name}: {text}"))
    if abs(math.degrees(sigma)) > SWIVEL_CUT_DEG:
        text = (
            f"swivel angle {math.degrees(sigma):.1f} deg is near the +-180 deg cut of atan2; "
            "choose x_i closer to the cable's plane"
        )
        out.append(Finding(name, "swivel_near_pi", "note", f"{name}: {text}"))
    return out


def check_pulleys(
    robot: Robot,
    pose: ArrayLike | None = None,
    *,
    far_side_wrap: Sequence[str] = (),
    wrap_limit_deg: float = WRAP_LIMIT_DEG,
    axis_angle_deg: float = AXIS_ANGLE_DEG,
    warn: bool = True,
) -> PulleyFrameReport:
    """Check the pulley frames of ``robot`` against the convention at ``pose``.

    Parameters
    ----------
    robot : :class:`~cdpr_pin.model.robot.Robot`.
    pose : (6,) pose [m, rad] in the robot's parametrization; default ``robot.home_pose``.
    far_side_wrap : names of cables that wrap the far side of their pulley by design (their
        side findings become notes).
    wrap_limit_deg : wrap [deg] above which a cable with r > 0 is warned about.
    axis_angle_deg : anchor-to-swivel-axis angle [deg] below which a cable is warned about.
    warn : emit one :class:`~cdpr_pin.warnings.PulleyFrameWarning` listing the warnings.

    Returns
    -------
    PulleyFrameReport
    """
    pose = np.asarray(robot.home_pose if pose is None else pose, dtype=float)
    if pose.shape != (6,) or not np.all(np.isfinite(pose)):
        raise ConfigurationError(f"check_pulleys: pose must be 6 finite numbers, got {pose}")
    unknown = sorted(set(far_side_wrap) - set(robot.pulleys.names))
    if unknown:
        raise ConfigurationError(
            f"far_side_wrap: unknown cables {unknown}; have {list(robot.pulleys.names)}"
        )
    pul = robot.pulleys
    p_WA, g = _geometry_at(robot, pose)
    sigma, psi = g.swivel[0], g.tangency[0]
    z = pul.R_WD[:, :, 2]
    along = np.einsum("ni,ni->n", g.varrho[0], z)
    dist = np.linalg.norm(g.varrho[0], axis=1)
    to_centre = p_WA.mean(axis=0) - pul.p_WD
    reach = np.maximum(np.linalg.norm(to_centre, axis=1), 1e-300)
    axis_cos = np.einsum("ni,ni->n", z, to_centre) / reach
    axis_angle = np.degrees(np.arccos(np.clip(np.abs(along) / np.maximum(dist, 1e-300), 0, 1)))
    wrap = np.degrees(np.pi - psi)
    findings = []
    for k, name in enumerate(pul.names):
        values = (float(wrap[k]), float(axis_cos[k]), float(axis_angle[k]))
        findings += _cable_findings(
            name,
            float(pul.radius[k]),
            float(psi[k]),
            float(sigma[k]),
            values,
            (wrap_limit_deg, axis_angle_deg),
            name in far_side_wrap,
        )
    report = PulleyFrameReport(
        pose=pose.copy(),
        names=tuple(pul.names),
        radius=np.array(pul.radius),
        swivel_deg=np.degrees(sigma),
        tangency_deg=np.degrees(psi),
        wrap_deg=wrap,
        side=np.where(along >= 0.0, 1, -1),
        axis_cos=axis_cos,
        axis_angle_deg=axis_angle,
        findings=tuple(findings),
    )
    if warn and report.warnings:
        text = "; ".join(f.message for f in report.warnings)
        warnings.warn(
            f"robot {robot.name!r}, pulley frames at the checked pose: {text} "
            "(docs/any_robot.md: the pulley frame)",
            PulleyFrameWarning,
            stacklevel=2,
        )
    return report


def flipped_axis(robot: Robot, cable: int) -> Robot:
    """A copy of ``robot`` with z_i and y_i of ``cable`` (0-based) negated: the typical sign
    mistake (the frame stays right-handed), for checks, tests and figures."""
    if not 0 <= cable < robot.n_cables:
        raise ConfigurationError(f"cable index {cable} out of range 0..{robot.n_cables - 1}")
    R = np.array(robot.pulleys.R_WD)
    R[cable][:, 1:] *= -1.0
    pulleys = dataclasses.replace(robot.pulleys, R_WD=R)
    return type(robot)(
        robot.platform,
        pulleys,
        robot.orientation.name,
        controlled=robot.controlled,
        name=robot.name,
        home_pose=robot.home_pose,
        tension_limits=robot.tension_limits,
        urdf_path=robot.urdf_path,
    )


def default_axes(p_WD: ArrayLike, p_WA_home: ArrayLike, centre: ArrayLike) -> np.ndarray:
    """Pulley frames that follow the convention, for sources that give only points.

    ``z_i`` horizontal from D_i towards the workspace ``centre`` (its projection on the
    floor), ``y_i`` vertical towards the anchor's side at home (down for pulleys above the
    platform), ``x_i = y_i x z_i``. At home the anchor is then on the +z_i side, away from the
    swivel axis line and from the +-pi cut of sigma (about +pi/2 for a near-vertical cable).

    Parameters
    ----------
    p_WD : (n, 3) pulley points [m]; p_WA_home : (n, 3) anchors at the home pose [m];
    centre : (3,) workspace centre [m].

    Returns
    -------
    (n, 3, 3) rotations, columns x_i, y_i, z_i in world.
    """
    p_WD = np.asarray(p_WD, dtype=float)
    p_WA_home = np.asarray(p_WA_home, dtype=float)
    scale = max(1.0, float(np.abs(p_WD).max()))
    out = np.empty((len(p_WD), 3, 3))
    for i, d in enumerate(p_WD):
        h = np.asarray(centre, dtype=float) - d
        if math.hypot(h[0], h[1]) < 1e-9 * scale:  # pulley above/below the centre: the anchor
            h = p_WA_home[i] - d
        if math.hypot(h[0], h[1]) < 1e-9 * scale:
            h = np.array([1.0, 0.0, 0.0])
        z = np.array([h[0], h[1], 0.0]) / math.hypot(h[0], h[1])
        y = np.array([0.0, 0.0, 1.0 if p_WA_home[i, 2] > d[2] else -1.0])
        out[i] = np.column_stack([np.cross(y, z), y, z])
    return out
