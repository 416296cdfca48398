"""Robots described in the JSON format of the University of Bologna's cdpr_matlab code.

Format (docs/bologna_json.md): top-level ``rotation_parametrization``; ``actuator``: list of
``{active, pulley: {radius, pos_OD_glob, vers_i, vers_j, vers_k, ...}, winch: {pos_PA_loc,
l0, ...}}``; ``platform: {mass, inertia_mat_G_loc, pos_PG_loc, gravity_axis, ext_force_loc,
ext_torque_loc}``. Vectors are nested single-element lists ``[[x], [y], [z]]`` (flat lists
are accepted too); matrices are lists of rows. Extra keys (transmission ratios, encoder
resolutions, drum data) are ignored.

Mapping to cdpr_pin: ``pos_OD_glob`` -> pulley point D_i, ``vers_i, vers_j, vers_k`` -> pulley
axes x_i, y_i, z_i (z_i the swivel axis), ``pos_PA_loc`` -> anchor in P; only ``active``
actuators become cables. Gravity is ``-g gravity_axis`` with g = 9.80665 m/s^2, as in
cdpr_matlab's ``PlatformParameters.m`` (default [0, 0, 1]; the older key ``grav_ax`` is read
too, and both must agree when both are given). Parametrizations: ``TAYT_BRYAN`` (sic) =
Rx Ry Rz -> ``tait_bryan``; ``TILT_TORSION`` -> ``tilt_torsion``; ``EULER_ZYZ`` ->
``euler_zyz``; ``RPY`` -> ``rpy``, but cdpr_matlab orders the RPY angles ``[yaw, pitch,
roll]`` while our ``eps = [roll, pitch, yaw]`` (same matrix Rz Ry Rx): convert poses with
:func:`grab_angles_to_eps` / :func:`eps_to_grab_angles`.

The platform URDF is generated (one link with the inertial of the JSON, one fixed child link
per anchor) together with a pulley YAML, in a temporary folder or in ``out_dir``.

Home pose (the default guess of statics, DK and calibration): the equilibrium on the JSON's
winch lengths ``l0`` when they are all > 0 and give a feasible equilibrium, else the
equilibrium at the centre of the default static-workspace box (``statics.default_box``).
Equilibria are the statics layer's: :func:`default_home_pose` imports :mod:`cdpr_pin.statics` at
call time, the one use of a higher layer by the model layer (robot import only).
"""

from __future__ import annotations

import json
import re
import tempfile
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml
from numpy.typing import ArrayLike

from cdpr_pin.exceptions import CdprError, RobotDescriptionError
from cdpr_pin.model.description import name_source
from cdpr_pin.model.validation import check_inertia, real_array, real_number

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


GRAVITY = 9.80665  # [m/s^2], cdpr_matlab's g
PARAMETRIZATIONS = {
    "TAYT_BRYAN": "tait_bryan",
    "TAIT_BRYAN": "tait_bryan",
    "TILT_TORSION": "tilt_torsion",
    "RPY": "rpy",
    "EULER_ZYZ": "euler_zyz",
}


@dataclass(frozen=True)
class GrabDescription:
    """Parsed content of a cdpr_matlab robot JSON (active actuators only), SI units."""

    name: str
    orientation: str  # cdpr_pin parametrization name
    mass: float  # [kg]
    p_PG: np.ndarray  # (3,) COG in P [m]
    I_G: np.ndarray  # (3, 3) inertia about the COG, P axes [kg m^2]
    gravity: np.ndarray  # (3,) [m/s^2]
    external_wrench_local: np.ndarray  # (6,) [f; m] in platform axes [N, N m]
    p_WD: np.ndarray  # (n, 3)
    axes: np.ndarray  # (n, 3, 3) columns vers_i, vers_j, vers_k
    radius: np.ndarray  # (n,)
    p_PA: np.ndarray  # (n, 3)
    l0: np.ndarray  # (n,) winch l0 [m]
    actuator_indices: tuple[int, ...]  # indices of the active actuators in the file

    @property
    def n_cables(self) -> int:
        return len(self.radius)


class GrabJsonWarning(UserWarning):
    """A Bologna JSON entry that cannot be used as given (e.g. winch l0 with no equilibrium)."""


def _vector(value: Any, where: str) -> np.ndarray:
    return real_array(value, where, 3, " as [[x], [y], [z]]")


def _get(data: Any, key: str, where: str) -> Any:
    if not isinstance(data, dict):
        raise RobotDescriptionError(f"{where}: expected an object, got {type(data).__name__}")
    if key not in data:
        raise RobotDescriptionError(f"{where}: missing {key!r}")
    return data[key]


def _number(value: Any, where: str, minimum: float | None = None) -> float:
    return real_number(value, where, minimum=minimum)


def _gravity_axis(p: Any, where: str) -> tuple[str, np.ndarray]:
    """(key, axis): ``gravity_axis`` (cdpr_matlab's PlatformParameters.m) or ``grav_ax``."""
    given = {k: _vector(p[k], f"{where}.{k}") for k in ("gravity_axis", "grav_ax") if k in p}
    if len(given) == 2 and np.abs(given["gravity_axis"] - given["grav_ax"]).max() > 1e-12:
        raise RobotDescriptionError(
            f"{where}: gravity_axis {given['gravity_axis'].tolist()} and grav_ax "
            f"{given['grav_ax'].tolist()} differ; give one of them"
        )
    if not given:
        return "gravity_axis", np.array([0.0, 0.0, 1.0])
    return next(iter(given.items()))


def _platform(p: Any) -> dict:
    where = "platform"
    mass = _number(_get(p, "mass", where), f"{where}.mass")
    if mass <= 0:
        raise RobotDescriptionError(f"{where}.mass must be > 0, got {mass}")
    rows = _get(p, "inertia_mat_G_loc", where)
    if not isinstance(rows, list) or len(rows) != 3:
        raise RobotDescriptionError(f"{where}.inertia_mat_G_loc: expected a 3x3 matrix (3 rows)")
    I_G = real_array(rows, f"{where}.inertia_mat_G_loc", 9, " (3x3, kg m^2)").reshape(3, 3)
    check_inertia(mass, I_G, f"{where}.inertia_mat_G_loc")
    if np.linalg.eigvalsh(0.5 * (I_G + I_G.T)).min() <= 0:
        raise RobotDescriptionError(f"{where}.inertia_mat_G_loc is not positive definite")
    key, grav_ax = _gravity_axis(p, where)
    norm = np.linalg.norm(grav_ax)
    if abs(norm - 1.0) > 1e-3:
        raise RobotDescriptionError(f"{where}.{key} must be a unit vector, |{key}| = {norm}")
    zero = [[0.0], [0.0], [0.0]]
    return {
        "mass": mass,
        "I_G": 0.5 * (I_G + I_G.T),
        "p_PG": _vector(_get(p, "pos_PG_loc", where), f"{where}.pos_PG_loc"),
        "gravity": -GRAVITY * grav_ax / norm + 0.0,  # (+ 0.0: no negative zeros)
        "external_wrench_local": np.concatenate(
            [
                _vector(p.get("ext_force_loc", zero), f"{where}.ext_force_loc"),
                _vector(p.get("ext_torque_loc", zero), f"{where}.ext_torque_loc"),
            ]
        ),
    }


def _actuators(actuators: Any) -> dict:
    if not isinstance(actuators, list) or not actuators:
        raise RobotDescriptionError("'actuator' must be a non-empty list")
    rows: dict[str, list[Any]] = {
        "p_WD": [],
        "axes": [],
        "radius": [],
        "p_PA": [],
        "l0": [],
        "idx": [],
    }
    for k, act in enumerate(actuators):
        where = f"actuator[{k}]"
        active = _get(act, "active", where)
        if not isinstance(active, bool) and active not in (0, 1):
            raise RobotDescriptionError(f"{where}.active must be true or false, got {active!r}")
        if not active:
            continue
        pulley, winch = _get(act, "pulley", where), _get(act, "winch", where)
        rows["p_WD"].append(
            _vector(_get(pulley, "pos_OD_glob", f"{where}.pulley"), f"{where}.pulley.pos_OD_glob")
        )
        rows["axes"].append(
            np.column_stack(
                [
                    _vector(_get(pulley, v, f"{where}.pulley"), f"{where}.pulley.{v}")
                    for v in ("vers_i", "vers_j", "vers_k")
                ]
            )
        )
        rows["radius"].append(
            _number(_get(pulley, "radius", f"{where}.pulley"), f"{where}.pulley.radius", 0.0)
        )
        rows["p_PA"].append(
            _vector(_get(winch, "pos_PA_loc", f"{where}.winch"), f"{where}.winch.pos_PA_loc")
        )
        rows["l0"].append(_number(winch.get("l0", 0.0), f"{where}.winch.l0", 0.0))
        rows["idx"].append(k)
    if not rows["idx"]:
        raise RobotDescriptionError("no active actuator: the robot has no cables")
    return rows


def read_grab_json(path: str | Path) -> GrabDescription:
    """Parse and validate a cdpr_matlab robot JSON file."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise RobotDescriptionError(
            f"{path}: not UTF-8 text (byte {exc.start}): save the JSON file as UTF-8"
        ) from exc
    except OSError as exc:
        raise RobotDescriptionError(f"cannot read {path}: {exc}") from exc
    except json.JSONDecodeError as exc:
        raise RobotDescriptionError(f"{path}: invalid JSON: {exc}") from exc
    if not isinstance(data, dict):
        raise RobotDescriptionError(f"{path}: the top level must be an object")
    param = _get(data, "rotation_parametrization", str(path))
    if not isinstance(param, str) or param not in PARAMETRIZATIONS:
        raise RobotDescriptionError(
            f"{path}: unknown rotation_parametrization {param!r}; use {sorted(PARAMETRIZATIONS)}"
        )
    try:
        plat = _platform(_get(data, "platform", str(path)))
        act = _actuators(_get(data, "actuator", str(path)))
    except RobotDescriptionError as exc:
        name_source(exc, str(path))
        raise
    return GrabDescription(
        name=path.stem,
        orientation=PARAMETRIZATIONS[param],
        p_WD=np.array(act["p_WD"]),
        axes=np.array(act["axes"]),
        radius=np.array(act["radius"]),
        p_PA=np.array(act["p_PA"]),
        l0=np.array(act["l0"]),
        actuator_indices=tuple(act["idx"]),
        **plat,
    )


def platform_urdf(desc: GrabDescription) -> str:
    """URDF text: link ``platform`` (inertial at the COG) and fixed anchor links ``anchor_i``."""
    I = desc.I_G
    lines = [
        '<?xml version="1.0"?>',
        f"<!-- generated by cdpr_pin.importers.grab_json from {desc.name}.json -->",
        f'<robot name="{desc.name}_platform">',
        '  <link name="platform">',
        "    <inertial>",
        '      <origin xyz="{:.17g} {:.17g} {:.17g}" rpy="0 0 0"/>'.format(*desc.p_PG),
        f'      <mass value="{desc.mass:.17g}"/>',
        f'      <inertia ixx="{I[0, 0]:.17g}" ixy="{I[0, 1]:.17g}" ixz="{I[0, 2]:.17g}" '
        f'iyy="{I[1, 1]:.17g}" iyz="{I[1, 2]:.17g}" izz="{I[2, 2]:.17g}"/>',
        "    </inertial>",
        "  </link>",
    ]
    for i, a in enumerate(desc.p_PA, start=1):
        lines += [
            f'  <link name="anchor_{i}"/>',
            f'  <joint name="anchor_{i}_joint" type="fixed">',
            f'    <parent link="platform"/><child link="anchor_{i}"/>',
            '    <origin xyz="{:.17g} {:.17g} {:.17g}" rpy="0 0 0"/>'.format(*a),
            "  </joint>",
        ]
    return "\n".join([*lines, "</robot>", ""])


def pulley_yaml(
    desc: GrabDescription, urdf_name: str = "platform.urdf", far_side_wrap: Sequence[str] = ()
) -> dict:
    """The pulley YAML mapping (docs/yaml_schema.md) of the description; ``far_side_wrap``:
    names of the cables marked ``far_side_wrap: true``."""
    cables = [
        {
            "name": f"cable_{i + 1}",
            "anchor_frame": f"anchor_{i + 1}",
            "pulley_point": desc.p_WD[i].tolist(),
            "radius": float(desc.radius[i]),
            "axes": {k: desc.axes[i][:, c].tolist() for c, k in enumerate("xyz")},
        }
        for i in range(desc.n_cables)
    ]
    for cable in cables:
        if cable["name"] in far_side_wrap:
            cable["far_side_wrap"] = True
    return {
        "name": desc.name,
        "urdf": urdf_name,
        "orientation": desc.orientation,
        "gravity": desc.gravity.tolist(),
        "cables": cables,
    }


def load_grab_json(
    path: str | Path,
    out_dir: str | Path | None = None,
    orientation: str | None = None,
    controlled: Sequence[int | str] | None = None,
    home_pose: ArrayLike | None = None,
    far_side_wrap: Sequence[str] | bool = (),
) -> Robot:
    """Build a :class:`~cdpr_pin.model.robot.Robot` from a cdpr_matlab robot JSON.

    ``out_dir``: keep the generated ``platform.urdf`` and ``pulleys.yaml`` there (default: a
    temporary folder, removed after loading). ``home_pose`` (6,): default from the JSON (see
    :func:`default_home_pose`), written into the YAML. Non-zero ``ext_force_loc``/
    ``ext_torque_loc`` cannot be carried by a Robot (gravity only): they raise; read them
    with :func:`read_grab_json` and pass them to the statics solvers. ``far_side_wrap``:
    the cables (names ``cable_i``, or True for all) whose far-side wrap at the home pose is
    by design (the load-time pulley check then notes it instead of warning; the frames of a
    calibrated cdpr_matlab robot are what its own length model used).
    """
    from cdpr_pin.model.loader import load_robot

    desc = read_grab_json(path)
    names = tuple(f"cable_{i + 1}" for i in range(desc.n_cables))
    far_side_wrap = names if far_side_wrap is True else tuple(far_side_wrap or ())
    unknown = sorted(set(far_side_wrap) - set(names))
    if unknown:
        raise RobotDescriptionError(
            f"far_side_wrap: unknown cables {unknown}; {path} has {list(names)}"
        )
    if np.any(desc.external_wrench_local != 0):
        raise RobotDescriptionError(
            f"{path}: non-zero ext_force_loc/ext_torque_loc {desc.external_wrench_local} is not "
            "part of a Robot; use read_grab_json(path).external_wrench_local with the statics"
        )

    def build(folder: Path, home: Any = None, check_frames: bool = True) -> Any:
        spec = pulley_yaml(desc, far_side_wrap=far_side_wrap)
        if home is not None:
            spec["home_pose"] = real_array(home, "home_pose", 6, " [m, rad]").tolist()
        (folder / "platform.urdf").write_text(platform_urdf(desc), encoding="utf-8")
        (folder / "pulleys.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
        return load_robot(None, folder / "pulleys.yaml", orientation=orientation,
                          controlled=controlled, check_frames=check_frames)  # fmt: skip

    def build_with_home(folder: Path) -> Any:
        home = home_pose
        if home is None:  # the provisional robot's home is arbitrary: no frame check there
            home = default_home_pose(build(folder, check_frames=False), desc.l0, str(path))
        return build(folder, home)

    try:
        if out_dir is not None:
            folder = Path(out_dir)
            folder.mkdir(parents=True, exist_ok=True)
            return build_with_home(folder)
        with tempfile.TemporaryDirectory(prefix="cdpr_grab_") as tmp:
            return build_with_home(Path(tmp))
    except RobotDescriptionError as exc:  # errors of the generated YAML/URDF: name the JSON
        if exc.args:
            generated = re.sub(r"\S*cdpr_grab_\w+/", "generated ", str(exc.args[0]))
            exc.args = (generated, *exc.args[1:])
        name_source(exc, f"{path} (cable i = i-th active actuator)")
        raise


def default_home_pose(robot: Robot, l0: ArrayLike | None, where: str = "robot JSON") -> np.ndarray:
    """Home pose inside the static workspace (see the module docstring).

    The equilibrium at the centre of ``statics.default_box``; when the winch lengths ``l0``
    (n,) [m] are all > 0, the equilibrium on those lengths (:func:`direct_geometrico_static`
    from the centre), if it is feasible (else a :class:`GrabJsonWarning` and the centre).
    """
    from cdpr_pin import statics  # equilibria live in the statics layer (see module doc)

    try:
        centre = statics.inverse_geometrico_static(robot, statics.default_box(robot).mean(axis=1))
    except CdprError as exc:
        raise RobotDescriptionError(
            f"{where}: no equilibrium at the workspace centre: {exc}"
        ) from exc
    if not centre.feasible:
        raise RobotDescriptionError(
            f"{where}: the centre of the default workspace box is not a feasible equilibrium "
            f"({centre.message}); give home_pose"
        )
    l0 = np.asarray(l0, dtype=float)
    if not np.all(l0 > 0):
        return centre.zeta
    eq = statics.direct_geometrico_static(robot, l0, guess=centre.zeta)
    if eq.feasible:
        return eq.zeta
    warnings.warn(
        f"{where}: winch l0 = {l0.tolist()} m give no feasible equilibrium ({eq.message}); "
        "the home pose is the workspace centre",
        GrabJsonWarning,
        stacklevel=3,
    )
    return centre.zeta


def grab_angles_to_eps(parametrization: str, angles: ArrayLike) -> np.ndarray:
    """cdpr_matlab orientation angles (..., 3) -> our ``eps`` (RPY: [yaw, pitch, roll] reversed)."""
    angles = np.asarray(angles, dtype=float)
    return angles[..., ::-1].copy() if _mapped(parametrization) == "rpy" else angles.copy()


def eps_to_grab_angles(parametrization: str, eps: ArrayLike) -> np.ndarray:
    """Our ``eps`` (..., 3) -> cdpr_matlab angles (inverse of :func:`grab_angles_to_eps`)."""
    return grab_angles_to_eps(parametrization, eps)


def _mapped(parametrization: str) -> str:
    if parametrization in PARAMETRIZATIONS:
        return PARAMETRIZATIONS[parametrization]
    if parametrization in PARAMETRIZATIONS.values():
        return parametrization
    raise RobotDescriptionError(f"unknown rotation parametrization {parametrization!r}")
