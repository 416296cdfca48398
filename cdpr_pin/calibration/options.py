"""Options of the calibration and the layout of its globals for a log.

:class:`CalibrationOptions` switches every nuisance on or off (``None``: decided from the
log and the sensor model, see :func:`make_layout`), sets the noise re-estimation, the
length references (tape-measure priors), the exclusions and the time budget.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.data import CalibrationData
from cdpr_pin.calibration.hold_finder import HOLD_MODES
from cdpr_pin.calibration.layout import Block, GlobalLayout
from cdpr_pin.calibration.sensors import SensorModel, quantity
from cdpr_pin.exceptions import ConfigurationError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from cdpr_pin.model.robot import Robot

GEOMETRY = ("pulleys", "anchors")
GEOMETRY_PRIOR_SD = 5e-3  # [m] a pulley or anchor is within millimetres of its drawing
COMPLIANCE_PRIOR_SD = 1e-4  # [m/N] (real cables: 10-100 um/N): only where data say nothing
SCALE_PRIOR_SD = 0.05  # transmission-ratio error (5 %)
COG_PRIOR_SD = 0.05  # [m]
TENSION_OFFSET_PRIOR_SD = 50.0  # [N] load-cell offsets (the real IRMA4U: 4-22 N)
TENSION_SCALE_PRIOR_SD = 0.2  # relative load-cell scale errors
SWIVEL_BIAS_PRIOR_SD = math.radians(5.0)  # absolute encoders: offset within degrees
YAW_OFFSET_PRIOR_SD = math.pi  # heading reference: anything


@dataclass(frozen=True)
class CalibrationOptions:
    """What is estimated jointly with l0 and how (``None``: automatic, see make_layout).

    * ``compliance``: cable stretch per newton from the load cells (auto: when the log has tau_i).
    * ``length_scale``: winch transmission-ratio error per cable (off).
    * ``swivel_offsets``: absolute encoders' biases (off; incremental: sigma0 always estimated).
    * ``geometry``: corrections of ("pulleys", "anchors") positions, prior ``geometry_sd``.
    * ``statics``: equilibrium rows with the COG offset (auto: on for static holds with load
      cells, :mod:`.static_holds`).
    * ``tension_offsets``: per-cable load-cell offsets with the equilibrium rows (auto: on
      with them; the real IRMA4U load cells are off by 4-22 N, docs/static_holds.md).
    * ``tension_scales``: per-cable load-cell scale errors with the equilibrium rows (off:
      they need tensions spread over the holds; a common scale is the platform's mass).
    * ``segment_changes``: "estimate" (unknowns with the measured dl_i as prior) or "exact".
    * ``noise``: "estimate" (variance components from the residuals) or "fixed".
    * ``length_references``: {cable index (0-based): (length [m], sd [m])}: tape measures of the
      lengths at the first reading (priors on l0).
    * ``exclude``: channel names whose rows are not used (``dsigma_2``, ``roll``, ``tau_1``, ...).
    * ``auto_exclude``: re-estimate without a channel the consistency check finds clearly faulty.
    * ``blocks``: (N,) labels of independent blocks for the jackknife (None: segments when there
      are enough, else time blocks).
    * ``time_budget``: [s] the calibration stops (not converged) after it.
    * ``holds``: static holds from the "segments" as given, "find" (cut a continuous log
      into holds by stationarity), "auto" (the segments if they are holds, else cut when
      the log looks like a hold experiment) or "off" (free motion);
      :mod:`.hold_finder`.
    """

    compliance: bool | None = None
    length_scale: bool = False
    swivel_offsets: bool = False
    geometry: tuple[str, ...] = ()
    geometry_sd: float = GEOMETRY_PRIOR_SD
    statics: bool | None = None
    tension_offsets: bool | None = None
    tension_scales: bool = False
    segment_changes: str = "estimate"
    noise: str = "estimate"
    length_references: dict = field(default_factory=dict)
    exclude: tuple[str, ...] = ()
    auto_exclude: bool = True
    blocks: np.ndarray | None = None
    time_budget: float = 300.0
    max_iterations: int = 100
    holds: str = "auto"

    def __post_init__(self) -> None:
        bad = sorted(set(self.geometry) - set(GEOMETRY))
        if bad:
            raise ConfigurationError(f"geometry: unknown {bad}; use a subset of {GEOMETRY}")
        if self.segment_changes not in ("estimate", "exact"):
            raise ConfigurationError("segment_changes must be 'estimate' or 'exact'")
        if self.holds not in HOLD_MODES:
            raise ConfigurationError(f"holds must be one of {HOLD_MODES}, not {self.holds!r}")
        if self.noise not in ("estimate", "fixed"):
            raise ConfigurationError("noise must be 'estimate' or 'fixed'")
        if not (isinstance(self.max_iterations, (int, np.integer)) and self.max_iterations >= 1):
            raise ConfigurationError(
                f"max_iterations must be an integer >= 1, got {self.max_iterations!r}"
            )
        if not (self.time_budget > 0):
            raise ConfigurationError(f"time_budget must be positive [s], got {self.time_budget!r}")
        for k, ref in self.length_references.items():
            if not (isinstance(ref, tuple) and len(ref) == 2 and ref[0] > 0 and ref[1] > 0):
                raise ConfigurationError(
                    f"length_references[{k}]: expected (length [m], sd [m]) > 0, got {ref!r}"
                )


_REFERENCE = re.compile(r"^\s*(\d+)\s*=\s*([^±+]+?)\s*(?:±|\+-|\+/-)\s*(.+?)\s*$")


def parse_length_reference(text: str, n_cables: int) -> tuple[int, tuple[float, float]]:
    """``CABLE=VALUE±SD`` (cable 1..n; values with units allowed, default m), e.g.
    ``1=1.8985±0.001`` or ``2=1875 mm+-1 mm``, as (index, (length, sd)) in SI."""
    m = _REFERENCE.match(text)
    where = f"--length-reference {text!r}"
    if not m:
        raise ConfigurationError(f"{where}: expected CABLE=VALUE±SD, e.g. 1=1.8985±0.001")
    cable = int(m.group(1))
    if not 1 <= cable <= n_cables:
        raise ConfigurationError(f"{where}: cable must be 1..{n_cables}, got {cable}")
    value, sd = quantity(_unit(m.group(2)), where), quantity(_unit(m.group(3)), where)
    if not (value > 0 and sd > 0):
        raise ConfigurationError(f"{where}: the length and its sd must be positive")
    return cable - 1, (value, sd)


def _unit(text: str) -> str:
    text = text.strip()
    return text if re.search(r"[A-Za-z]", text) else text + " m"


def _prior(mean: ArrayLike, sd: ArrayLike, size: int) -> tuple[np.ndarray, np.ndarray]:
    return (np.broadcast_to(np.asarray(mean, float), (size,)).copy(),
            np.broadcast_to(np.asarray(sd, float), (size,)).copy())  # fmt: skip


def mount_size(data: CalibrationData, sensors: SensorModel) -> int:
    return 0 if data.roll_pitch is None else int(sensors.estimate_mount)


def estimates_lag(data: CalibrationData, sensors: SensorModel) -> bool:
    return data.roll_pitch is not None and bool(sensors.estimate_lag)


def make_layout(robot: Robot, data: CalibrationData, sensors: SensorModel,
                opts: CalibrationOptions) -> GlobalLayout:  # fmt: skip
    """The estimated globals for ``data`` (module docstring of :mod:`.layout`)."""
    n = data.n_cables
    cables = tuple(str(i + 1) for i in range(n))
    blocks = [Block("l0", n, _l0_prior(opts, n), cables)]
    if data.swivel_kind == "incremental":
        blocks.append(Block("sigma0", n, None, cables))
    elif opts.swivel_offsets:
        blocks.append(Block("sigma0", n, _prior(0.0, SWIVEL_BIAS_PRIOR_SD, n), cables))
    k = mount_size(data, sensors)
    if k:
        blocks.append(Block("mount", k, _prior(0.0, sensors.mount_prior_sd, k),
                            ("roll", "pitch", "yaw")[:k]))  # fmt: skip
    if estimates_lag(data, sensors):
        blocks.append(Block("lag", 1, _prior(0.0, sensors.lag_prior_sd, 1)))
    if data.yaw is not None and sensors.estimate_yaw_offset:
        blocks.append(Block("yaw_offset", 1, _prior(0.0, YAW_OFFSET_PRIOR_SD, 1)))
    compliance = opts.compliance if opts.compliance is not None else data.tensions is not None
    if compliance and data.tensions is not None:
        blocks.append(Block("compliance", n, _prior(0.0, COMPLIANCE_PRIOR_SD, n), cables))
    if opts.length_scale:
        blocks.append(Block("length_scale", n, _prior(0.0, SCALE_PRIOR_SD, n), cables))
    for name in GEOMETRY:
        if name in opts.geometry:
            labels = tuple(f"{i + 1}{c}" for i in range(n) for c in "xyz")
            blocks.append(Block(name, 3 * n, _prior(0.0, opts.geometry_sd, 3 * n), labels))
    if opts.statics:
        blocks.append(Block("cog", 3, _prior(0.0, COG_PRIOR_SD, 3), ("x", "y", "z")))
        if opts.tension_offsets is not False:
            blocks.append(Block("tension_offsets", n, _prior(0.0, TENSION_OFFSET_PRIOR_SD, n),
                                cables))  # fmt: skip
        if opts.tension_scales:
            blocks.append(Block("tension_scales", n, _prior(0.0, TENSION_SCALE_PRIOR_SD, n),
                                cables))  # fmt: skip
    local = (data.length_source == "dl" and data.n_segments > 1
             and opts.segment_changes == "estimate")  # fmt: skip
    local_prior = None
    if local:
        ch = [sensors.channel("length_changes", f"dl_{i + 1}") for i in range(n)]
        sd = np.array([c.sd for c in ch])
        free = [int(x.split("_")[1]) - 1 for x in opts.exclude if x.startswith("dl_")]
        sd = np.broadcast_to(sd, (data.n_segments - 1, n)).copy()
        sd[:, free] = np.inf  # an excluded winch encoder: the changes are free
        local_prior = (data.segment_dl[1:], sd)
    return GlobalLayout(tuple(blocks), n, data.n_segments, local, local_prior)


def _l0_prior(opts: CalibrationOptions, n: int) -> tuple[np.ndarray, np.ndarray] | None:
    if not opts.length_references:
        return None
    mean, sd = np.zeros(n), np.full(n, np.inf)
    for k, (value, s) in opts.length_references.items():
        if not 0 <= int(k) < n:
            raise ConfigurationError(f"length_references: cable index {k} not in 0..{n - 1}")
        mean[int(k)], sd[int(k)] = value, s
    return mean, sd


def start_sd(data: CalibrationData, sensors: SensorModel) -> tuple[np.ndarray, np.ndarray,
                                                                  np.ndarray]:  # fmt: skip
    """(sd (m,), floor (m,), estimate (m,) bool) of every row type from the sensor model."""
    groups = data.rows.groups()
    sd, floor, est = [], [], []
    for name, group in zip(data.names, groups):
        if group == "equilibrium":
            ch = sensors.equilibrium
            scale = 1.0 if name.startswith("force") else sensors.moment_arm
        else:
            ch, scale = sensors.channel(group, name), 1.0
        sd.append(ch.sd * scale)
        floor.append(ch.floor * scale)
        est.append(ch.estimate)
    return np.array(sd), np.array(floor), np.array(est, dtype=bool)
