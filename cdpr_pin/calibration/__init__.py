"""Initial-pose self-calibration of UACDPRs from free-motion or static-hold logs (thesis
Ch. 3, App. A; real data: issue 16).

``calibrate(robot, log, method=None)`` estimates the initial cable lengths l0 (and the
swivel offsets sigma0 with incremental encoders), the nuisances switched on (inclinometer
mount and lag, AHRS yaw offset, cable compliance, ...), the noise of every redundant channel
and the pose of every sample, with an honest uncertainty, an observability report and a
consistency check. Methods:

* maximum likelihood, variable projection with per-sample Schur elimination
  (:mod:`.pipeline`, the default): ``"ml_incremental"``, ``"ml_absolute"``,
  ``"ml_inclinometer"``;
* dynamics-aware maximum likelihood (:mod:`.dynamic`, issue 17): ``"ml_dynamic"`` (the
  free-motion equations of motion also constrain l0; falls back to the kinematic estimate
  when the log does not fit free motion);
* thesis, as published (:mod:`.legacy`): ``"incremental_swivel"`` (Sec. 3.1),
  ``"absolute_swivel"`` (Sec. 3.2), ``"swivel_inclinometer"`` (Sec. 3.3), SciPy TRF.

``method=None`` picks ``ml_inclinometer`` when the log has roll/pitch, else ``ml_absolute``
with absolute swivel angles, else ``ml_incremental``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import fields, replace
from os import PathLike
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration import improved, thesis
from cdpr_pin.calibration.consistency import CalibrationWarning
from cdpr_pin.calibration.legacy import build, calibrate_legacy, formulation_for
from cdpr_pin.calibration.options import CalibrationOptions, parse_length_reference
from cdpr_pin.calibration.problem import Formulation, NoiseModel
from cdpr_pin.calibration.result import CalibrationError, CalibrationResult, raise_if_failed
from cdpr_pin.calibration.sensors import (
    Channel,
    SensorModel,
    from_noise_model,
    from_sensor_suite,
    load_sensor_model,
    sensor_model_from_dict,
)
from cdpr_pin.exceptions import ConfigurationError, LogFormatError
from cdpr_pin.experiments.logs import MeasurementLog, as_log

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from cdpr_pin.model.robot import Robot

METHODS = thesis.THESIS_METHODS + improved.IMPROVED_METHODS
#: methods registered by other subpackages (:func:`register_method`), name -> entry point
_REGISTERED: dict[str, Callable[..., CalibrationResult]] = {}


def register_method(name: str, entry: Callable[..., CalibrationResult]) -> None:
    """Make ``calibrate(robot, log, method=name)`` (and ``cdpr calibrate --method name``) call

    ``entry(robot, log, *, initial_lengths, sensors, options, progress) -> CalibrationResult``

    with the log read (:func:`~cdpr_pin.experiments.logs.as_log`), ``initial_lengths`` checked
    ((n,) [m] or None), ``sensors`` a :class:`SensorModel` (defaults if not given),
    ``options`` a :class:`CalibrationOptions` whose ``max_iterations`` is set, and
    ``progress(iteration, cost)`` or None; ``raise_on_failure`` is applied to its result.
    """
    if name in METHODS:
        raise ConfigurationError(f"calibration method {name!r} is built in")
    if not callable(entry):
        raise ConfigurationError(f"register_method({name!r}): the entry point must be callable")
    _REGISTERED[name] = entry


def available_methods() -> tuple[str, ...]:
    """Built-in methods (:data:`METHODS`) and the registered ones."""
    return METHODS + tuple(_REGISTERED)


def _changed(value: object, default: object) -> list[str]:
    """Names of the dataclass fields of ``value`` that differ from ``default`` (arrays by
    value)."""

    def differs(a: object, b: object) -> bool:
        if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
            return not np.array_equal(a, b)
        return bool(a != b)

    return [
        f.name for f in fields(value) if differs(getattr(value, f.name), getattr(default, f.name))
    ]


def _ml_dynamic(
    robot: Robot,
    log: MeasurementLog,
    *,
    initial_lengths: np.ndarray | None,
    sensors: SensorModel,
    options: CalibrationOptions,
    progress: Callable[[int, float], None] | None,
) -> CalibrationResult:
    """``method="ml_dynamic"``: :func:`cdpr_pin.calibration.dynamic.calibrate_dynamic`
    (imported on first use; its result has the fields of :class:`CalibrationResult` the
    callers read: ``ok``, ``status``, ``converged``, ``initial_lengths``,
    ``initial_lengths_std`` ...). A sensor model or options it would not use are refused."""
    from cdpr_pin.calibration.dynamic import DynamicOptions, calibrate_dynamic

    unused = _changed(sensors, SensorModel()) + _changed(
        options, replace(CalibrationOptions(), max_iterations=options.max_iterations)
    )
    if unused:
        raise ConfigurationError(f"method 'ml_dynamic' does not take {', '.join(unused)}")
    dyn_options = DynamicOptions(max_iterations=options.max_iterations)
    result: CalibrationResult = calibrate_dynamic(  # duck-typed: DynamicCalibrationResult
        robot, log, initial_lengths, options=dyn_options, progress=progress
    )
    return result


_REGISTERED["ml_dynamic"] = _ml_dynamic


SOLVERS = ("varpro", "schur", "trf")

__all__ = [
    "METHODS",
    "CalibrationError",
    "CalibrationOptions",
    "CalibrationResult",
    "CalibrationWarning",
    "Channel",
    "Formulation",
    "NoiseModel",
    "SensorModel",
    "available_methods",
    "build",
    "calibrate",
    "formulation_for",
    "from_sensor_suite",
    "load_sensor_model",
    "parse_length_reference",
    "register_method",
    "sensor_model_from_dict",
]

_ML = {"ml_incremental": ("incremental", False), "ml_absolute": ("absolute", False),
       "ml_inclinometer": (None, True)}  # fmt: skip


def _check_iterations(max_iterations: object) -> int:
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, (int, np.integer)):
        raise ConfigurationError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
    if max_iterations < 1:
        raise ConfigurationError(f"max_iterations must be >= 1, got {max_iterations}")
    return int(max_iterations)


def _check_lengths(robot: Robot, initial_lengths: ArrayLike | None) -> np.ndarray | None:
    if initial_lengths is None:
        return None
    try:
        out = np.asarray(initial_lengths, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"initial_lengths must be {robot.n_cables} numbers [m], got {initial_lengths!r}"
        ) from None
    if out.shape != (robot.n_cables,) or not np.all(np.isfinite(out)) or np.any(out <= 0):
        raise ConfigurationError(
            f"initial_lengths must be {robot.n_cables} finite positive lengths [m] (one per "
            f"cable of robot {robot.name!r}), got {initial_lengths!r}"
        )
    return out


def calibrate(
    robot: Robot,
    log: MeasurementLog | str | PathLike,
    method: str | None = None,
    *,
    initial_lengths: ArrayLike | None = None,
    sensors: SensorModel | None = None,
    options: CalibrationOptions | None = None,
    noise: NoiseModel | None = None,
    velocity_equations: bool | None = None,
    order: int = 7,
    solver: str | None = None,
    max_iterations: int | None = None,
    formulation: Formulation | None = None,
    loss: str = "linear",
    progress: Callable[[int, float], None] | None = None,
    raise_on_failure: bool = False,
) -> CalibrationResult:
    """Estimate l0 (and sigma0, the nuisances, the noise, the poses) from a log.

    Parameters
    ----------
    robot : cdpr_pin.Robot
    log : :class:`~cdpr_pin.experiments.logs.MeasurementLog`, or the path of a CSV log.
    method : one of :data:`METHODS` or a registered method (:func:`register_method`), or
        None for the best one for the log's columns.
    initial_lengths : (n,) a guess of l0 [m]: one more candidate of the data-driven guess
        (maximum likelihood), the start of the thesis methods (default: home pose).
    sensors : :class:`SensorModel` (noise start values, which are re-estimated, mount,
        lag, per-channel overrides); default: real-hardware defaults.
    options : :class:`CalibrationOptions` (nuisances, references, exclusions, budget).
    noise : legacy :class:`NoiseModel`: the thesis's fixed weights (known noise; no
        re-estimation, mount and lag zero). Exclusive with ``sensors``.
    velocity_equations, order, formulation : thesis formulations (G_k on by default).
    solver : "varpro" (default for ml methods), "schur" (the previous sparse-LU solver of
        the improved formulation) or "trf" (SciPy, default for thesis methods).
    max_iterations : iteration limit of each solve (>= 1; default 100, or the options').
    loss : robust SciPy loss (needs solver="trf").
    progress : ``progress(iteration, cost)`` after every accepted step.
    raise_on_failure : raise :class:`CalibrationError` instead of returning ``ok=False``.

    Returns
    -------
    CalibrationResult
        ``ok`` = converged and data consistent with the model; ``status`` says why not.
    """
    log = as_log(log)
    if max_iterations is None:
        max_iterations = options.max_iterations if options is not None else 100
    max_iterations = _check_iterations(max_iterations)
    method = method or improved.best_method(log)
    if method in _REGISTERED:
        ignored = {"noise": noise is not None, "velocity_equations": velocity_equations is not None,
                   "order": order != 7, "solver": solver is not None,
                   "formulation": formulation is not None, "loss": loss != "linear"}  # fmt: skip
        if any(ignored.values()):
            names = ", ".join(k for k, v in ignored.items() if v)
            raise ConfigurationError(f"method {method!r} does not take {names}")
        opts = replace(options or CalibrationOptions(), max_iterations=max_iterations)
        result = _REGISTERED[method](robot, log, initial_lengths=_check_lengths(robot,
                                     initial_lengths), sensors=sensors or SensorModel(),
                                     options=opts, progress=progress)  # fmt: skip
        return raise_if_failed(result, raise_on_failure)
    if method not in METHODS:
        raise ConfigurationError(
            f"unknown calibration method {method!r}; use one of {available_methods()}"
        )
    if solver is not None and solver not in SOLVERS:
        raise ConfigurationError(f"solver must be one of {SOLVERS}, not {solver!r}")
    if loss != "linear" and solver != "trf":
        raise ConfigurationError("robust losses need solver='trf'")
    if sensors is not None and noise is not None:
        raise ConfigurationError("give either sensors= (SensorModel) or noise= (NoiseModel)")
    initial_lengths = _check_lengths(robot, initial_lengths)
    legacy = method in thesis.THESIS_METHODS or solver in ("schur", "trf") or formulation
    if legacy:
        if solver == "varpro":
            raise ConfigurationError("the thesis methods need solver 'trf' or 'schur'")
        solver = solver or ("trf" if method in thesis.THESIS_METHODS else "schur")
        form = formulation or formulation_for(method, log, noise, velocity_equations, order)
        result = calibrate_legacy(robot, log, method, form, initial_lengths, solver,
                                  max_iterations, loss, progress)  # fmt: skip
        return raise_if_failed(result, raise_on_failure)
    from cdpr_pin.calibration.pipeline import calibrate_ml

    swivel, incl = _ML[method]
    if incl and log.roll_pitch is None:
        raise LogFormatError(f"{method} needs the roll and pitch (inclinometer) columns")
    if sensors is None:
        sensors = from_noise_model(noise) if noise is not None else SensorModel()
    opts = replace(options or CalibrationOptions(), max_iterations=max_iterations)
    result = calibrate_ml(robot, log, method, swivel, incl, sensors, opts, initial_lengths,
                          progress)  # fmt: skip
    return raise_if_failed(result, raise_on_failure)
