"""Checks of measurement-log values: finiteness, ordering, segment rules, SI plausibility,
and the checks against a robot (cable count, length and tension scale).

Plausibility limits (SI; a log in degrees or millimetres exceeds them at once):

- swivel angles and increments, yaw: within +-2 pi rad (a swivel pulley does not turn a
  full turn while the platform swings);
- roll and pitch: within +-pi/2 rad (a hanging platform never lies on its side);
- lengths ``l_i`` in (0, 1000] m and length changes ``|dl_i|`` <= 1000 m; with a robot, both
  within :data:`LENGTH_FACTOR` times the robot's size (pulley span + platform);
- tensions ``|tau_i|`` <= 1e7 N; with a robot, <= :data:`TENSION_FACTOR` m |g|.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from cdpr_pin.exceptions import LogFormatError

if TYPE_CHECKING:
    from cdpr_pin.experiments.logs import MeasurementLog
    from cdpr_pin.model.robot import Robot


ANGLE_LIMIT = 2.0 * np.pi  # [rad]
TILT_LIMIT = 0.5 * np.pi  # [rad]
LENGTH_LIMIT = 1000.0  # [m]
TENSION_LIMIT = 1e7  # [N]
SEGMENT0_TOL = 1e-9  # [m] |dl_i| allowed in the first segment
LENGTH_FACTOR = 3.0  # lengths beyond 3 x (pulley span + platform size) are implausible
TENSION_FACTOR = 1000.0  # tensions beyond 1000 m |g| are implausible
NAN_ALLOWED = ("lengths", "tensions", "yaw")
COLUMN = {"swivel": "sigma", "swivel_increments": "dsigma", "length_changes": "dl",
          "lengths": "l", "tensions": "tau", "roll_pitch": "roll/pitch", "yaw": "yaw",
          "t": "t", "segment": "segment"}  # fmt: skip
_RANGES = {  # array: (limit, unit hint)
    "swivel": (ANGLE_LIMIT, "radians, not degrees"),
    "swivel_increments": (ANGLE_LIMIT, "radians, not degrees"),
    "yaw": (ANGLE_LIMIT, "radians, not degrees"),
    "roll_pitch": (TILT_LIMIT, "radians, not degrees"),
    "length_changes": (LENGTH_LIMIT, "metres, not millimetres"),
    "lengths": (LENGTH_LIMIT, "metres, not millimetres"),
    "tensions": (TENSION_LIMIT, "newtons"),
}


def _first(mask: np.ndarray) -> tuple[int, int]:
    idx = np.argwhere(mask)[0]
    return int(idx[0]), int(idx[1]) if len(idx) > 1 else -1


def _name(array: str, col: int) -> str:
    base = COLUMN[array]
    if array == "roll_pitch":
        return ("roll", "pitch")[col]
    return f"{base}_{col + 1}" if col >= 0 and array not in ("t", "segment", "yaw") else base


def check_values(
    arrays: dict,
    segments: Sequence[np.ndarray],
    at: Callable[[int], str],
    dl_relative_to_first: bool = True,
) -> None:
    """Validate the float arrays of a log (name -> array); ``at(row)`` locates a row;
    ``dl_relative_to_first``: the ``dl_i`` of the first segment must be 0."""
    for name, arr in arrays.items():
        bad = ~np.isfinite(arr) if name not in NAN_ALLOWED else np.isinf(arr)
        if bad.any():
            row, col = _first(bad)
            raise LogFormatError(
                f"{at(row)}: {_name(name, col)} is {arr[bad][0]}: expected a finite number"
                + ("" if name in NAN_ALLOWED else " (NaN is allowed only in l_i, tau_i, yaw)")
            )
    _check_time_and_segments(arrays, segments, at, dl_relative_to_first)
    for name, (limit, hint) in _RANGES.items():
        arr = arrays.get(name)
        if arr is None:
            continue
        over = np.abs(np.nan_to_num(arr)) > limit
        if over.any():
            row, col = _first(over)
            raise LogFormatError(
                f"{at(row)}: {_name(name, col)} = {arr[over][0]:.6g} is beyond +-{limit:.4g}: "
                f"implausible in SI units; the log must be in {hint}"
            )
    lengths = arrays.get("lengths")
    if lengths is not None and np.any(lengths <= 0):
        row, col = _first(lengths <= 0)
        raise LogFormatError(f"{at(row)}: {_name('lengths', col)} <= 0: lengths are positive [m]")


def _check_time_and_segments(
    arrays: dict[str, Any], segments: Any, at: Any, dl_relative_to_first: Any
) -> None:
    t, segment = arrays["t"], arrays["segment"]
    if np.any(segment != np.round(segment)):
        raise LogFormatError(f"{at(int(np.argmax(segment != np.round(segment))))}: "
                             "segment ids must be integers")  # fmt: skip
    steps = np.diff(t)
    if np.any(steps <= 0):
        row = int(np.argmax(steps <= 0)) + 1
        raise LogFormatError(
            f"{at(row)}: t = {float(t[row])!r} s does not increase (previous "
            f"{float(t[row - 1])!r} s): "
            "t must increase strictly"
        )
    dl = arrays.get("length_changes")
    if dl is None or not len(segments):
        return
    for rows in segments:
        spread = np.ptp(dl[rows], axis=0)
        if spread.max() > 0:
            col = int(np.argmax(spread))
            raise LogFormatError(
                f"{at(int(rows[0]))}: dl_{col + 1} varies within segment {int(segment[rows[0]])} "
                f"(by {spread[col]:.3g} m): dl_i is one value per segment; put per-row lengths "
                "in l_i columns"
            )
    first = np.abs(dl[segments[0][0]])
    if dl_relative_to_first and first.max() > SEGMENT0_TOL:
        col = int(np.argmax(first))
        raise LogFormatError(
            f"{at(int(segments[0][0]))}: dl_{col + 1} = {dl[segments[0][0], col]:.6g} m in the "
            f"first segment ({int(segment[segments[0][0]])}): dl_i are changes relative to the "
            "first segment and must be 0 there"
        )


def timing_runs(
    t: np.ndarray, segments: Sequence[np.ndarray], gap_factor: float
) -> tuple[np.ndarray, ...]:
    """Cut each segment's rows where a step exceeds ``gap_factor`` x its median step."""
    runs = []
    for rows in segments:
        if len(rows) < 3:
            runs.append(rows)
            continue
        steps = np.diff(t[rows])
        cuts = np.flatnonzero(steps > gap_factor * np.median(steps)) + 1
        runs.extend(np.split(rows, cuts))
    return tuple(runs)


def robot_size(robot: Robot) -> float:
    """Pulley span + twice the largest anchor distance from P [m]: a bound on cable lengths."""
    p_WD = robot.pulleys.p_WD
    span = float(np.max(np.linalg.norm(p_WD[:, None] - p_WD[None], axis=-1)))
    return span + 2.0 * float(np.max(np.linalg.norm(robot.p_PA, axis=1)))


def check_log_for_robot(log: MeasurementLog, robot: Robot) -> None:
    """Checks of a log against a robot, before any estimation (fast: no solver).

    The cable counts agree; ``l_i`` and ``|dl_i|`` are below :data:`LENGTH_FACTOR` times
    the robot size (a log in millimetres is caught); tensions below :data:`TENSION_FACTOR`
    m |g|. Raises :class:`LogFormatError` naming the log and the robot.
    """
    where = f"{log.source}: " if log.source else ""
    if log.n_cables != robot.n_cables:
        group = "sigma" if log.swivel is not None else "dsigma"
        raise LogFormatError(
            f"{where}the log has {log.n_cables} cables ({group}_1..{group}_{log.n_cables}) but "
            f"robot {robot.name!r} has {robot.n_cables}: a log of another robot?"
        )
    bound = LENGTH_FACTOR * robot_size(robot)
    for name, arr in (("l", log.lengths), ("dl", log.length_changes)):
        if arr is not None and np.nanmax(np.abs(arr), initial=0.0) > bound:
            value = np.nanmax(np.abs(arr))
            raise LogFormatError(
                f"{where}{name}_i up to {value:.6g} m for robot {robot.name!r} whose cables "
                f"cannot exceed about {bound:.3g} m: is the log in millimetres? Use metres"
            )
    if log.tensions is not None:
        weight = robot.platform.mass * float(np.linalg.norm(robot.platform.gravity))
        value = np.nanmax(np.abs(log.tensions), initial=0.0)
        if value > TENSION_FACTOR * weight:
            raise LogFormatError(
                f"{where}tau_i up to {value:.6g} N for a platform weighing {weight:.3g} N: "
                "implausible; tensions are in newtons"
            )
