"""The platform as a Pinocchio model: the one place that owns ``model``/``data``.

The URDF root link is the platform frame P; Pinocchio gives it a free-flyer joint
(``q = [x, y, z, qx, qy, qz, qw]``, body twist as generalized velocity). Internal joints of
the URDF are locked at a given configuration (:func:`pinocchio.buildReducedModel`), so the
platform is one rigid body whose mass, COG and inertia come from the URDF.

Our twist is ``v = [p_dot; omega]`` with ``omega`` in world coordinates (thesis Eq. 2.27);
Pinocchio's free-flyer velocity is the body twist, ``v_local = blockdiag(R^T, R^T) v``.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import FrameNotFound, RobotDescriptionError
from cdpr_pin.model.description import AnchorSpec

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _build_model(urdf_path: Path) -> pin.Model:
    if not Path(urdf_path).is_file():
        raise RobotDescriptionError(f"URDF file not found: {urdf_path}")
    try:
        return pin.buildModelFromUrdf(str(urdf_path), pin.JointModelFreeFlyer())
    except (ValueError, RuntimeError) as exc:
        raise RobotDescriptionError(f"cannot build a model from {urdf_path}: {exc}") from exc


def _lock_internal_joints(model: pin.Model, locked: dict[str, float]) -> pin.Model:
    """Lock every joint but the free-flyer at ``locked`` (default: neutral configuration)."""
    names = list(model.names)
    unknown = sorted(set(locked) - set(names[2:]))
    if unknown:
        raise RobotDescriptionError(f"locked_joints: unknown joints {unknown}; have {names[2:]}")
    if model.njoints <= 2:
        return model
    q_ref = pin.neutral(model)
    for name, value in locked.items():
        joint = model.joints[model.getJointId(name)]
        if joint.nq != 1:
            raise RobotDescriptionError(f"locked_joints: {name!r} has {joint.nq} coordinates")
        q_ref[joint.idx_q] = value
    return pin.buildReducedModel(model, list(range(2, model.njoints)), q_ref)


def _add_anchor_frames(model: pin.Model, anchors: tuple[AnchorSpec, ...]) -> list[int]:
    frames = [f.name for f in model.frames]
    ids = []
    for anchor in anchors:
        if anchor.parent_frame is not None:
            if not model.existFrame(anchor.parent_frame):
                raise FrameNotFound(anchor.parent_frame, frames)
            parent = model.frames[model.getFrameId(anchor.parent_frame)]
            offset = pin.SE3(np.eye(3), np.asarray(anchor.position, dtype=float))
            frame = pin.Frame(
                anchor.frame,
                parent.parentJoint,
                model.getFrameId(anchor.parent_frame),
                parent.placement * offset,
                pin.FrameType.OP_FRAME,
            )
            model.addFrame(frame)
        elif not model.existFrame(anchor.frame):
            raise FrameNotFound(anchor.frame, frames)
        ids.append(model.getFrameId(anchor.frame))
    return ids


class Platform:
    """Rigid platform with a free-flyer root; owns the Pinocchio ``model`` and ``data``.

    Every query takes the configuration explicitly and calls :meth:`update` itself, so no
    caller sees stale kinematics.
    """

    def __init__(self, model: pin.Model, anchor_ids: list[int], gravity: np.ndarray) -> None:
        self.model = model
        self.model.gravity.linear = np.asarray(gravity, dtype=float)
        self.data = model.createData()
        self.anchor_ids = list(anchor_ids)
        for fid in self.anchor_ids:
            if model.frames[fid].parentJoint != 1:
                name = model.frames[fid].name
                raise RobotDescriptionError(f"anchor frame {name!r} is not on the platform body")
        # Constant anchor positions in P: computed once by Pinocchio at the identity pose.
        self.update(pin.neutral(model))
        self.p_PA = self.anchor_positions().copy()  # (n, 3) [m]
        inertia = model.inertias[1]
        self.mass = float(inertia.mass)  # [kg]
        self.p_PG = np.array(inertia.lever)  # COG in P [m]
        self.I_G = np.array(inertia.inertia)  # about the COG, P axes [kg m^2]
        for arr in (self.p_PA, self.p_PG, self.I_G):  # constants of the rigid platform
            arr.flags.writeable = False
        if self.mass <= 0:
            raise RobotDescriptionError("the platform has no mass (check the URDF inertials)")

    @classmethod
    def from_urdf(
        cls,
        urdf_path: Path,
        anchors: Any,
        gravity: NDArray[np.float64],
        locked_joints: Mapping[str, float] | None = None,
    ) -> Platform:
        model = _lock_internal_joints(_build_model(urdf_path), dict(locked_joints or {}))
        return cls(model, _add_anchor_frames(model, anchors), gravity)

    def with_mass_properties(
        self, p_PG: ArrayLike | None = None, I_G: ArrayLike | None = None
    ) -> Platform:
        """A copy whose rigid body has the COG ``p_PG`` (3,) [m] and the inertia about it
        ``I_G`` (3, 3) [kg m^2] (None: unchanged); mass, anchors and gravity unchanged."""
        model = pin.Model(self.model)
        old = model.inertias[1]
        lever = np.array(old.lever) if p_PG is None else np.asarray(p_PG, dtype=float)
        inertia = np.array(old.inertia) if I_G is None else np.asarray(I_G, dtype=float)
        model.inertias[1] = pin.Inertia(old.mass, lever, 0.5 * (inertia + inertia.T))
        return Platform(model, self.anchor_ids, self.gravity)

    @property
    def gravity(self) -> np.ndarray:
        return np.array(self.model.gravity.linear)

    @staticmethod
    def configuration(p_WP: np.ndarray, R_WP: np.ndarray) -> np.ndarray:
        """Pinocchio free-flyer configuration ``q`` (7,) of the pose (p, R)."""
        return pin.SE3ToXYZQUAT(pin.SE3(R_WP, p_WP))  # [p; qx, qy, qz, qw]

    @staticmethod
    def body_velocity(R_WP: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """Body twist (Pinocchio free-flyer velocity) from ``v = [p_dot; omega_W]``."""
        return np.concatenate([R_WP.T @ v[:3], R_WP.T @ v[3:]])

    @staticmethod
    def body_acceleration(
        R_WP: NDArray[np.float64], v: NDArray[np.float64], v_dot: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Time derivative of the body twist from ``v`` and ``v_dot = [p_ddot; alpha_W]``."""
        lin_b, ang_b = R_WP.T @ v[:3], R_WP.T @ v[3:]
        return np.concatenate([R_WP.T @ v_dot[:3] - np.cross(ang_b, lin_b), R_WP.T @ v_dot[3:]])

    def update(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64] | None = None,
        a: NDArray[np.float64] | None = None,
    ) -> None:
        """Run forward kinematics (and joint Jacobians) at ``q``; the only Pinocchio update."""
        if v is None:
            pin.computeJointJacobians(self.model, self.data, q)
        else:
            pin.forwardKinematics(self.model, self.data, q, v, a)
        pin.updateFramePlacements(self.model, self.data)

    def anchor_positions(self) -> np.ndarray:
        """Anchor points ``p_WA`` (n, 3) from the last :meth:`update`."""
        model, data = self.model, self.data  # updateFramePlacement: the SE3 of oMf[i]
        return np.array(
            [pin.updateFramePlacement(model, data, i).translation for i in self.anchor_ids]
        )

    def anchor_jacobians(self, R_WP: np.ndarray) -> np.ndarray:
        """Anchor-point Jacobians (n, 3, 6) w.r.t. ``v = [p_dot; omega_W]`` (Eq. 2.29).

        Pinocchio's LOCAL_WORLD_ALIGNED frame Jacobian maps the body twist to
        ``a_dot``; right-multiplying by ``blockdiag(R^T, R^T)`` expresses it in ``v``.
        Requires a preceding :meth:`update` without velocity (joint Jacobians computed).
        """
        model, data = self.model, self.data
        J = np.array([pin.getFrameJacobian(model, data, i, LWA)[:3] for i in self.anchor_ids])
        return (J.reshape(-1, 3) @ R_WP.T).reshape(-1, 3, 6)  # rows of 3: linear | angular

    def anchor_velocities(self) -> np.ndarray:
        """Anchor velocities ``a_dot`` (n, 3), world axes (Eq. 2.29); needs ``update(q, v, a)``."""
        return np.array(
            [pin.getFrameVelocity(self.model, self.data, i, LWA).linear for i in self.anchor_ids]
        )

    def anchor_accelerations(self) -> np.ndarray:
        """Classical accelerations ``a_ddot`` (n, 3) of the anchors (Eq. 2.60), world axes.

        Requires a preceding :meth:`update` with ``v`` and ``a``.
        """
        return np.array(
            [
                pin.getFrameClassicalAcceleration(self.model, self.data, i, LWA).linear
                for i in self.anchor_ids
            ]
        )

    def mass_matrix(self, q: NDArray[np.float64]) -> np.ndarray:
        """Joint-space mass matrix M(q) (6, 6) for the body twist (Pinocchio CRBA)."""
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def nonlinear_effects(self, q: NDArray[np.float64], v_body: NDArray[np.float64]) -> np.ndarray:
        """Bias forces ``C(q, v) v + g(q)`` (6,) in body coordinates (Pinocchio RNEA)."""
        return pin.nonLinearEffects(self.model, self.data, q, v_body).copy()
