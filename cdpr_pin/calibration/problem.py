"""Unknown-vector layout and measurement bookkeeping of the self-calibration problem.

The unknown vector is ``X = [zeta_1 .. zeta_lambda (pose block per sample), globals]``
(thesis Eqs. 3.12, 3.20, 3.37). The pose block of a sample holds all six coordinates, or
only the controlled ones ``zeta_c = (x, y, z, yaw)`` when roll and pitch are taken from the
inclinometers as known data (Sec. 3.3, Eq. 3.24). The globals are, in order: the initial
swivel offsets ``sigma^0`` (n, incremental encoders only, Eq. 3.1), the initial lengths
``l^0`` (n, Eq. 3.2) and, in the improved formulation, the true length changes of segments
1..S-1 (n each), which the measured ``dl`` only constrains through a prior.

Every residual row depends on one pose block (or, for the velocity equations G_k, on the
N + 1 blocks of its finite-difference stencil) and on a few globals: the Jacobian is sparse
(block-arrow), see :mod:`cdpr_pin.calibration.residuals`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from cdpr_pin.calibration.finite_differences import backward_coefficients
from cdpr_pin.exceptions import ConfigurationError, LogFormatError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from cdpr_pin.experiments.logs import MeasurementLog
    from cdpr_pin.experiments.sensors import SensorSuite
    from cdpr_pin.model.robot import Robot

SQRT3 = np.sqrt(3.0)


@dataclass(frozen=True)
class NoiseModel:
    """Sensor noise of the thesis (Sec. 3.1.2, 3.3.2): uniform amplitudes, Gaussian sd.

    ``swivel_amplitude`` [rad] and ``length_change_amplitude`` [m] are the half-widths e of
    uniform errors in [-e, e] (standard deviation e / sqrt(3)); ``inclinometer_sd`` [rad] is
    a Gaussian standard deviation; ``length_model_sd`` [m] is the tolerance of the
    constant-length model within a segment (inextensible cables, locked winches).
    """

    swivel_amplitude: float = np.radians(0.5)
    length_change_amplitude: float = 4e-3
    inclinometer_sd: float = np.radians(0.2)
    length_model_sd: float = 1e-5

    @classmethod
    def from_suite(cls, suite: SensorSuite) -> NoiseModel:
        """The noise of simulated sensors (an :class:`~cdpr_pin.experiments.sensors.
        SensorSuite`; thesis values where the suite has none): what a simulation knows of its
        sensors, as a data sheet would."""
        default = cls()
        return cls(
            swivel_amplitude=suite.swivel_error or default.swivel_amplitude,
            length_change_amplitude=suite.length_error or default.length_change_amplitude,
            inclinometer_sd=suite.inclinometer_sd or default.inclinometer_sd,
        )

    @property
    def swivel_sd(self) -> float:
        return self.swivel_amplitude / SQRT3

    @property
    def length_change_sd(self) -> float:
        return self.length_change_amplitude / SQRT3


@dataclass(frozen=True)
class Formulation:
    """What is unknown and which residual blocks are used.

    swivel : "incremental" (sigma^0 unknown, Eq. 3.1) or "absolute" (Eq. 3.13).
    fixed_roll_pitch : roll and pitch are data from the inclinometers, not unknowns
        (thesis Sec. 3.3); pose blocks then hold the controlled coordinates only.
    inclinometer_residuals : roll/pitch are unknowns with a measurement residual (improved).
    length_changes : "exact" (measured dl used as true, thesis) or "prior" (improved).
    velocity_equations : add G_k (Eqs. 3.8, 3.15, 3.33).
    length_sd : weight of the length equations l(zeta_k) - l^0 - dl = 0 [m].
    """

    swivel: str = "incremental"
    fixed_roll_pitch: bool = False
    inclinometer_residuals: bool = False
    length_changes: str = "exact"
    velocity_equations: bool = True
    order: int = 7
    noise: NoiseModel = field(default_factory=NoiseModel)
    length_sd: float | None = None  # default: noise.length_model_sd
    velocity_sd: float | None = None  # [m/s]; default from length_sd and the stencil

    def with_options(self, **kwargs: Any) -> Formulation:
        return replace(self, **kwargs)


@dataclass
class Layout:
    """Index bookkeeping of X for one log (sizes in the docstring of this module)."""

    n_samples: int
    n_cables: int
    n_segments: int
    pose_cols: tuple[int, ...]  # which zeta coordinates are unknown (6 or 4 of them)
    has_sigma0: bool
    has_deltas: bool

    @property
    def m(self) -> int:
        return len(self.pose_cols)

    @property
    def n_pose_unknowns(self) -> int:
        return self.n_samples * self.m

    @property
    def sigma0_slice(self) -> slice:
        start = self.n_pose_unknowns
        return slice(start, start + (self.n_cables if self.has_sigma0 else 0))

    @property
    def l0_slice(self) -> slice:
        start = self.sigma0_slice.stop
        return slice(start, start + self.n_cables)

    @property
    def delta_slice(self) -> slice:
        start = self.l0_slice.stop
        count = self.n_cables * (self.n_segments - 1) if self.has_deltas else 0
        return slice(start, start + count)

    @property
    def n_globals(self) -> int:
        return self.delta_slice.stop - self.n_pose_unknowns

    @property
    def size(self) -> int:
        return self.delta_slice.stop

    def pose_index(self) -> np.ndarray:
        """(N, m) column of each pose unknown in X."""
        return np.arange(self.n_pose_unknowns).reshape(self.n_samples, self.m)


@dataclass
class Data:
    """Measurements of a log, checked against the robot and the formulation."""

    dt: float
    segment_index: np.ndarray  # (N,) 0..S-1, in order of first appearance
    swivel: np.ndarray  # (N, n) absolute angles or increments since row 0 [rad]
    segment_dl: np.ndarray  # (S, n) measured length change of each segment [m]
    roll_pitch: np.ndarray | None  # (N, 2) [rad]
    stencils: np.ndarray  # (K, N+1) sample indices k, k-1, ..., k-N of every G_k row
    coefficients: np.ndarray  # (N+1,) c_0..c_N / h [1/s] (Eq. A.9)


def check_log(robot: Robot, log: MeasurementLog, formulation: Formulation) -> Data:
    """Validate ``log`` for ``formulation`` and extract the arrays (clear errors)."""
    n = robot.n_cables
    if formulation.swivel == "incremental":
        swivel = log.swivel_increments
        if swivel is None:
            if log.swivel is None:
                raise LogFormatError("the log has no swivel columns")
            swivel = log.swivel - log.swivel[0]  # absolute encoders give increments too
    elif formulation.swivel == "absolute":
        swivel = log.swivel
        if swivel is None:
            raise LogFormatError("absolute-swivel calibration needs sigma_i columns")
    else:
        raise ConfigurationError(
            f"swivel must be 'incremental' or 'absolute', not {formulation.swivel!r}"
        )
    swivel = np.asarray(swivel, dtype=float)
    if swivel.shape[1] != n:
        raise LogFormatError(f"the log has {swivel.shape[1]} cables, the robot {n}")
    needs_rp = formulation.fixed_roll_pitch or formulation.inclinometer_residuals
    if needs_rp and log.roll_pitch is None:
        raise LogFormatError("this formulation needs the roll and pitch (inclinometer) columns")
    if needs_rp and robot.orientation.name != "rpy":
        raise ConfigurationError("inclinometer formulations need the robot in 'rpy' orientation")
    ids = list(dict.fromkeys(log.segment.tolist()))
    seg = np.array([ids.index(s) for s in log.segment.tolist()], dtype=int)
    if len(ids) > 1 and log.length_changes is None:
        raise LogFormatError("a log with several segments needs the dl_i columns")
    dl = log.segment_length_changes() if log.length_changes is not None else np.zeros((1, n))
    if dl.shape[1] != n:
        raise LogFormatError(f"dl columns: {dl.shape[1]} cables, the robot has {n}")
    if log.n_samples < 2:
        raise LogFormatError("calibration needs at least two samples")
    same = seg[1:] == seg[:-1]
    steps = np.diff(log.t)[same]
    if not len(steps):
        raise LogFormatError("every segment has a single sample: no swing to calibrate from")
    dt = float(np.median(steps))
    if np.ptp(steps) > 1e-6 * dt + 1e-9:
        raise LogFormatError("backward differences need uniformly sampled segments")
    order = formulation.order
    stencils = (
        _stencils(seg, order) if formulation.velocity_equations else np.zeros((0, order + 1), int)
    )
    return Data(dt, seg, swivel, dl, log.roll_pitch, stencils, backward_coefficients(order) / dt)


def _stencils(segment_index: np.ndarray, order: int) -> np.ndarray:
    """Rows k, k-1, .., k-N for every k whose N predecessors are in the same segment."""
    k = np.arange(order, len(segment_index))
    same = segment_index[k] == segment_index[k - order]
    k = k[same]
    return k[:, None] - np.arange(order + 1)[None, :]


def make_layout(robot: Robot, data: Data, formulation: Formulation) -> Layout:
    pose_cols = robot.controlled if formulation.fixed_roll_pitch else tuple(range(6))
    if formulation.fixed_roll_pitch and set(robot.free) != {3, 4}:
        raise ConfigurationError("fixed roll/pitch needs the free coordinates (roll, pitch)")
    if formulation.length_changes not in ("exact", "prior"):
        raise ConfigurationError("length_changes must be 'exact' or 'prior'")
    return Layout(
        n_samples=len(data.segment_index),
        n_cables=robot.n_cables,
        n_segments=len(data.segment_dl),
        pose_cols=tuple(pose_cols),
        has_sigma0=formulation.swivel == "incremental",
        has_deltas=formulation.length_changes == "prior",
    )


@dataclass
class Unknowns:
    """X split into its parts (poses always complete (N, 6))."""

    poses: np.ndarray
    sigma0: np.ndarray | None
    l0: np.ndarray
    segment_changes: np.ndarray  # (S, n), row 0 = 0


def unpack(x: np.ndarray, layout: Layout, data: Data) -> Unknowns:
    """Split X; fixed roll/pitch are filled in from the inclinometer data."""
    poses = np.empty((layout.n_samples, 6))
    poses[:, list(layout.pose_cols)] = x[: layout.n_pose_unknowns].reshape(layout.n_samples, -1)
    if layout.m < 6:
        poses[:, 3:5] = data.roll_pitch
    sigma0 = x[layout.sigma0_slice] if layout.has_sigma0 else None
    if layout.has_deltas:
        changes = np.vstack(
            [np.zeros(layout.n_cables), x[layout.delta_slice].reshape(-1, layout.n_cables)]
        )
    else:
        changes = data.segment_dl
    return Unknowns(poses, sigma0, x[layout.l0_slice], changes)


def pack(layout: Layout, poses: ArrayLike, l0: ArrayLike, sigma0: ArrayLike | None = None,
         segment_changes: ArrayLike | None = None) -> np.ndarray:  # fmt: skip
    """Build X from its parts (inverse of :func:`unpack`)."""
    x = np.empty(layout.size)
    x[: layout.n_pose_unknowns] = np.asarray(poses)[:, list(layout.pose_cols)].ravel()
    if layout.has_sigma0:
        x[layout.sigma0_slice] = sigma0
    x[layout.l0_slice] = l0
    if layout.has_deltas:
        x[layout.delta_slice] = np.asarray(segment_changes)[1:].ravel()
    return x
