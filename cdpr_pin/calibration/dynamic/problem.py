"""Options, data and unknown layout of the dynamic self-calibration (``ml_dynamic``).

Unknowns (SI units):

* per swing k (a *block*): the chart coordinates of its free initial state ``u`` (f,) and
  ``u_dot`` (f,), f = 6 - n (:mod:`.chart`), and, with ``length_changes="prior"``, the true
  length change ``delta_k`` (n,) of segments k >= 1 (prior: the winch-encoder reading);
* globals: ``l0`` (n,); the swivel offsets ``sigma0`` (n,) with incremental encoders; the
  COG (3,), the log-Cholesky inertia parameters (6,) (:mod:`.body`) and the Rayleigh
  damping ``beta`` [1/s], each switchable (``estimate``).

Locked lengths of swing k: ``L_k = l0 + delta_k`` (``delta_0 = 0``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.dynamic.sensors import INCLINOMETERS, SWIVELS
from cdpr_pin.exceptions import ConfigurationError, LogFormatError

if TYPE_CHECKING:
    from collections.abc import Sequence

    from cdpr_pin.experiments.logs import MeasurementLog

ESTIMABLE = ("cog", "inertia", "damping")


@dataclass(frozen=True)
class DynamicOptions:
    """What is measured and how the motion is fitted (defaults: the measured study).

    Attributes
    ----------
    swivel : "absolute", "incremental", "none" (channels unused), or None
        None: absolute if the log has ``sigma_i`` columns, else incremental.
    inclinometer : "ideal", "accelerometer", "none", or None
        None: "ideal" if the log has roll and pitch, else "none".
    inclinometer_position : (3,) [m] in P, or None
        Position of the accelerometer-type inclinometer (default the nominal COG).
    length_changes : "prior" or "exact"
        "prior": ``delta_k`` unknown, prior from the winch encoders.
    cog_prior_sd : [m] or None
        Gaussian prior about the nominal COG.
    inertia_prior_sd : relative, or None
        Gaussian prior on the second moments of the mass about the nominal ones. The weak
        default (50 %) keeps weakly excited directions (e.g. I_zz with little yaw) near the
        nominal value; it biases the estimate by design, so noise-free recovery tests
        switch it off.
    damping_prior : (value, sd) [1/s], or None
        Gaussian prior on the damping.
    substeps : int
        RK4 steps per sample (1 at 100 Hz: omega h ~ 0.15 for 2-2.5 Hz swings; l0 moves
        by 5e-5 mm from 1 to 2).
    baumgarte : [1/s]
        Constraint stabilization rate.
    windows : durations [s] or None
        The time-window continuation (None = whole swings); the first window is fitted
        with the mass properties held.
    max_iterations : int
        Levenberg-Marquardt iteration limit of the last window.
    cost_tolerance : chi-square / 2 units
        Converged when a step lowers the cost by less than this (0: to round-off).
    start : "kinematic" or "guess"
        "kinematic": the kinematic method's result; "guess": poses from the guessed
        lengths and the inclinometer, no kinematic calibration (e.g. for logs on which the
        kinematic calibration is ill-posed).
    modes : bool
        Fit swing frequencies and decay per segment (``validation.segment_modes``).
    """

    swivel: str | None = None
    inclinometer: str | None = None
    inclinometer_position: tuple | None = None
    length_changes: str = "prior"
    cog_prior_sd: float | None = None
    inertia_prior_sd: float | None = 0.5
    damping_prior: tuple | None = None
    substeps: int = 1
    baumgarte: float = 20.0
    windows: tuple = (0.5, 1.0, None)
    max_iterations: int = 30
    cost_tolerance: float = 1e-3
    start: str = "kinematic"
    modes: bool = True

    def __post_init__(self) -> None:
        for name, allowed in (
            ("swivel", SWIVELS),
            ("inclinometer", INCLINOMETERS),
            ("length_changes", ("prior", "exact")),
            ("start", ("kinematic", "guess")),
        ):
            value = getattr(self, name)
            if value not in allowed and not (value is None and name in ("swivel", "inclinometer")):
                raise ConfigurationError(f"DynamicOptions.{name}: one of {allowed}, got {value!r}")
        for name in ("cog_prior_sd", "inertia_prior_sd"):
            value = getattr(self, name)
            if value is not None and not (np.isfinite(value) and value > 0):
                raise ConfigurationError(f"DynamicOptions.{name}: > 0 or None, got {value!r}")
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise ConfigurationError(f"DynamicOptions.substeps: integer >= 1, got {self.substeps}")
        if not self.windows or any(w is not None and not w > 0 for w in self.windows):
            raise ConfigurationError(
                f"DynamicOptions.windows: durations > 0 [s] or None, got {self.windows}"
            )

    def resolved(self, log: MeasurementLog) -> DynamicOptions:
        """The options with ``swivel`` and ``inclinometer`` chosen from the log's columns."""
        from dataclasses import replace

        swivel, incl = self.swivel, self.inclinometer
        if swivel is None:
            swivel = "absolute" if log.swivel is not None else "incremental"
        if incl is None:
            incl = "ideal" if log.roll_pitch is not None else "none"
        if swivel == "none" and incl == "none":
            raise ConfigurationError("dynamic calibration needs swivel or inclinometer channels")
        return replace(self, swivel=swivel, inclinometer=incl)


@dataclass(frozen=True)
class SwingData:
    """Measurements of the swings (segments) of a log, padded to the longest (K, S_max, .)."""

    t0: np.ndarray  # (K,) time of the first sample of each swing [s]
    dt: float  # sample period [s]
    n_samples: np.ndarray  # (K,) samples per swing
    rows: tuple  # per swing, its log rows
    swivel: np.ndarray | None  # (K, S, n) absolute angles or increments since log row 0
    roll_pitch: np.ndarray | None  # (K, S, 2)
    dl: np.ndarray  # (K, n) measured length change of each swing w.r.t. swing 0 [m]

    @property
    def n_swings(self) -> int:
        return len(self.t0)

    @property
    def s_max(self) -> int:
        return int(self.n_samples.max())

    def mask(self, n_use: int) -> np.ndarray:
        """(K, n_use) True where a sample exists (within the first ``n_use`` of a swing)."""
        return np.arange(n_use)[None, :] < self.n_samples[:, None]


def _pad(log: MeasurementLog, values: np.ndarray, width: int) -> np.ndarray:
    segments = log.segments
    out = np.zeros((len(segments), max(len(r) for r in segments), width))
    for k, rows in enumerate(segments):
        out[k, : len(rows)] = values[rows]
    return out


def swing_data(log: MeasurementLog, options: DynamicOptions, n_cables: int) -> SwingData:
    """Split a :class:`~cdpr_pin.experiments.logs.MeasurementLog` into its swings and check
    that it has what the (resolved) options need (:class:`LogFormatError` otherwise)."""
    segments = log.segments
    swivel = None
    if options.swivel == "absolute":
        if log.swivel is None:
            raise LogFormatError("absolute swivel residuals need sigma_i columns in the log")
        swivel = _pad(log, log.swivel, n_cables)
    elif options.swivel == "incremental":
        inc = log.swivel_increments
        if inc is None and log.swivel is not None:
            inc = log.swivel - log.swivel[0]  # absolute encoders give increments too
        if inc is None:
            raise LogFormatError("incremental swivel residuals need dsigma_i (or sigma_i) columns")
        swivel = _pad(log, inc, n_cables)
    if options.inclinometer != "none" and log.roll_pitch is None:
        raise LogFormatError("inclinometer residuals need roll and pitch columns in the log")
    if min(len(r) for r in segments) < 3:
        raise LogFormatError("every swing (segment) needs at least 3 samples")
    steps = np.concatenate([np.diff(log.t[rows]) for rows in segments])
    dt = float(np.median(steps))
    if np.ptp(steps) > 1e-6 * dt + 1e-9:
        raise LogFormatError("the dynamic calibration needs uniformly sampled swings")
    if log.length_changes is not None:  # relative to the log's first swing (subsets too)
        dl = np.array([log.length_changes[rows[0]] for rows in segments])
        dl = dl - dl[0]
    elif len(segments) == 1:
        dl = np.zeros((1, n_cables))
    else:
        raise LogFormatError("a log with several swings needs the dl_i columns")
    return SwingData(
        t0=np.array([log.t[rows[0]] for rows in segments]),
        dt=dt,
        n_samples=np.array([len(rows) for rows in segments]),
        rows=tuple(segments),
        swivel=swivel,
        roll_pitch=None if options.inclinometer == "none" else _pad(log, log.roll_pitch, 2),
        dl=dl,
    )


@dataclass(frozen=True)
class Layout:
    """Sizes and offsets of the block and global unknowns (module docstring)."""

    n_cables: int
    n_swings: int
    has_sigma0: bool
    has_deltas: bool
    estimate: tuple  # subset of ESTIMABLE

    @property
    def n_free(self) -> int:
        return 6 - self.n_cables

    @property
    def block_size(self) -> int:
        """Unknowns per swing (swing 0 does not use its delta columns)."""
        return 2 * self.n_free + (self.n_cables if self.has_deltas and self.n_swings > 1 else 0)

    def global_slices(self) -> dict:
        """{name: slice} of the globals l0, sigma0, cog, inertia, damping that are unknown."""
        n, out, i = self.n_cables, {}, 0
        for name, size, on in (
            ("l0", n, True),
            ("sigma0", n, self.has_sigma0),
            ("cog", 3, "cog" in self.estimate),
            ("inertia", 6, "inertia" in self.estimate),
            ("damping", 1, "damping" in self.estimate),
        ):
            if on:
                out[name] = slice(i, i + size)
                i += size
        return out

    @property
    def n_globals(self) -> int:
        return max(s.stop for s in self.global_slices().values())

    @property
    def n_unknowns(self) -> int:
        deltas = self.n_cables * (self.n_swings - 1) if self.has_deltas else 0
        return self.n_swings * 2 * self.n_free + deltas + self.n_globals


def make_layout(
    options: DynamicOptions, estimate: Sequence[str], n_cables: int, n_swings: int
) -> Layout:
    """The layout of a log with ``n_swings`` swings; ``estimate`` a subset of ESTIMABLE."""
    estimate = tuple(estimate)
    unknown = sorted(set(estimate) - set(ESTIMABLE))
    if unknown:
        raise ConfigurationError(f"estimate: unknown {unknown}; choose from {ESTIMABLE}")
    if n_cables >= 6:
        raise ConfigurationError("dynamic calibration needs an under-actuated robot (n < 6)")
    return Layout(
        n_cables=n_cables,
        n_swings=n_swings,
        has_sigma0=options.swivel == "incremental",
        has_deltas=options.length_changes == "prior",
        estimate=tuple(e for e in ESTIMABLE if e in estimate),
    )
