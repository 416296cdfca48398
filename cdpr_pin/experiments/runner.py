"""Simulated free-motion experiments (thesis Sec. 3.1.2, 3.3.2): configurations P0, A-D.

An experiment is a sequence of swing centres. For centre k the winches bring the platform
to the equilibrium of the controlled coordinates ``c_k`` (inverse geometrico-static problem)
and lock there, at lengths ``L_k``; the platform is excited (a twist on the free directions,
Eq. 2.87) and swings with taut cables while the sensors are sampled; then the winches move
to the next centre. Segment k of the log holds the samples of swing k. The thesis gives no
coordinates for its configurations: the shipped ones (``cdpr_pin/experiments/configs``) are
chosen inside the static workspace of the thesis robot (``statics.default_box``) and
documented in docs/dynamics.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml
from numpy.typing import ArrayLike

from cdpr_pin import simulation, statics
from cdpr_pin.exceptions import CdprError, ConfigurationError
from cdpr_pin.experiments.logs import MeasurementLog
from cdpr_pin.experiments.sensors import SensorSuite, sample_indices
from cdpr_pin.experiments.truth import GroundTruth
from cdpr_pin.model.validation import real_array, real_number
from cdpr_pin.resources import experiment_configs_dir

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.reporting import ProgressCallback
    from cdpr_pin.statics.equilibrium import Equilibrium
    from cdpr_pin.statics.workspace import Workspace


SHIPPED = ("P0", "A", "B", "C", "D")
KEYS = {
    "name",
    "description",
    "robot",
    "sampling_rate",
    "samples_per_swing",
    "centres",
    "excitation",
    "pause",
    "time_step",
    "sensors",
}


@dataclass(frozen=True)
class ExperimentConfig:
    """Swing centres (K, n) (controlled coordinates, robot.controlled order) [m, rad], samples
    per swing (K,), sampling rate [Hz], excitation ``free_velocity`` (n_free,) [rad/s or m/s],
    pause between swings [s], simulation step [s] and the sensors."""

    name: str
    centres: np.ndarray
    samples_per_swing: np.ndarray
    sampling_rate: float = 100.0
    free_velocity: np.ndarray = field(default_factory=lambda: np.array([0.5, -0.4]))
    pause: float = 1.0
    time_step: float = 1e-3
    sensors: SensorSuite = field(default_factory=SensorSuite)
    description: str = ""
    robot: str | None = None

    @property
    def n_samples(self) -> int:
        return int(self.samples_per_swing.sum())

    @property
    def n_segments(self) -> int:
        return len(self.centres)


def _number(value: Any, name: str, where: str, positive: bool = True) -> float:
    if positive:
        return real_number(value, f"{where}: {name}", positive=True, error=ConfigurationError)
    return real_number(value, f"{where}: {name}", minimum=0.0, error=ConfigurationError)


def _centres(value: Any, where: str) -> np.ndarray:
    rows = value if isinstance(value, list) and value and isinstance(value[0], list) else [value]
    if not all(isinstance(r, list) and len(r) == len(rows[0]) for r in rows):
        raise ConfigurationError(f"{where}: centres must be a (K, n) list of number lists")
    flat = real_array(rows, f"{where}: centres", None, " [m, rad]", error=ConfigurationError)
    return flat.reshape(len(rows), -1)


def _samples(value: Any, count: int, where: str) -> np.ndarray:
    values = value if isinstance(value, list) else [value] * count
    ok = len(values) == count and all(
        isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 2 for v in values
    )
    if not ok:
        raise ConfigurationError(
            f"{where}: samples_per_swing must be an integer >= 2 or one per centre ({count}), "
            f"got {value!r}"
        )
    return np.array(values, dtype=int)


def config_from_dict(data: dict, where: str = "experiment config") -> ExperimentConfig:
    """Validate a configuration mapping (the YAML schema of docs/dynamics.md)."""
    if not isinstance(data, dict):
        raise ConfigurationError(f"{where}: the top level must be a mapping")
    unknown = sorted(set(data) - KEYS)
    if unknown:
        raise ConfigurationError(f"{where}: unknown keys {unknown}; allowed {sorted(KEYS)}")
    if "centres" not in data or "samples_per_swing" not in data:
        raise ConfigurationError(f"{where}: needs 'centres' and 'samples_per_swing'")
    centres = _centres(data["centres"], where)
    samples = _samples(data["samples_per_swing"], len(centres), where)
    excitation = data.get("excitation") or {}
    if not isinstance(excitation, dict) or set(excitation) - {"free_velocity"}:
        raise ConfigurationError(f"{where}: excitation takes only 'free_velocity'")
    options = {}
    for key in ("sampling_rate", "pause", "time_step"):
        if key in data:
            options[key] = _number(data[key], f"{key} [Hz or s]", where, key != "pause")
    if "free_velocity" in excitation:
        options["free_velocity"] = real_array(  # type: ignore[assignment]
            excitation["free_velocity"], f"{where}: excitation.free_velocity", None,
            " [rad/s or m/s]", error=ConfigurationError,
        )  # fmt: skip
    return ExperimentConfig(
        name=str(data.get("name", "experiment")),
        centres=centres,
        samples_per_swing=samples,
        sensors=SensorSuite.from_dict(data.get("sensors")),
        description=str(data.get("description", "")),
        robot=data.get("robot"),
        **options,  # type: ignore[arg-type]
    )


def load_config(name_or_path: str | Path) -> ExperimentConfig:
    """A shipped configuration (``"P0"``, ``"A"`` ... ``"D"``) or a YAML file."""
    path = Path(name_or_path)
    if str(name_or_path) in SHIPPED:
        path = experiment_configs_dir() / f"{name_or_path}.yaml"
    elif not path.is_file():
        raise ConfigurationError(
            f"experiment config {name_or_path!r}: no such file; shipped configs: {SHIPPED}"
        )
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise ConfigurationError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigurationError(f"cannot read experiment config {path}: {exc}") from exc
    return config_from_dict(data, str(path))


def swing_centre(
    robot: Robot,
    controlled: ArrayLike,
    guess: ArrayLike | None = None,
    tension_limits: Sequence[float] | None = None,
) -> Equilibrium:
    """Equilibrium of a swing centre; :class:`ConfigurationError` outside the workspace
    (``tension_limits`` (tau_min, tau_max) [N], default the robot's)."""
    eq = statics.inverse_geometrico_static(
        robot, controlled, guess=guess, tension_limits=tension_limits
    )
    if not eq.converged or not eq.stable or eq.slack or eq.over_limit:
        raise ConfigurationError(
            f"swing centre {np.round(controlled, 4).tolist()} is not in the static workspace "  # type: ignore[arg-type]
            f"(converged={eq.converged}, stable={eq.stable}, tensions {np.round(eq.tensions, 3)}"
            f" N): {eq.message}"
        )
    return eq


def _check_config(robot: Robot, config: ExperimentConfig) -> None:
    if config.centres.shape[1] != robot.n_cables:
        raise ConfigurationError(
            f"config {config.name!r}: centres have {config.centres.shape[1]} coordinates, the "
            f"robot controls {robot.n_cables}"
        )
    if config.free_velocity.shape != (robot.n_free,):
        raise ConfigurationError(f"config {config.name!r}: free_velocity needs {robot.n_free}")
    stride = 1.0 / (config.sampling_rate * config.time_step)
    if abs(stride - round(stride)) > 1e-6:
        raise ConfigurationError("1 / sampling_rate must be a multiple of time_step")


#: Initial rates of the free coordinates [rad/s or m/s] of a generated experiment (the first
#: ``n_free``; the thesis configs use 0.5 and -0.4 rad/s, about 2 deg swings).
GENERATED_FREE_VELOCITY = (0.5, -0.4, 0.3, -0.2, 0.1)
GENERATED_COUNT = 7  # grid counts per open interval of the workspace a config is chosen from


def workspace_config(
    robot: Robot,
    ws: Workspace | None = None,
    swings: int = 6,
    samples_per_swing: int = 200,
    *,
    tension_margin: float = 0.5,
) -> ExperimentConfig:
    """A free-motion experiment for any under-actuated robot: ``swings`` swing centres chosen
    in its static workspace ``ws`` (default: :func:`cdpr_pin.statics.static_workspace` of
    :func:`cdpr_pin.statics.default_box` with :data:`GENERATED_COUNT` counts per open
    interval).

    The first centre is the feasible, stable point nearest to the home pose's controlled
    coordinates; the others are spread over the well-tensioned part of the workspace (points
    whose smallest tension is at least the ``tension_margin`` quantile of the feasible ones)
    by farthest-point sampling in box-normalized coordinates, so that the swings differ in
    geometry as a self-calibration needs (thesis Sec. 3.1.2). Every centre is checked by
    simulating its swing: the free rates :data:`GENERATED_FREE_VELOCITY` (first n_free) are
    halved until the first centre swings with taut cables, and a candidate whose swing
    slackens a cable is skipped. Sampling 100 Hz, the thesis sensors.
    """
    robot.require_under_actuated("a free-motion experiment")
    if ws is None:
        box = statics.default_box(robot)
        shape = tuple(1 if lo == hi else GENERATED_COUNT for lo, hi in box)
        ws = statics.static_workspace(robot, statics.workspace_grid(robot, box, shape))
    ok = np.asarray(ws.feasible & ws.stable, bool)
    if not ok.any():
        raise ConfigurationError(
            f"robot {robot.name!r}: no feasible, stable point in the workspace to swing about"
        )
    points, tau_min = ws.controlled[ok], ws.tensions[ok].min(axis=1)
    scale = np.ptp(points, axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    home = robot.home_pose[list(robot.controlled)]
    first = int(np.argmin(np.linalg.norm((points - home) / scale, axis=1)))
    inner = tau_min >= np.quantile(tau_min, tension_margin)
    inner[first] = True
    points = points[inner]
    duration = (samples_per_swing - 1) / 100.0
    velocity = np.array(GENERATED_FREE_VELOCITY[: robot.n_free])
    start = int(np.count_nonzero(inner[: first + 1])) - 1
    while not _swings_taut(robot, points[start], velocity, duration):
        velocity = 0.5 * velocity
        if np.abs(velocity).max() < 0.01:
            raise ConfigurationError(
                f"robot {robot.name!r}: no swing about {points[start].tolist()} keeps the "
                "cables taut, even with free rates below 0.01 rad/s"
            )
    chosen, candidates = [start], points / scale
    distance = np.linalg.norm(candidates - candidates[start], axis=1)
    while len(chosen) < swings and distance.max() > 0:
        k = int(np.argmax(distance))
        distance[k] = 0.0
        if _swings_taut(robot, points[k], velocity, duration):
            chosen.append(k)
            distance = np.minimum(distance, np.linalg.norm(candidates - candidates[k], axis=1))
    return ExperimentConfig(
        name=f"{robot.name}-workspace",
        centres=points[chosen],
        samples_per_swing=np.full(len(chosen), int(samples_per_swing)),
        free_velocity=velocity,
        description=f"{len(chosen)} swing centres chosen in the static workspace of robot "
        f"{robot.name!r} (cdpr_pin.experiments.runner.workspace_config)",
        robot=robot.name,
    )


def _swings_taut(robot: Robot, controlled: Any, free_velocity: Any, duration: float) -> bool:
    """Whether the swing about the equilibrium of ``controlled`` keeps every cable taut."""
    try:
        eq = swing_centre(robot, controlled)
        simulation.swing(robot, eq.zeta, duration, free_velocity=free_velocity)
    except CdprError:
        return False
    return True


def check_seed(seed: Any) -> int:
    """A noise seed: an integer >= 0 (numpy's ``default_rng`` rejects negative seeds)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigurationError(f"seed: expected an integer >= 0, got {seed!r}")
    return int(seed)


def run_experiment(
    robot: Robot,
    config: ExperimentConfig | str | Path,
    seed: int = 0,
    encoders: str | None = None,
    progress: ProgressCallback | None = None,
    tension_limits: Sequence[float] | None = None,
) -> tuple[MeasurementLog, GroundTruth]:
    """Simulate ``config`` (name, path or :class:`ExperimentConfig`) on ``robot``.

    Returns ``(MeasurementLog, GroundTruth)``. ``encoders`` ("absolute"/"incremental")
    overrides the configuration; ``seed`` (integer >= 0) seeds all sensor noise;
    ``progress(k, K)``; ``tension_limits`` (tau_min, tau_max) [N] every swing centre must
    respect (default: the robot's).
    """
    if not isinstance(config, ExperimentConfig):
        config = load_config(config)
    _check_config(robot, config)
    seed = check_seed(seed)
    suite = config.sensors
    if encoders is not None:
        suite = replace(suite, encoders=encoders)
    rng = np.random.default_rng(seed)
    rows: dict[str, list[Any]] = {
        "t": [],
        "segment": [],
        "zeta": [],
        "tensions": [],
        "v": [],
        "v_dot": [],
    }
    centres, lengths, guess, t0 = [], [], None, 0.0
    for k, (controlled, count) in enumerate(zip(config.centres, config.samples_per_swing)):
        try:
            eq = swing_centre(robot, controlled, guess, tension_limits)
        except ConfigurationError:
            if guess is None:
                raise
            eq = swing_centre(robot, controlled, None, tension_limits)  # not from the last one
        guess = eq.zeta
        duration = (count - 1) / config.sampling_rate
        traj = simulation.swing(
            robot, eq.zeta, duration, free_velocity=config.free_velocity, dt=config.time_step
        )
        idx = sample_indices(traj.t, config.sampling_rate, count)
        rows["t"].append(t0 + traj.t[idx])
        rows["segment"].append(np.full(count, k))
        rows["zeta"].append(traj.zeta[idx])
        rows["tensions"].append(traj.tensions[idx])
        rows["v"].append(traj.v_body[idx])
        rows["v_dot"].append(traj.v_body_dot[idx])
        centres.append(eq.zeta)
        lengths.append(traj.locked_lengths)
        t0 += duration + 1.0 / config.sampling_rate + config.pause
        if progress is not None:
            progress(k + 1, config.n_segments)
    t, segment, zeta, tensions, v_body, v_body_dot = (np.concatenate(rows[k]) for k in rows)
    lengths = np.array(lengths)  # type: ignore[assignment]
    comments = (
        f"simulated experiment {config.name!r} on robot {robot.name!r}, seed {seed}",
        f"sensors: {suite.describe()}",
        f"{config.n_segments} swing centres, {len(t)} samples at {config.sampling_rate:g} Hz",
    )
    log = suite.measure(
        robot,
        t,
        segment,
        zeta,
        lengths,  # type: ignore[arg-type]
        rng,
        comments,
        (v_body, v_body_dot),
        tensions,
    )
    truth = GroundTruth(
        t=t,
        segment=segment,
        zeta=zeta,
        segment_lengths=lengths,  # type: ignore[arg-type]
        swivel_0=robot.inverse_kinematics(zeta[0]).swivel,  # type: ignore[arg-type]
        centres=np.array(centres),
        tensions=tensions,
        orientation=robot.orientation.name,
        metadata={
            "config": config.name,
            "robot": robot.name,
            "seed": int(seed),
            "sensors": asdict(suite),
            "sampling_rate": config.sampling_rate,
            "free_velocity": config.free_velocity.tolist(),
        },
    )
    return log, truth


def summarize(robot: Robot, log: MeasurementLog, truth: GroundTruth) -> dict:
    """Per-segment summary: centre, samples, natural frequencies [Hz], tension range [N]."""
    segments = []
    for k, rows in enumerate(log.segments):
        segments.append(
            {
                "segment": k,
                "centre": truth.centres[k],
                "samples": len(rows),
                "lengths": truth.segment_lengths[k],
                "frequencies": statics.natural_frequencies(robot, truth.centres[k]),
                "tension_min": float(truth.tensions[rows].min()),
                "tension_max": float(truth.tensions[rows].max()),
                "free_amplitude": np.ptp(truth.zeta[rows][:, list(robot.free)], axis=0),
            }
        )
    return {"samples": log.n_samples, "segments": segments}
