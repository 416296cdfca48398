"""The cable robot: platform (Pinocchio) + pulleys + orientation parametrization.

Pose ``zeta = [p; eps]`` (6,), ``p`` [m] of P in world, ``eps`` [rad] in the robot's
orientation parametrization. Twist ``v = [p_dot; omega]`` (omega in world axes) with
``v = D(eps) zeta_dot`` (Eq. 2.27).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.kinematics import cables, closed_forms, orientation
from cdpr_pin.kinematics.cables import frozen
from cdpr_pin.kinematics.closed_forms import VARIABLES
from cdpr_pin.kinematics.fast import FastKinematics
from cdpr_pin.kinematics.spatial import as_pose, rotate_components
from cdpr_pin.model import coordinates
from cdpr_pin.model.description import PulleySpec
from cdpr_pin.model.platform import Platform

__all__ = ["InverseKinematics", "Jacobians", "Robot", "SecondDerivatives", "as_pose"]


def read_only(array: ArrayLike) -> np.ndarray:
    """A read-only float copy of ``array``."""
    out = np.array(array, dtype=float)
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class InverseKinematics:
    """Cable variables at a pose (each (n,) or (N, n) in batch mode) and the full geometry.

    ``swivel`` and ``tangency`` are None in batches computed with ``angles=False``.
    """

    lengths: np.ndarray  # [m]
    swivel: np.ndarray | None  # [rad]
    tangency: np.ndarray | None  # [rad]
    p_WA: np.ndarray  # anchors in world [m]
    geometry: cables.CableGeometry
    R_WP: np.ndarray | None = None  # platform rotation(s) (3, 3) / (N, 3, 3)


@dataclass(frozen=True)
class Jacobians:
    """Proper Jacobians ``J = Xi D`` (Eqs. 2.51-2.53): ``l_dot = lengths @ zeta_dot``.

    ``xi_*`` are the kinematic Jacobians w.r.t. the twist v (Eqs. 2.48-2.50); D (6, 6)
    (batches: (N, n, 6) and (N, 6, 6)). In batches computed for some variables only
    (``kinematics_batch(..., jacobians=("lengths",))``) the others are None.
    """

    lengths: np.ndarray | None  # (n, 6)
    swivel: np.ndarray | None
    tangency: np.ndarray | None
    xi_lengths: np.ndarray | None  # (n, 6)
    xi_swivel: np.ndarray | None
    xi_tangency: np.ndarray | None
    D: np.ndarray


@dataclass(frozen=True)
class SecondDerivatives:
    """Second time derivatives (Eqs. 2.61, 2.69, 2.78) and the first ones, each (n,)."""

    lengths: np.ndarray
    swivel: np.ndarray
    tangency: np.ndarray
    lengths_dot: np.ndarray
    swivel_dot: np.ndarray
    tangency_dot: np.ndarray


class Robot:
    """A cable-driven parallel robot with n >= 1 cables: platform, pulleys and parametrization.

    Under-actuated (n < 6): ``controlled`` are n pose coordinates, the 6 - n others are free
    (Sec. 2.4). Fully constrained or redundant (n >= 6): all six are controlled, none free.
    The geometry (``p_PA``, ``pulleys.p_WD``, ``R_WD``, ``radius``) is read-only, so that
    prepared kernels (:attr:`fast_kinematics`) stay valid.
    """

    def __init__(
        self,
        platform: Platform,
        pulleys: PulleySpec,
        orientation_name: str = "rpy",
        controlled: Sequence[int | str] | None = None,
        name: str = "robot",
        home_pose: NDArray[np.float64] | None = None,
        tension_limits: Sequence[float] | None = None,
        urdf_path: str | Path | None = None,
    ) -> None:
        self.urdf_path = urdf_path  # platform URDF (viewer visuals); None when unknown
        self._platform = platform
        self._pulleys = dataclasses.replace(
            pulleys,
            p_WD=read_only(pulleys.p_WD),
            R_WD=read_only(pulleys.R_WD),
            radius=read_only(pulleys.radius),
        )
        self.name = name
        self._orientation = orientation.get(orientation_name)
        self.controlled = coordinates.resolve_controlled(
            controlled, pulleys.n_cables, self.orientation.name
        )
        self.free = coordinates.free_coordinates(self.controlled)
        self.home_pose = as_pose(home_pose if home_pose is not None else [0, 0, -1.0, 0, 0, 0])
        self.tension_limits = tuple(tension_limits) if tension_limits else (0.0, np.inf)

    # -- basic properties ---------------------------------------------------------------
    @property
    def platform(self) -> Platform:
        """The Pinocchio platform (read-only attribute)."""
        return self._platform

    @property
    def pulleys(self) -> PulleySpec:
        """Pulley set with read-only arrays (read-only attribute)."""
        return self._pulleys

    @property
    def orientation(self) -> orientation.Parametrization:
        """The orientation parametrization of the poses (read-only attribute)."""
        return self._orientation

    @property
    def n_cables(self) -> int:
        return self.pulleys.n_cables

    @property
    def n_free(self) -> int:
        """Number of free pose coordinates, ``max(0, 6 - n)``."""
        return len(self.free)

    @property
    def under_actuated(self) -> bool:
        """Fewer than 6 cables: some pose coordinates are free (Sec. 2.4)."""
        return self.n_cables < 6

    def require_under_actuated(self, what: str) -> None:
        """Raise :class:`ConfigurationError` naming ``what`` when the robot has n >= 6 cables
        (methods built on free coordinates are not defined there)."""
        if not self.under_actuated:
            raise ConfigurationError(
                f"{what} needs an under-actuated robot (n < 6 cables, some free coordinates); "
                f"robot {self.name!r} has {self.n_cables} cables, so all six coordinates are "
                "controlled and none is free (its statics: cdpr_pin.statics.tensions, "
                "its workspace: cdpr_pin.statics.wrench_workspace)"
            )

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return coordinates.coordinate_names(self.orientation.name)

    @property
    def p_PA(self) -> np.ndarray:
        """Anchor points in the platform frame (n, 3) [m] (from Pinocchio, read-only)."""
        return self.platform.p_PA

    @cached_property
    def fast_kinematics(self) -> FastKinematics:
        """The single-pose scalar kernel of this robot (built once; the geometry it copies is
        read-only). Also the kernel of the direct kinematics (``LeanKinematics``)."""
        return FastKinematics(self)

    def with_orientation(self, name: str) -> Robot:
        """The same robot (platform, pulleys, limits) with poses in the parametrization
        ``name``: the home pose converted (same rotation), ``controlled`` kept as indices
        (as :func:`~cdpr_pin.model.loader.load_robot`'s ``orientation`` override)."""
        if orientation.get(name) is self.orientation:
            return self
        home = orientation.convert_pose(self.home_pose, self.orientation.name, name)
        return Robot(self.platform, self.pulleys, name, controlled=self.controlled,
                     name=self.name, home_pose=home, tension_limits=self.tension_limits,
                     urdf_path=self.urdf_path)  # fmt: skip

    def configuration(self, zeta: ArrayLike) -> np.ndarray:
        """Pinocchio free-flyer configuration q (7,) of the pose zeta."""
        zeta = as_pose(zeta)
        return Platform.configuration(zeta[:3], self.orientation.matrix(zeta[3:]))

    def pose_from_configuration(self, q: ArrayLike) -> np.ndarray:
        """Pose zeta (6,) of a free-flyer configuration q (7,)."""
        import pinocchio as pin

        q = np.asarray(q, dtype=float)
        R = pin.Quaternion(q[6], q[3], q[4], q[5]).normalized().toRotationMatrix()
        return np.concatenate([q[:3], self.orientation.from_matrix(R)])

    def D(self, zeta: ArrayLike) -> np.ndarray:
        """D(eps) = blockdiag(I, H(eps)) (6, 6) or (..., 6, 6), ``v = D zeta_dot`` (Eq. 2.27)."""
        return self.orientation.D(np.asarray(zeta, dtype=float)[..., 3:])

    def _geometry(
        self, p_WA: NDArray[np.float64], check: bool = True, angles: bool = True
    ) -> cables.CableGeometry:
        pul = self.pulleys
        return cables.geometry(p_WA, pul.p_WD, pul.R_WD, pul.radius, check, angles)

    # -- single pose: the scalar kernel ---------------------------------------------------
    def inverse_kinematics(self, zeta: ArrayLike) -> InverseKinematics:
        """Lengths (Eq. 2.23), swivel (Eq. 2.10) and tangency (Eq. 2.18) angles at zeta."""
        g, p_WA, R, *_ = self.fast_kinematics.pose(_pose_list(zeta), False)
        return frozen(InverseKinematics, g.lengths, g.swivel, g.tangency, p_WA, g, R)

    def kinematics(self, zeta: ArrayLike) -> tuple[InverseKinematics, Jacobians]:
        """Inverse kinematics and Jacobians (Eqs. 2.48-2.53) at one pose zeta (6,).

        The scalar kernel :meth:`FastKinematics.pose` on the constant anchors ``a'_P``
        (tested against the numpy reference and against Pinocchio's frame Jacobians).
        """
        g, p_WA, R, xi, J, D = self.fast_kinematics.pose(_pose_list(zeta), True)
        jac = frozen(Jacobians, J[:, 2], J[:, 0], J[:, 1], xi[:, 2], xi[:, 0], xi[:, 1], D)
        return frozen(InverseKinematics, g.lengths, g.swivel, g.tangency, p_WA, g, R), jac

    def jacobians(self, zeta: ArrayLike) -> Jacobians:
        """Proper and kinematic Jacobians (Eqs. 2.48-2.53) at zeta."""
        return self.kinematics(zeta)[1]

    def second_derivatives(
        self, zeta: ArrayLike, zeta_dot: ArrayLike, zeta_ddot: ArrayLike
    ) -> SecondDerivatives:
        """sigma_ddot, psi_ddot, l_ddot from (zeta, zeta_dot, zeta_ddot) (Eqs. 2.61-2.82).

        The anchor positions, velocities and classical accelerations come from Pinocchio
        (Eqs. 2.29, 2.60) with ``v = D zeta_dot`` and ``v_dot = D zeta_ddot + D_dot zeta_dot``
        (Eq. 2.56).
        """
        zeta, zd, zdd = (
            as_pose(x, n)
            for x, n in ((zeta, "zeta"), (zeta_dot, "zeta_dot"), (zeta_ddot, "zeta_ddot"))
        )
        v, v_dot = self.twist(zeta, zd, zdd)
        R = self.orientation.matrix(zeta[3:])
        q = Platform.configuration(zeta[:3], R)
        self.platform.update(
            q, Platform.body_velocity(R, v), Platform.body_acceleration(R, v, v_dot)
        )
        g = self._geometry(self.platform.anchor_positions())
        a_dot = self.platform.anchor_velocities()
        a_ddot = self.platform.anchor_accelerations()
        first, second = cables.second_derivatives(g, self.pulleys.radius, a_dot, a_ddot)
        return SecondDerivatives(second[2], second[0], second[1], first[2], first[0], first[1])

    def twist(
        self,
        zeta: ArrayLike,
        zeta_dot: NDArray[np.float64],
        zeta_ddot: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Twist v (6,) and its derivative v_dot (Eqs. 2.27, 2.56) from pose derivatives."""
        eps, eps_d = np.asarray(zeta)[3:], np.asarray(zeta_dot)[3:]
        H = self.orientation.H(eps)
        v = np.concatenate([zeta_dot[:3], H @ eps_d])
        if zeta_ddot is None:
            return v
        H_dot = self.orientation.H_dot(eps, eps_d)
        v_dot = np.concatenate([zeta_ddot[:3], H @ zeta_ddot[3:] + H_dot @ eps_d])
        return v, v_dot

    def free_controlled(self, zeta: ArrayLike) -> coordinates.FreeControlledSplit:
        """Permutation, J_c, J_f, nullspace and free-twist basis (Eqs. 2.83-2.99)."""
        jac = self.jacobians(zeta)
        return coordinates.split(jac.lengths, jac.D, self.controlled)  # type: ignore[arg-type]

    # -- batches: closed forms, no per-pose Pinocchio call --------------------------------
    def anchors_batch(self, zetas: NDArray[np.float64]) -> tuple[np.ndarray, np.ndarray]:
        """Rotations (N, 3, 3) and anchors ``p_WA = p + R a'_P`` (N, n, 3) of poses (N, 6)."""
        zetas = as_pose(zetas, "zetas").reshape(-1, 6)
        _, R_rows, _ = self.orientation.entries(zetas[:, 3:])
        return _stack_rows(R_rows, len(zetas)), _anchor_points(R_rows, zetas[:, :3], self.p_PA)

    def inverse_kinematics_batch(
        self, zetas: NDArray[np.float64], check: bool = True, angles: bool = True
    ) -> InverseKinematics:
        """Inverse kinematics of N poses (N, 6): arrays (N, n) (angles None without
        ``angles``)."""
        R, p_WA = self.anchors_batch(zetas)
        g = self._geometry(p_WA, check, angles)
        return InverseKinematics(g.lengths, g.swivel, g.tangency, p_WA, g, R)

    def kinematics_batch(
        self,
        zetas: ArrayLike,
        check: bool = True,
        jacobians: Sequence[str] = VARIABLES,
        angles: bool = True,
    ) -> tuple[InverseKinematics, Jacobians]:
        """Inverse kinematics and Jacobians (N, n, 6) of N poses (closed forms, Eqs. 2.34,
        2.41, 2.46, 2.51-2.53), computed component-wise.

        Parameters
        ----------
        zetas : (N, 6) pose rows [m, rad].
        check : raise :class:`SingularPoseError` at a singular pose (else NaN there).
        jacobians : the variables whose Jacobians are computed (a subset of
            :data:`~cdpr_pin.kinematics.closed_forms.VARIABLES`); the others are None.
        angles : compute the swivel and tangency angles (else None).
        """
        zetas = as_pose(zetas, "zetas").reshape(-1, 6)
        bad = sorted(set(jacobians) - set(VARIABLES))
        if bad:
            raise ConfigurationError(f"jacobians: unknown {bad}; use {VARIABLES}")
        if len(zetas) <= BATCH_CHUNK:
            return self._kinematics_chunk(zetas, check, jacobians, angles)
        parts = [
            self._kinematics_chunk(zetas[k : k + BATCH_CHUNK], check, jacobians, angles)
            for k in range(0, len(zetas), BATCH_CHUNK)
        ]  # chunks: the intermediate arrays stay in cache
        return _merge([p[0] for p in parts]), _merge([p[1] for p in parts])

    def _kinematics_chunk(
        self, zetas: NDArray[np.float64], check: bool, jacobians: Any, angles: bool
    ) -> tuple[Any, ...]:
        pul = self.pulleys
        g, p_WA, R_rows, lead, H_rows, xi, J = closed_forms.pose_rows(
            zetas, self.p_PA, (pul.p_WD, pul.R_WD, pul.radius), self.orientation, check,
            jacobians, angles,
        )  # fmt: skip
        xi = {k: cables.points(v) for k, v in xi.items()}
        J = {k: cables.points(v) for k, v in J.items()}
        D = orientation.block_D(lead, H_rows)
        jac = Jacobians(*(J.get(k) for k in VARIABLES), *(xi.get(k) for k in VARIABLES), D)  # type: ignore[arg-type, call-arg]
        R = _stack_rows(R_rows, len(zetas))
        return InverseKinematics(g.lengths, g.swivel, g.tangency, cables.points(p_WA), g, R), jac

    def __repr__(self) -> str:
        controlled = [self.coordinate_names[i] for i in self.controlled]
        return (
            f"Robot({self.name!r}, n_cables={self.n_cables}, "
            f"orientation={self.orientation.name!r}, controlled={controlled})"
        )


#: Poses per chunk of :meth:`Robot.kinematics_batch` (bounds the intermediate arrays; smaller
#: chunks are slower: merging the results costs more than the cache saves).
BATCH_CHUNK = 1 << 18


def _merge(parts: list[Any]) -> Any:
    """Concatenate the arrays (first axis) of a list of same-type result dataclasses."""
    first = parts[0]
    if dataclasses.is_dataclass(first):
        fields = [f.name for f in dataclasses.fields(first)]
        return type(first)(*(_merge([getattr(p, f) for p in parts]) for f in fields))  # type: ignore[misc]
    return None if first is None else np.concatenate(parts)


def _pose_list(zeta: ArrayLike) -> list:
    """One pose (6,) as a list of 6 floats (validated as :func:`as_pose`, cheap when valid)."""
    try:
        z = np.asarray(zeta, dtype=float)
    except (TypeError, ValueError):
        z = as_pose(zeta)  # raises the usual error, naming zeta
    values = z.tolist() if z.shape == (6,) else None
    if values is None or not math.isfinite(sum(values)):
        as_pose(z)  # raises the usual error
        raise ConfigurationError(f"zeta: expected one pose (6,), got shape {z.shape}")
    return values


def _stack_rows(rows: Any, count: int) -> np.ndarray:
    """(count, 3, 3) array of nested 3 x 3 rows of (count,) arrays or floats."""
    out = np.empty((count, 3, 3))
    for i in range(3):
        for j in range(3):
            out[:, i, j] = rows[i][j]
    return out


def _anchor_points(R_rows: Any, p: Any, p_PA: NDArray[np.float64]) -> np.ndarray:
    """``p + R a'_P`` (N, n, 3) from the entries of R (nested rows of (N,) arrays)."""
    return cables.points(rotate_components(R_rows, p_PA) + p.T[:, :, None])
