"""Task inputs from their JSON parameters: robots, experiment configs, sensors, noise models.

Robots and configs are loaded once per process (a worker runs many tasks on the same robot)
and simulated logs are memoized per process for the last few experiments: tasks that share
an experiment (same robot, config, sensors and seed, e.g. several methods on one log) then
simulate it once on a worker. Both are pure functions of the parameters, so the caches never
change a result.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import replace
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from cdpr_pin.exceptions import ConfigurationError

if TYPE_CHECKING:
    from cdpr_pin.experiments.logs import MeasurementLog
    from cdpr_pin.experiments.runner import ExperimentConfig
    from cdpr_pin.experiments.sensors import SensorSuite
    from cdpr_pin.model.robot import Robot


NOISE_FIELDS = ("swivel_error", "length_error", "inclinometer_sd")


def _key(value: Any) -> str:
    return json.dumps(value, sort_keys=True)


def robot_from_param(robot: str | Mapping[str, Any]) -> Robot:
    """An embedded robot name, or ``{pulleys: PATH, urdf: PATH (optional), orientation}``."""
    return _robot(_key(robot))


@lru_cache(maxsize=8)
def _robot(key: str) -> Any:
    from cdpr_pin.model.loader import embedded_robot, load_robot

    robot = json.loads(key)  # checked by the spec (spec._check_robot)
    if isinstance(robot, str):
        return embedded_robot(robot)
    return load_robot(robot.get("urdf"), robot["pulleys"], orientation=robot.get("orientation"))


def robot_label(robot: str | Mapping[str, Any]) -> str:
    """Short name of a robot parameter for the result table."""
    if isinstance(robot, dict):
        return str(robot.get("name") or robot["pulleys"])
    return str(robot)


def config_from_param(config: str | Mapping[str, Any]) -> ExperimentConfig:
    """A shipped config name, a YAML path, or an inline mapping (docs/dynamics.md schema)."""
    return _config(_key(config))


@lru_cache(maxsize=16)
def _config(key: str) -> Any:
    from cdpr_pin.experiments import config_from_dict, load_config

    config = json.loads(key)
    if isinstance(config, dict):
        return config_from_dict(config, "inline experiment config of the study")
    return load_config(config)


def config_label(config: str | Mapping[str, Any]) -> str:
    if isinstance(config, dict):
        return str(config.get("name", "inline"))
    return str(config)


def experiment_config(params: dict) -> ExperimentConfig:
    """The experiment config of a calibration task with its sensors and noise scale."""
    from cdpr_pin.experiments.sensors import SensorSuite

    config = config_from_param(params["config"])
    suite = config.sensors
    if params.get("sensors"):
        overrides = dict(params["sensors"])
        SensorSuite.from_dict(overrides)  # validates the keys
        suite = replace(suite, **overrides)
    if params.get("encoders"):
        suite = replace(suite, encoders=params["encoders"])
    scale = float(params.get("noise_scale", 1.0))
    if not scale >= 0:
        raise ConfigurationError(f"noise_scale must be >= 0, got {scale}")
    if scale != 1.0:
        noise = {f: getattr(suite, f) for f in NOISE_FIELDS if getattr(suite, f) is not None}
        suite = replace(suite, **{f: scale * v for f, v in noise.items()})
    return replace(config, sensors=suite)


def noise_model(suite: SensorSuite) -> Any:
    """Calibration weights matched to the sensors that made the log."""
    from cdpr_pin.calibration import NoiseModel

    default = NoiseModel()
    return NoiseModel(
        swivel_amplitude=suite.swivel_error or default.swivel_amplitude,
        length_change_amplitude=suite.length_error or default.length_change_amplitude,
        inclinometer_sd=suite.inclinometer_sd or default.inclinometer_sd,
    )


EXPERIMENT_KEYS = ("robot", "config", "sensors", "encoders", "noise_scale", "seed", "source")


def experiment_key(params: dict) -> str:
    """What a calibration task's log depends on (tasks with equal keys share the log)."""
    return _key({k: params.get(k) for k in EXPERIMENT_KEYS})


def simulated_log(params: dict) -> tuple[MeasurementLog, NDArray[np.float64], SensorSuite]:
    """(log, true l0, sensor suite) of a calibration task's experiment (memoized)."""
    return _simulated(experiment_key(params))


@lru_cache(maxsize=4)
def _simulated(key: str) -> tuple[Any, ...]:
    from cdpr_pin.experiments import run_experiment

    params = json.loads(key)
    robot = robot_from_param(params["robot"])
    config = experiment_config(params)
    if params["source"] == "synthetic":
        from cdpr_pin.calibration import synthetic

        log, truth = synthetic.make_log(
            robot, config.name, seed=params["seed"], noise=noise_model(config.sensors),
            swivel=config.sensors.encoders,
        )  # fmt: skip
    else:
        log, truth = run_experiment(robot, config, seed=params["seed"])
    return log, truth.initial_lengths, config.sensors
