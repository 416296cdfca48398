"""Ground truth of a simulated experiment (JSON), kept apart from the measurement log.

It holds what an estimator must find and what it is scored against: the true pose of every
sample, the locked cable lengths of every segment (``initial_lengths`` = segment 0, the
thesis's ``l^0``), the true swivel angles at the first sample (the offset ``sigma^0`` of
incremental encoders, Eq. 3.1) and the equilibrium pose of every swing centre. Units: SI
(m, rad, N, s). Format: docs/log_format.md.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import LogFormatError
from cdpr_pin.outputs import write_text

FORMAT = "cdpr_pin.ground_truth/1"
ARRAYS = {
    "t": 1,
    "segment": 1,
    "zeta": 2,
    "segment_lengths": 2,
    "swivel_0": 1,
    "centres": 2,
    "tensions": 2,
}


@dataclass(frozen=True)
class GroundTruth:
    """True values of an experiment; one row per sample for ``t, segment, zeta, tensions``."""

    t: np.ndarray  # (N,) [s]
    segment: np.ndarray  # (N,) int
    zeta: np.ndarray  # (N, 6) true poses [m, rad] in `orientation`
    segment_lengths: np.ndarray  # (K, n) locked lengths per segment [m]
    swivel_0: np.ndarray  # (n,) true swivel angles at the first sample [rad]
    centres: np.ndarray  # (K, 6) equilibrium pose of each swing centre
    tensions: np.ndarray  # (N, n) [N]
    orientation: str = "rpy"
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        n_rows = len(self.t)
        for name in ("segment", "zeta", "tensions"):
            if len(getattr(self, name)) != n_rows:
                raise LogFormatError(f"ground truth: {name} has {len(getattr(self, name))} rows")
        if len(self.segment) and self.segment.max() >= len(self.segment_lengths):
            raise LogFormatError("ground truth: segment index beyond segment_lengths")
        if len(self.centres) != len(self.segment_lengths):
            raise LogFormatError("ground truth: one centre per segment expected")

    @property
    def initial_lengths(self) -> np.ndarray:
        """``l^0``: the cable lengths of segment 0 [m]."""
        return self.segment_lengths[0]

    @property
    def length_changes(self) -> np.ndarray:
        """True ``L_k - L_0`` (K, n) [m]."""
        return self.segment_lengths - self.segment_lengths[0]


def _floats(value: Any, name: str) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise LogFormatError(f"{name}: expected numbers, got {value!r:.80}") from None


def score_initial_lengths(truth: GroundTruth, estimate: ArrayLike) -> dict:
    """Errors of an estimate of ``l^0`` (n,) [m], as in the thesis's Figs. 3.2-3.18:
    ``error`` = estimate - true [m], ``percent`` = 100 error / true, and their max moduli."""
    estimate = _floats(estimate, "estimate")
    if estimate.shape != truth.initial_lengths.shape:
        raise LogFormatError(f"estimate: expected shape {truth.initial_lengths.shape}")
    error = estimate - truth.initial_lengths
    percent = 100.0 * error / truth.initial_lengths
    return {
        "error": error,
        "percent": percent,
        "max_abs_error": float(np.abs(error).max()),
        "max_abs_percent": float(np.abs(percent).max()),
    }


def score_poses(truth: GroundTruth, zeta: ArrayLike, rows: NDArray[np.intp] | None = None) -> dict:
    """Position error norms [m] and rotation angles of ``R_true^T R_est`` [rad] per sample.

    ``zeta`` (M, 6) estimated poses of the samples ``rows`` (default: all), in the truth's
    orientation parametrization.
    """
    from cdpr_pin.kinematics.orientation import get

    zeta = _floats(zeta, "zeta")
    if zeta.size % 6:
        raise LogFormatError(f"zeta: expected poses of 6 values, got shape {zeta.shape}")
    zeta = zeta.reshape(-1, 6)
    true = truth.zeta if rows is None else truth.zeta[rows]
    if true.shape != zeta.shape:
        raise LogFormatError(f"zeta: expected shape {true.shape}, got {zeta.shape}")
    par = get(truth.orientation)
    R_err = np.swapaxes(par.matrix(true[:, 3:]), 1, 2) @ par.matrix(zeta[:, 3:])
    cos = np.clip((np.trace(R_err, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    position = np.linalg.norm(zeta[:, :3] - true[:, :3], axis=1)
    angle = np.arccos(cos)
    return {
        "position": position,
        "angle": angle,
        "max_position": float(position.max()),
        "max_angle": float(angle.max()),
    }


def write_truth(path: str | Path, truth: GroundTruth) -> None:
    """Write ``truth`` as JSON (full float precision)."""
    payload = {"format": FORMAT, "orientation": truth.orientation, "metadata": truth.metadata}
    for name in ARRAYS:
        payload[name] = np.asarray(getattr(truth, name)).tolist()
    payload["initial_lengths"] = truth.initial_lengths.tolist()  # l^0, for readers
    write_text(path, json.dumps(payload, indent=1))


def read_truth(path: str | Path) -> GroundTruth:
    """Read a ground-truth JSON written by :func:`write_truth`."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:  # ValueError: JSON syntax or not UTF-8
        raise LogFormatError(f"cannot read ground truth {path}: {exc}") from exc
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise LogFormatError(f"{path}: not a ground-truth file (format {FORMAT!r} expected)")
    missing = sorted(set(ARRAYS) - set(data))
    if missing:
        raise LogFormatError(f"{path}: missing {missing}")
    arrays = {}
    for name, ndim in ARRAYS.items():
        try:
            arr = np.asarray(data[name], dtype=int if name == "segment" else float)
        except (TypeError, ValueError):
            raise LogFormatError(f"{path}: {name} must hold numbers") from None
        if arr.ndim != ndim and arr.size:
            raise LogFormatError(f"{path}: {name} must have {ndim} dimensions")
        if not np.all(np.isfinite(arr)):
            raise LogFormatError(f"{path}: {name} has NaN or inf")
        arrays[name] = arr
    return GroundTruth(
        orientation=str(data.get("orientation", "rpy")),
        metadata=dict(data.get("metadata", {})),
        **arrays,
    )
