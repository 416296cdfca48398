"""Sensor models of the calibration as data: noise, biases, mount, time offset (issue 16).

A :class:`SensorModel` says, per channel group, the nominal standard deviation of a reading
(its *start value*), whether it is re-estimated from the residuals (:mod:`.noise`), its
error distribution and known bias, and how the inclinometer is mounted (rotation from the
sensor frame to the platform frame) and delayed against the encoders. Per-channel entries
(``dsigma_2``, ``l_3``, ``roll``, ...) override the group values.

The defaults fit real hardware rather than the thesis's simulation (:data:`DEFAULT_SD`):
0.5 mm for the length model (stretch and geometry errors of a real robot are 0.3-0.9 mm rms;
the thesis's 10 um tolerance is 30-90 times too tight), 0.5 deg for the swivel encoders and
the inclinometer, 1 deg for an AHRS yaw, 1 mm for the winch length change between
segments. They are start values: every channel that the log makes redundant is re-estimated
(the IRMA4U free swings give 0.2-0.3 mm and 0.17 deg, the four swivel encoders pooled). A
simulated robot with inextensible cables needs a tighter length model to reach its accuracy
(the thesis noise of :func:`from_noise_model`, or ``lengths: {sd: 10 um}``).

A sensors YAML (``cdpr calibrate LOG --sensors FILE``) holds the same fields; numbers are SI
(m, rad, s, N) or strings with a unit (``"0.5 deg"``, ``"1 mm"``, ``"10 ms"``)::

    lengths: {sd: 1 mm}                    # per-row length model (l(zeta) = l0 + dl + ...)
    length_changes: {sd: 2.3 mm, distribution: uniform}  # dl_i between segments
    swivel: {sd: 0.3 deg, estimate: false}
    inclinometer: {sd: 0.4 deg, mount: [0 deg, 1.9 deg, 0 deg], estimate_mount: 0,
                   lag: 10 ms, estimate_lag: false}
    yaw: {sd: 1 deg, estimate_offset: true}
    equilibrium: {force_sd: 5 N, moment_sd: 0.5}
    slack_tension: 1 N
    channels: {dsigma_2: {sd: 1 deg}}
"""

from __future__ import annotations

import math
import re
from collections.abc import Collection
from dataclasses import dataclass, field, fields, replace
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cdpr_pin.exceptions import ConfigurationError

if TYPE_CHECKING:
    from cdpr_pin.calibration.problem import NoiseModel
    from cdpr_pin.experiments.sensors import SensorSuite

DEG = math.pi / 180.0
DISTRIBUTIONS = ("gaussian", "uniform")
GROUPS = ("lengths", "length_changes", "swivel", "inclinometer", "yaw", "equilibrium")
#: start standard deviations of the default model [m, m, rad, rad, rad, N]
DEFAULT_SD = {"lengths": 5e-4, "length_changes": 1e-3, "swivel": 0.5 * DEG,
              "inclinometer": 0.5 * DEG, "yaw": 1.0 * DEG, "equilibrium": 5.0}  # fmt: skip
#: lower bounds of re-estimated standard deviations: no real sensor is better than this
FLOOR_SD = {"lengths": 1e-5, "length_changes": 1e-5, "swivel": 0.01 * DEG,
            "inclinometer": 0.01 * DEG, "yaw": 0.01 * DEG, "equilibrium": 1e-3}  # fmt: skip
MOUNT_PRIOR_SD = 10.0 * DEG  # [rad] a mount is within a few degrees of its drawing
LAG_PRIOR_SD = 0.05  # [s] an inclinometer lags its encoders by milliseconds
#: [N] below it a cable's length and swivel rows are not used. A taut light cable sags
#: little: at 1 N over 2 m the sag shortens the chord by microns, so rows down to about 1 N
#: follow the straight-cable model (with the stretch term); masking every row below 5 N drops
#: the large-swing rows that carry most of the curvature information (IRMA4U: 4 % of the
#: rows, l0 error 4.0 -> 1.4 mm along the weak direction)
SLACK_TENSION = 1.0
_UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "cm": 1e-2, "rad": 1.0, "deg": DEG, "mrad": 1e-3,
          "s": 1.0, "ms": 1e-3, "N": 1.0, "Nm": 1.0, "N m": 1.0, "m/N": 1.0,
          "um/N": 1e-6, "mm/N": 1e-3}  # fmt: skip
_QUANTITY = re.compile(r"^\s*([-+0-9.eE]+)\s*([A-Za-z/ ]*)\s*$")


def quantity(value: object, where: str) -> float:
    """A number in SI from a number or a string with a unit (``"0.5 deg"``)."""
    if isinstance(value, bool):
        raise ConfigurationError(f"{where}: expected a number, got {value!r}")
    if isinstance(value, (int, float, np.floating, np.integer)):
        out = float(value)
    elif isinstance(value, str) and (m := _QUANTITY.match(value)):
        unit = m.group(2).strip()
        if unit not in _UNITS and unit != "":
            raise ConfigurationError(
                f"{where}: unknown unit {unit!r} in {value!r}; use one of {sorted(_UNITS)}"
            )
        try:
            out = float(m.group(1)) * _UNITS.get(unit, 1.0)
        except ValueError:
            raise ConfigurationError(f"{where}: expected a number, got {value!r}") from None
    else:
        raise ConfigurationError(f"{where}: expected a number (SI) or 'value unit', got {value!r}")
    if not math.isfinite(out):
        raise ConfigurationError(f"{where}: expected a finite number, got {value!r}")
    return out


@dataclass(frozen=True)
class Channel:
    """Error model of one channel (or channel group).

    * ``sd``: nominal (start) standard deviation of the reading error [SI].
    * ``estimate``: re-estimate the sd from the residuals where the log makes it redundant.
    * ``distribution``: "gaussian" or "uniform" (sd = amplitude / sqrt 3); sets the largest
      residual that counts as plausible in the consistency check.
    * ``bias``: known constant bias, subtracted from the readings [SI].
    * ``floor``: smallest re-estimated sd [SI].
    """

    sd: float
    estimate: bool = True
    distribution: str = "gaussian"
    bias: float = 0.0
    floor: float = 0.0

    def __post_init__(self) -> None:
        if not (self.sd > 0 and math.isfinite(self.sd)):
            raise ConfigurationError(f"sensor sd must be positive and finite, got {self.sd!r}")
        if self.distribution not in DISTRIBUTIONS:
            raise ConfigurationError(
                f"distribution must be one of {DISTRIBUTIONS}, got {self.distribution!r}"
            )


def _channel(group: str, **kwargs: Any) -> Channel:
    return Channel(DEFAULT_SD[group], floor=FLOOR_SD[group], **kwargs)


@dataclass(frozen=True)
class SensorModel:
    """Error models of every sensor of a calibration log (module docstring).

    * ``mount``: known inclinometer mount, rotation vector [rad] of ``R_PI`` (``v_P = R_PI v_I``).
    * ``estimate_mount``: number of mount angles estimated jointly with l0 (0, 2 or 3), around
      ``mount`` with the prior sd ``mount_prior_sd`` (a raw, uncorrected inclinometer: 2
      or 3; a mount estimated from near-level static holds trades with l0: estimate it on
      a swing log and give it here for the holds).
    * ``lag``: known inclinometer delay against the encoders [s]; estimate_lag : estimate it
      (swing logs; a static hold has no time series to see it).
    * ``estimate_yaw_offset``: the AHRS yaw offset (its heading reference) is a nuisance.
    * ``slack_tension``: below it [N] (load cells) a cable's rows are not used.
    * ``channels``: per-channel overrides by name (``dsigma_2``, ``l_1``, ``dl_3``, ``roll``).
    """

    lengths: Channel = field(default_factory=lambda: _channel("lengths"))
    length_changes: Channel = field(default_factory=lambda: _channel("length_changes"))
    swivel: Channel = field(default_factory=lambda: _channel("swivel"))
    inclinometer: Channel = field(default_factory=lambda: _channel("inclinometer"))
    yaw: Channel = field(default_factory=lambda: _channel("yaw"))
    equilibrium: Channel = field(default_factory=lambda: _channel("equilibrium"))
    moment_arm: float = 0.1  # [m] moment sd = equilibrium sd x moment_arm
    mount: tuple = (0.0, 0.0, 0.0)
    estimate_mount: int = 0
    mount_prior_sd: float = MOUNT_PRIOR_SD
    lag: float = 0.0
    estimate_lag: bool = False
    lag_prior_sd: float = LAG_PRIOR_SD
    estimate_yaw_offset: bool = True
    slack_tension: float = SLACK_TENSION
    channels: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if isinstance(self.estimate_mount, bool) or self.estimate_mount not in (0, 2, 3):
            raise ConfigurationError(
                f"estimate_mount must be 0, 2 or 3 angles, got {self.estimate_mount!r}"
            )
        if not isinstance(self.estimate_lag, bool):
            raise ConfigurationError(
                f"estimate_lag must be true or false, got {self.estimate_lag!r}"
            )
        mount = np.asarray(self.mount, dtype=float)
        if mount.shape != (3,) or not np.all(np.isfinite(mount)):
            raise ConfigurationError(f"mount: expected 3 angles [rad], got {self.mount!r}")
        for name in ("mount_prior_sd", "lag_prior_sd"):
            if not getattr(self, name) > 0:
                raise ConfigurationError(f"{name} must be positive, got {getattr(self, name)!r}")
        for name, ch in self.channels.items():
            if not isinstance(ch, Channel):
                raise ConfigurationError(f"channels.{name}: expected a Channel, got {ch!r}")

    def channel(self, group: str, name: str) -> Channel:
        """The model of channel ``name`` of ``group`` (a per-channel override if given)."""
        return self.channels.get(name, getattr(self, group))

    def with_sd(self, **sds: float) -> SensorModel:
        """A copy with new start sd's per group or channel name (SI), e.g. ``swivel=0.003``."""
        out = self
        for key, sd in sds.items():
            if key in GROUPS:
                out = replace(out, **{key: replace(getattr(out, key), sd=float(sd))})
            else:
                base = out.channels.get(key) or getattr(out, channel_group(key))
                out = replace(out, channels={**out.channels, key: replace(base, sd=float(sd))})
        return out

    def fixed(self) -> SensorModel:
        """The same model with every sd held at its given value (no re-estimation)."""
        groups = {g: replace(getattr(self, g), estimate=False) for g in GROUPS}
        chans = {k: replace(v, estimate=False) for k, v in self.channels.items()}
        return replace(self, channels=chans, **groups)

    def to_dict(self) -> dict:
        """A YAML-ready mapping (SI numbers) that :func:`sensor_model_from_dict` reads back."""
        out = {}
        for g in GROUPS:
            ch = getattr(self, g)
            out[g] = {"sd": ch.sd, "estimate": ch.estimate, "distribution": ch.distribution}
            if ch.bias:
                out[g]["bias"] = ch.bias
        incl = out["inclinometer"]
        incl.update(mount=[float(a) for a in self.mount], lag=float(self.lag),
                    estimate_mount=self.estimate_mount, estimate_lag=self.estimate_lag)  # fmt: skip
        out["yaw"]["estimate_offset"] = self.estimate_yaw_offset
        out["equilibrium"]["moment_arm"] = self.moment_arm
        out["slack_tension"] = self.slack_tension
        out["channels"] = {
            k: {"sd": v.sd, "estimate": v.estimate, "bias": v.bias}
            for k, v in self.channels.items()
        }
        return out


def from_noise_model(noise: NoiseModel) -> SensorModel:
    """The fixed sensor model of a legacy :class:`~cdpr_pin.calibration.problem.NoiseModel`
    (thesis weights: uniform swivel and length-change errors, Gaussian inclinometers, the
    length-model tolerance; mount and lag known to be zero)."""
    return SensorModel(
        lengths=Channel(noise.length_model_sd, False, floor=noise.length_model_sd),
        length_changes=Channel(noise.length_change_sd, False, "uniform"),
        swivel=Channel(noise.swivel_sd, False, "uniform"),
        inclinometer=Channel(noise.inclinometer_sd, False),
        estimate_mount=0,
        estimate_lag=False,
    ).fixed()


def from_sensor_suite(suite: SensorSuite) -> SensorModel:
    """The sensor model of simulated sensors (an :class:`~cdpr_pin.experiments.sensors.
    SensorSuite`): their swivel, winch-encoder and inclinometer noise known and held (a
    simulation knows its sensors as a data sheet would), the length model (constant length
    within a segment) at its default start value and re-estimated, mount and lag zero."""
    from cdpr_pin.calibration.problem import NoiseModel

    noise = NoiseModel.from_suite(suite)
    return SensorModel(
        length_changes=Channel(noise.length_change_sd, False, "uniform"),
        swivel=Channel(noise.swivel_sd, False, "uniform"),
        inclinometer=Channel(noise.inclinometer_sd, False),
        estimate_mount=0,
        estimate_lag=False,
    )


# -- YAML / dict input ----------------------------------------------------------------------
_CHANNEL_KEYS = {"sd", "estimate", "distribution", "bias", "floor"}
_EXTRA = {
    "inclinometer": {
        "mount",
        "estimate_mount",
        "mount_prior_sd",
        "lag",
        "estimate_lag",
        "lag_prior_sd",
    },
    "yaw": {"estimate_offset"},
    "equilibrium": {"moment_arm", "force_sd", "moment_sd"},
}
_TOP = set(GROUPS) | {"slack_tension", "channels"}


def _bool(value: object, where: str) -> bool | None:
    if value is None or isinstance(value, bool):
        return value
    raise ConfigurationError(f"{where}: expected true or false, got {value!r}")


def _read_channel(data: object, base: Channel, where: str, extra: Collection[str] = ()) -> Channel:
    if not isinstance(data, dict):
        raise ConfigurationError(f"{where}: expected a mapping, got {data!r}")
    unknown = sorted(set(data) - _CHANNEL_KEYS - set(extra))
    if unknown:
        raise ConfigurationError(
            f"{where}: unknown keys {unknown}; allowed {sorted(_CHANNEL_KEYS | set(extra))}"
        )
    kw = {}
    for key in ("sd", "bias", "floor"):
        if key in data:
            kw[key] = quantity(data[key], f"{where}.{key}")
    if "estimate" in data:
        kw["estimate"] = _bool(data["estimate"], f"{where}.estimate")
    if "distribution" in data:
        kw["distribution"] = data["distribution"]
    try:
        return replace(base, **kw)
    except ConfigurationError as exc:
        raise ConfigurationError(f"{where}: {exc}") from None


def sensor_model_from_dict(data: object, where: str = "sensors") -> SensorModel:
    """A :class:`SensorModel` from a mapping (the sensors YAML, module docstring)."""
    if data is None:
        return SensorModel()
    if not isinstance(data, dict):
        raise ConfigurationError(f"{where}: expected a mapping, got {data!r}")
    unknown = sorted(set(data) - _TOP)
    if unknown:
        raise ConfigurationError(f"{where}: unknown keys {unknown}; allowed {sorted(_TOP)}")
    model, kw = SensorModel(), {}
    for g in GROUPS:
        if g in data:
            entry = dict(data[g]) if isinstance(data[g], dict) else data[g]
            if g == "equilibrium" and isinstance(entry, dict) and "force_sd" in entry:
                entry["sd"] = entry.pop("force_sd")
            kw[g] = _read_channel(entry, getattr(model, g), f"{where}.{g}", _EXTRA.get(g, ()))
    incl = data.get("inclinometer") or {}
    if "mount" in incl:
        mount = incl["mount"]
        if not isinstance(mount, (list, tuple)) or len(mount) not in (2, 3):
            raise ConfigurationError(f"{where}.inclinometer.mount: expected 2 or 3 angles")
        kw["mount"] = tuple([quantity(a, f"{where}.inclinometer.mount") for a in mount] + [0.0])[:3]
    for key in ("lag", "mount_prior_sd", "lag_prior_sd"):
        if key in incl:
            kw[key] = quantity(incl[key], f"{where}.inclinometer.{key}")
    if "estimate_mount" in incl:
        kw["estimate_mount"] = incl["estimate_mount"]
    if "estimate_lag" in incl:
        kw["estimate_lag"] = _bool(incl["estimate_lag"], f"{where}.inclinometer.estimate_lag")
    if "estimate_offset" in (data.get("yaw") or {}):
        kw["estimate_yaw_offset"] = _bool(data["yaw"]["estimate_offset"], f"{where}.yaw")
    eq = data.get("equilibrium") or {}
    if "moment_arm" in eq or "moment_sd" in eq:
        force = kw.get("equilibrium", model.equilibrium).sd
        arm = eq.get("moment_arm")
        kw["moment_arm"] = (
            quantity(arm, f"{where}.equilibrium.moment_arm") if arm is not None
            else quantity(eq["moment_sd"], f"{where}.equilibrium.moment_sd") / force
        )  # fmt: skip
    if "slack_tension" in data:
        kw["slack_tension"] = quantity(data["slack_tension"], f"{where}.slack_tension")
    chans = data.get("channels") or {}
    if not isinstance(chans, dict):
        raise ConfigurationError(f"{where}.channels: expected a mapping of channel names")
    kw["channels"] = {
        str(name): _read_channel(entry, _channel_base(str(name), kw, model), f"{where}.{name}")
        for name, entry in chans.items()
    }
    try:
        return replace(model, **kw)
    except ConfigurationError as exc:
        raise ConfigurationError(f"{where}: {exc}") from None


def channel_group(name: str) -> str:
    """The group of a channel name (``dsigma_2`` -> swivel); ConfigurationError if unknown."""
    prefix = name.rsplit("_", 1)[0] if re.fullmatch(r"[a-z]+_\d+", name) else name
    groups = {"l": "lengths", "dl": "length_changes", "sigma": "swivel", "dsigma": "swivel",
              "roll": "inclinometer", "pitch": "inclinometer", "yaw": "yaw"}  # fmt: skip
    if prefix not in groups:
        raise ConfigurationError(
            f"unknown sensor channel {name!r}: expected l_i, dl_i, sigma_i, dsigma_i, roll, "
            "pitch or yaw"
        )
    return groups[prefix]


def _channel_base(name: str, kw: dict, model: SensorModel) -> Channel:
    group = channel_group(name)
    return kw.get(group, getattr(model, group))


def load_sensor_model(path: str | PathLike) -> SensorModel:
    """Read a sensors YAML file (module docstring); errors name the file and the entry."""
    import yaml

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigurationError(f"cannot read sensors file {path}: {exc}") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigurationError(f"{path}: not valid YAML: {exc}") from None
    return sensor_model_from_dict(data, str(path))


def field_names() -> tuple[str, ...]:
    return tuple(f.name for f in fields(SensorModel))
