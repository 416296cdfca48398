"""Sensitivity and accuracy maps over a set of poses (thesis Sec. 4.2.2, Figs. 4.1-4.5).

The poses are those of the static workspace (``cdpr_pin.statics.static_workspace``: the
equilibrium roll and pitch of each point matter, as in the thesis) or any explicit (N, 6)
array. Everything is vectorized over the poses: closed-form Jacobians
(``robot.kinematics_batch``), batched inverses (or pseudo-inverses) and a batched
``norm_inf_2``. Any split of unknown and measured coordinates
(:mod:`cdpr_pin.sensitivity.linearization`): e.g. lengths alone on n >= 6 cables (the poses of
a wrench-feasible workspace, or any array), or lengths with an IMU on 3 cables.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.model.robot import as_pose
from cdpr_pin.sensitivity.bounds import accuracy
from cdpr_pin.sensitivity.kinematic_indices import INDEX_NAMES, UNITS, from_linearization
from cdpr_pin.sensitivity.linearization import (
    TILT_RPY,
    check_measured,
    check_robot,
    linearization_batch,
)

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.reporting import ProgressCallback
    from cdpr_pin.statics.workspace import Workspace
    from cdpr_pin.statics.wrench_workspace import WrenchWorkspace


#: Poses per vectorized chunk (bounds the memory of the (chunk, 3, 2^3) norm products).
CHUNK = 4096
FIELDS = (*INDEX_NAMES, "position_error", "yaw_error", "condition")


@dataclass(frozen=True)
class SensitivityMap:
    """Indices and accuracy bounds at M poses (arrays (M,), SI units, NaN where singular).

    ``zeta`` are the poses (robot parametrization), ``zeta_rpy`` the same in RPY;
    ``position_error``/``yaw_error`` are Eqs. 4.46-4.47 (4.61-4.62) for
    ``measurement_bound`` and ``tilt_bound``; the index names are those of the thesis's split
    (:class:`~cdpr_pin.sensitivity.kinematic_indices.SensitivityIndices`).
    """

    measured: str
    zeta: np.ndarray
    zeta_rpy: np.ndarray
    position: np.ndarray
    yaw: np.ndarray
    position_tilt: np.ndarray
    yaw_tilt: np.ndarray
    condition: np.ndarray
    singular: np.ndarray
    measurement_bound: float
    tilt_bound: float
    position_error: np.ndarray
    yaw_error: np.ndarray
    stable: np.ndarray | None = None
    units: dict = field(default_factory=dict)
    measured_angles: tuple[int, ...] = TILT_RPY  # RPY indices of the measured angles

    def __len__(self) -> int:
        return len(self.zeta)

    @property
    def points(self) -> np.ndarray:
        """Positions p (M, 3) [m]."""
        return self.zeta[:, :3]

    def values(self, name: str) -> np.ndarray:
        if name not in FIELDS:
            raise ConfigurationError(f"unknown map field {name!r}; have {FIELDS}")
        return getattr(self, name)

    def ranges(self) -> dict[str, tuple[float, float]]:
        """(min, max) of every index and bound over the regular points, SI units."""
        ok = ~self.singular
        if not np.any(ok):
            return {name: (np.nan, np.nan) for name in FIELDS}
        return {
            name: (float(np.min(self.values(name)[ok])), float(np.max(self.values(name)[ok])))
            for name in FIELDS
        }

    def with_bounds(self, measurement_bound: float, tilt_bound: float = 0.0) -> SensitivityMap:
        """The same map with accuracy bounds for other error bounds (Eqs. 4.46-4.47)."""
        pos, yaw = accuracy(self, measurement_bound, tilt_bound)
        return _replace(self, measurement_bound, tilt_bound, pos, yaw)

    def columns(self) -> dict[str, np.ndarray]:
        cols = {name: self.zeta[:, k] for k, name in enumerate(("x", "y", "z", "e1", "e2", "e3"))}
        cols.update({f"rpy_{n}": self.zeta_rpy[:, k + 3] for k, n in enumerate("rpy")})
        cols.update({name: self.values(name) for name in FIELDS})
        cols["singular"] = self.singular.astype(int)
        if self.stable is not None:
            cols["stable"] = np.asarray(self.stable).astype(int)
        return cols

    def table(self, coordinate_names: Sequence[str] | None = None) -> tuple[dict, dict]:
        """Columns (name -> (M,)) and units of the map as a table of the
        :mod:`cdpr_pin.tables` convention (``x_m``, ..., ``position_m_per_m``, ...);
        ``coordinate_names``: the robot's six names (default x, y, z, e1, e2, e3)."""
        from cdpr_pin.tables import column_name

        units = {**self.units, "position_error": "m", "yaw_error": "rad", "condition": None}
        names = coordinate_names or ("x", "y", "z", "e1", "e2", "e3")
        cols, col_units = {}, {}

        def add(quantity: str, unit: str | None, values: Any) -> None:
            name = column_name(quantity, unit)
            cols[name], col_units[name] = values, unit

        for i in range(6):
            add(names[i], "m" if i < 3 else "rad", self.zeta[:, i])
        for k, angle in enumerate(("roll", "pitch", "yaw")):
            add(f"rpy_{angle}", "rad", self.zeta_rpy[:, 3 + k])
        for name in FIELDS:
            add(name, units.get(name), self.values(name))
        add("singular", None, self.singular)
        if self.stable is not None:
            add("stable", None, np.asarray(self.stable, dtype=bool))
        return cols, col_units

    def to_npz(self, path: str | Path) -> Path:
        path = Path(path)
        np.savez(
            path,
            measured=self.measured,
            measurement_bound=self.measurement_bound,
            tilt_bound=self.tilt_bound,
            zeta=self.zeta,
            zeta_rpy=self.zeta_rpy,
            **{name: self.values(name) for name in FIELDS},  # type: ignore[arg-type]
            singular=self.singular,
            measured_angles=np.array(self.measured_angles, dtype=int),
        )
        return path

    def to_csv(
        self,
        path: str | Path,
        coordinate_names: Sequence[str] | None = None,
        metadata: dict[str, Any] | None = None,
    ) -> Path:
        """The :meth:`table` as CSV with its ``.meta.json`` sidecar (``metadata``), written
        atomically (:func:`cdpr_pin.tables.write_table`); returns the CSV path."""
        from cdpr_pin.tables import write_table

        meta = {"measured": self.measured, "measurement_bound": self.measurement_bound,
                "tilt_bound": self.tilt_bound, **dict(metadata or {})}  # fmt: skip
        return write_table(path, *self.table(coordinate_names), meta)[0]


def _replace(
    smap: SensitivityMap, measurement_bound: Any, tilt_bound: Any, pos: Any, yaw: Any
) -> SensitivityMap:
    kwargs = {k: getattr(smap, k) for k in smap.__dataclass_fields__}
    kwargs.update(
        measurement_bound=float(measurement_bound),
        tilt_bound=float(tilt_bound),
        position_error=pos,
        yaw_error=yaw,
    )
    return SensitivityMap(**kwargs)


def _poses(workspace_or_poses: Any, require_stable: bool) -> tuple[Any, ...]:
    """Poses (M, 6) and stability flags from a static workspace or an explicit array."""
    if hasattr(workspace_or_poses, "zeta"):
        ws = workspace_or_poses
        zeta = np.asarray(ws.zeta, dtype=float).reshape(-1, 6)
        keep = np.asarray(getattr(ws, "feasible", np.ones(len(zeta), bool)), bool).reshape(-1)
        stable = getattr(ws, "stable", None)
        if stable is not None:
            stable = np.asarray(stable, bool).reshape(-1)
            if require_stable:
                keep = keep & stable
            stable = stable[keep]
        return as_pose(zeta[keep], "workspace.zeta"), stable
    if require_stable:
        raise ConfigurationError("require_stable needs a static workspace (with .stable)")
    return as_pose(workspace_or_poses, "poses").reshape(-1, 6), None


def sensitivity_map(
    robot: Robot,
    workspace_or_poses: Workspace | WrenchWorkspace | ArrayLike,
    measured: str = "lengths",
    measurement_bound: float = 0.0,
    tilt_bound: float = 0.0,
    require_stable: bool = False,
    progress: ProgressCallback | None = None,
    measured_angles: Sequence[int | str] | None = None,
) -> SensitivityMap:
    """Every index and accuracy bound at every feasible pose, vectorized.

    Parameters
    ----------
    robot : Robot
        Any robot with enough measurements (see ``measured_angles``).
    workspace_or_poses : static workspace or array_like (N, 6)
        A result of ``cdpr_pin.statics.static_workspace`` (its ``.feasible`` poses are used,
        ``.stable`` is kept) or explicit poses in the robot's parametrization.
    measured : {"lengths", "swivel"}
    measurement_bound, tilt_bound : float
        Error bounds for the accuracy columns (Eqs. 4.46-4.47 / 4.61-4.62) [m or rad], [rad].
    require_stable : bool
        Keep only the stable equilibria of the workspace.
    progress : callable(step, total) or None
        Called after each chunk of :data:`CHUNK` poses.
    measured_angles : as :func:`cdpr_pin.sensitivity.indices` (default: roll and pitch for
        n < 6 cables, none for n >= 6).
    """
    check_measured(measured)
    angles = check_robot(robot, measured_angles)
    zeta, stable = _poses(workspace_or_poses, require_stable)
    if len(zeta) == 0:
        raise ConfigurationError("no pose to map (the workspace has no feasible point)")
    parts = []
    total = len(zeta)
    for start in range(0, total, CHUNK):
        parts.append(
            from_linearization(
                linearization_batch(robot, zeta[start : start + CHUNK], measured, angles)
            )
        )
        if progress is not None:
            progress(min(start + CHUNK, total), total)
    cat = {name: np.concatenate([getattr(p, name) for p in parts]) for name in INDEX_NAMES}
    lin = [p.linearization for p in parts]
    smap = SensitivityMap(
        measured=measured,
        zeta=zeta,
        zeta_rpy=np.concatenate([x.zeta_rpy for x in lin]),
        condition=np.concatenate([x.condition for x in lin]),
        singular=np.concatenate([x.singular for x in lin]),
        measurement_bound=0.0,
        tilt_bound=0.0,
        position_error=np.zeros(total),
        yaw_error=np.zeros(total),
        stable=stable,
        units=dict(UNITS[measured]),
        measured_angles=angles,
        **cat,
    )
    return smap.with_bounds(measurement_bound, tilt_bound)
