"""Study specifications: a declarative grid of parameters expanded into independent tasks.

A spec (YAML, see docs/studies.md) names a ``kind`` of task, the parameters ``fixed`` for
every task and the ``axes`` of the grid. The tasks are the Cartesian product of the axes in
the order written (the last axis varies fastest). An axis named after a parameter lists
values of that parameter; the values of any other axis are mappings that set several
parameters at once (a "zipped" axis, e.g. a method with its encoders and guess).
Map kinds (``workspace``, ``sensitivity_map``) split the pose grid of every parameter set
into chunks of ``chunk`` points, one task each.

Every task gets a stable id from its parameters (a readable prefix and a hash), so the same
task has the same id in every run, whatever the order or the executor: results are
checkpointed under that id and an interrupted study resumes from them.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.resources import study_specs_dir

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot


KINDS = ("calibration", "workspace", "sensitivity_map")
TOP_KEYS = {"name", "kind", "description", "fixed", "axes"}
#: Parameters of each kind and their defaults; :data:`REQUIRED` ones have none.
PARAMETERS: dict[str, dict[str, Any]] = {
    "calibration": {
        "robot": "thesis",
        "config": None,
        "method": None,
        "seed": 0,
        "label": None,  # default: the method
        "encoders": None,  # default: the config's
        "sensors": None,  # mapping of SensorSuite overrides
        "noise_scale": 1.0,  # factor on every sensor error of the log and of the weights
        "guess_scale": None,  # l0 guess = guess_scale x true l0; None: data-only guess
        "max_iterations": 100,
        "source": "simulator",  # or "synthetic" (kinematic swings)
    },
    "workspace": {
        "robot": "thesis",
        "box": None,  # (n, 2) [low, high]; None: statics.default_box
        "shape": None,  # n counts; None: statics default
        "chunk": 20000,
        "tension_limits": None,
    },
}
PARAMETERS["sensitivity_map"] = {
    **PARAMETERS["workspace"],
    "measured": "lengths",
    "measurement_bound": 0.02,  # [m] (lengths) or [rad] (swivel)
    "tilt_bound": 0.0,  # [rad]
}
ROBOT_KEYS = {"pulleys", "urdf", "orientation", "name"}  # a robot variant's mapping
REQUIRED = {"calibration": ("config", "method")}
ID_KEYS = {  # parameters that make the readable prefix of a task id
    "calibration": ("config", "label", "method", "seed"),
    "workspace": ("start",),
    "sensitivity_map": ("measured", "start"),
}


@dataclass(frozen=True)
class Task:
    """One independent unit of work: ``kind`` and its complete ``params`` (JSON values)."""

    id: str
    kind: str
    params: dict = field(hash=False)
    index: int = 0  # position in the expanded grid (order of the result table)


@dataclass(frozen=True)
class StudySpec:
    """A validated study: name, kind, description, fixed parameters and axes."""

    name: str
    kind: str
    fixed: dict
    axes: dict
    description: str = ""
    source: str | None = None  # file the spec came from

    def tasks(self) -> list[Task]:
        """The expanded grid (see :func:`expand`)."""
        return expand(self)

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "kind": self.kind,
            "description": self.description,
            "fixed": self.fixed,
            "axes": self.axes,
        }


def _where(source: Any) -> str:
    return f"study spec {source}" if source else "study spec"


def resolve_spec_path(name_or_path: str | Path) -> Path:
    """A spec file, or the name of a shipped spec (``calibration_study``)."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    shipped = study_specs_dir() / f"{name_or_path}.yaml"
    if shipped.is_file():
        return shipped
    names = sorted(p.stem for p in study_specs_dir().glob("*.yaml"))
    raise ConfigurationError(f"study spec {name_or_path!r}: no such file; shipped specs: {names}")


def load_spec(name_or_path: str | Path) -> StudySpec:
    """Read and validate a study spec (a YAML file or the name of a shipped spec)."""
    path = resolve_spec_path(name_or_path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigurationError(f"cannot read study spec {path}: {exc}") from exc
    return spec_from_dict(data, source=str(path), base=path.parent)


def spec_from_dict(
    data: Mapping[str, Any], source: str | None = None, base: str | Path | None = None
) -> StudySpec:
    """Validate a spec mapping; relative file paths are resolved against ``base``."""
    where = _where(source)
    if not isinstance(data, dict):
        raise ConfigurationError(f"{where}: the top level must be a mapping")
    unknown = sorted(set(data) - TOP_KEYS)
    if unknown:
        raise ConfigurationError(f"{where}: unknown keys {unknown}; allowed {sorted(TOP_KEYS)}")
    kind = data.get("kind")
    if kind not in KINDS:
        raise ConfigurationError(f"{where}: kind must be one of {KINDS}, got {kind!r}")
    fixed = data.get("fixed") or {}
    axes = data.get("axes") or {}
    if not isinstance(fixed, dict) or not isinstance(axes, dict):
        raise ConfigurationError(f"{where}: 'fixed' and 'axes' must be mappings")
    axes = {name: _axis_values(name, values, where) for name, values in axes.items()}
    spec = StudySpec(
        name=str(data.get("name", Path(source).stem if source else "study")),
        kind=kind,
        fixed=_resolve_paths(dict(fixed), base),
        axes={k: [_resolve_axis_value(kind, k, v, base) for v in vs] for k, vs in axes.items()},
        description=str(data.get("description", "")),
        source=source,
    )
    _check_parameters(spec, where)
    return spec


def _axis_values(name: str, values: Any, where: str) -> list:
    """An axis: a non-empty list, or ``{range: [start, stop]}`` of integers."""
    if isinstance(values, dict) and set(values) == {"range"}:
        bounds = values["range"]
        if (
            not isinstance(bounds, list)
            or len(bounds) not in (1, 2)
            or not all(isinstance(b, int) for b in bounds)
        ):
            raise ConfigurationError(f"{where}: axis {name!r}: range needs [stop] or [start, stop]")
        values = list(range(*bounds))
    if not isinstance(values, list) or not values:
        raise ConfigurationError(f"{where}: axis {name!r} must be a non-empty list (or range)")
    return values


def _as_params(kind: str, axis: str, value: Any) -> dict:
    """The parameters an axis value sets: ``{axis: value}`` for an axis named after a
    parameter (even a mapping: an inline config, a robot variant), else the mapping."""
    if axis in PARAMETERS[kind] or not isinstance(value, dict):
        return {axis: value}
    return dict(value)


def _resolve_axis_value(kind: str, axis: str, value: Any, base: Any) -> Any:
    """An axis value with its file paths made relative to the spec file."""
    params = _resolve_paths(_as_params(kind, axis, value), base)
    return params[axis] if axis in PARAMETERS[kind] else params


def _resolve_paths(params: dict, base: Any) -> dict:
    """Make the file paths of robot (urdf, pulleys) and config relative to the spec file."""
    if base is None:
        return params
    out = dict(params)
    robot = out.get("robot")
    if isinstance(robot, dict):
        out["robot"] = {
            k: str((Path(base) / v).resolve()) if k in ("urdf", "pulleys") and v else v
            for k, v in robot.items()
        }
    config = out.get("config")
    if isinstance(config, str) and config.endswith((".yaml", ".yml")):
        out["config"] = str((Path(base) / config).resolve())
    return out


def _check_parameters(spec: StudySpec, where: str) -> None:
    allowed = PARAMETERS[spec.kind]
    names = set(spec.fixed)
    for axis, values in spec.axes.items():
        for value in values:
            names |= set(_as_params(spec.kind, axis, value))
    unknown = sorted(names - set(allowed))
    if unknown:
        raise ConfigurationError(
            f"{where}: unknown parameters {unknown} for kind {spec.kind!r}; "
            f"allowed {sorted(allowed)}"
        )
    for task_params in _combinations(spec):
        missing = [k for k in REQUIRED.get(spec.kind, ()) if task_params.get(k) is None]
        if missing:
            raise ConfigurationError(f"{where}: no value for {missing} in some task")
        _check_values(spec.kind, task_params, where)


def _check_robot(robot: Robot, where: str) -> None:
    from cdpr_pin.model.loader import embedded_names

    if isinstance(robot, str):
        if robot not in embedded_names():
            raise ConfigurationError(
                f"{where}: unknown embedded robot {robot!r}; have {embedded_names()}"
            )
    elif not isinstance(robot, dict) or "pulleys" not in robot:
        raise ConfigurationError(
            f"{where}: robot must be an embedded name or a mapping with 'pulleys', got {robot!r}"
        )
    elif set(robot) - ROBOT_KEYS:
        raise ConfigurationError(
            f"{where}: robot: unknown keys {sorted(set(robot) - ROBOT_KEYS)}; "
            f"allowed {sorted(ROBOT_KEYS)}"
        )


def _check_synthetic(params: dict, where: str) -> None:
    from cdpr_pin.calibration.synthetic import CONFIG_CENTRES

    config = params["config"]
    if params["source"] == "synthetic" and (
        not isinstance(config, str) or config not in CONFIG_CENTRES
    ):
        raise ConfigurationError(
            f"{where}: synthetic logs exist for configs {sorted(CONFIG_CENTRES)} only, "
            f"not {config!r}"
        )


def _check_values(kind: str, params: dict, where: str) -> None:
    """Reject what would make every task of a parameter set fail (typos in names)."""
    _check_robot(params["robot"], where)
    if kind == "calibration":
        from cdpr_pin.calibration import METHODS

        if params["method"] not in METHODS:
            raise ConfigurationError(
                f"{where}: unknown calibration method {params['method']!r}; use one of {METHODS}"
            )
        if params["source"] not in ("simulator", "synthetic"):
            raise ConfigurationError(f"{where}: source must be 'simulator' or 'synthetic'")
        _check_synthetic(params, where)
        if params["encoders"] not in (None, "incremental", "absolute"):
            raise ConfigurationError(f"{where}: encoders must be 'incremental' or 'absolute'")
        if not isinstance(params["seed"], int):
            raise ConfigurationError(f"{where}: seed must be an integer, got {params['seed']!r}")
    else:
        chunk = params["chunk"]
        if not isinstance(chunk, int) or chunk < 1:
            raise ConfigurationError(f"{where}: chunk must be a positive integer, got {chunk!r}")
        if kind == "sensitivity_map" and params["measured"] not in ("lengths", "swivel"):
            raise ConfigurationError(f"{where}: measured must be 'lengths' or 'swivel'")
        from cdpr_pin.studies.grids import grid_box_shape

        try:
            grid_box_shape(params)  # box and shape fit the robot
        except ConfigurationError as exc:
            raise ConfigurationError(f"{where}: {exc}") from exc


def _combinations(spec: StudySpec) -> Iterator[Any]:
    """Parameter dicts (defaults, fixed, then the axes' values) of the grid, in order."""
    names = list(spec.axes)
    for combo in itertools.product(*(spec.axes[n] for n in names)):
        params = {**PARAMETERS[spec.kind], **spec.fixed}
        for name, value in zip(names, combo):
            params.update(_as_params(spec.kind, name, value))
        if spec.kind == "calibration" and params["label"] is None:
            params["label"] = params["method"]
        yield params


def task_id(kind: str, params: dict) -> str:
    """Stable id: readable prefix + 10 hex digits of the SHA-1 of the canonical parameters."""
    canonical = json.dumps({"kind": kind, **params}, sort_keys=True, separators=(",", ":"))
    digest = hashlib.sha1(canonical.encode()).hexdigest()[:10]
    parts = [_id_part(params[k]) for k in ID_KEYS[kind] if params.get(k) is not None]
    prefix = "-".join(dict.fromkeys(parts))  # a label equal to its method once
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in prefix)
    return f"{safe}-{digest}" if safe else digest


def _id_part(value: Any) -> str:
    if isinstance(value, dict):  # an inline config or a robot variant: its name
        return str(value.get("name", "inline"))
    return str(value)


def expand(spec: StudySpec) -> list[Task]:
    """Every task of the study, in grid order; map kinds split each grid into chunks."""
    tasks: list[Task] = []
    seen: set[Any] = set()
    for params in _combinations(spec):
        for p in _chunks(spec.kind, params) if spec.kind != "calibration" else [params]:
            tid = task_id(spec.kind, p)
            if tid in seen:
                raise ConfigurationError(f"{_where(spec.source)}: task {tid} appears twice")
            seen.add(tid)
            tasks.append(Task(tid, spec.kind, p, len(tasks)))
    return tasks


def _chunks(kind: str, params: dict) -> Iterator[Any]:
    """One parameter dict per chunk of the pose grid: ``start``/``stop`` grid indices."""
    from cdpr_pin.studies.grids import grid_size

    total = grid_size(params)
    for k in range(math.ceil(total / params["chunk"])):
        start = k * params["chunk"]
        yield {**params, "start": start, "stop": min(start + params["chunk"], total)}
