"""Free-motion integration: :func:`simulate` (adaptive DOP853 by default, see
:mod:`cdpr_pin.simulation.adaptive`) and the fixed-step Runge-Kutta-Munthe-Kaas method of
order 4 on SE(3) with projection (``method="rkmk4"``).

Each step integrates the body twist in the Lie algebra about the current configuration,
``q(t) = q_n * exp(xi(t))`` (``pinocchio.integrate``), with
``xi_dot = dexp^-1(v_b) = v_b + [xi, v_b]/2 + [xi, [xi, v_b]]/12`` (the truncation keeps
order 4). When the cable lengths drift from their locked values by more than ``tol_length``
(or the length rates from zero by ``tol_rate``), the state is projected back onto the
constraint manifold (mass-weighted, :meth:`LockedCableDynamics.project`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from cdpr_pin.exceptions import ConfigurationError, ConvergenceError, SlackCableError
from cdpr_pin.simulation import adaptive
from cdpr_pin.simulation.dynamics import LockedCableDynamics, quaternion_matrix

if TYPE_CHECKING:
    from cdpr_pin.model.robot import Robot
    from cdpr_pin.reporting import ProgressCallback


def _ad(x: Any, y: Any) -> list[Any]:
    """Lie bracket of se(3) body twists ``[x, y]`` (linear first), as a list of floats."""
    vx, vy, vz, wx, wy, wz = x
    ux, uy, uz, ox, oy, oz = y
    return [
        wy * uz - wz * uy + vy * oz - vz * oy,
        wz * ux - wx * uz + vz * ox - vx * oz,
        wx * uy - wy * ux + vx * oy - vy * ox,
        wy * oz - wz * oy,
        wz * ox - wx * oz,
        wx * oy - wy * ox,
    ]


def _dexp_inv(xi: Any, v: NDArray[np.float64]) -> Any:
    """``dexp^-1_{-xi}(v) = v + [xi, v]/2 + [xi, [xi, v]]/12`` (order-4 truncation)."""
    x = xi.tolist()
    ad1 = _ad(x, v.tolist())
    ad2 = _ad(x, ad1)
    return v + np.array([0.5 * a + b / 12.0 for a, b in zip(ad1, ad2)])


@dataclass(frozen=True)
class Trajectory:
    """Sampled free motion; every array has one row per time step (N rows).

    ``zeta`` poses in the robot's parametrization, ``zeta_dot``, world ``twist``
    ``[p_dot; omega]``, ``tensions`` [N] (the KKT multipliers), ``lengths`` [m],
    ``energy`` [J]; ``q``/``v_body`` the Pinocchio state and ``v_body_dot`` its time
    derivative (body acceleration, from the KKT solve). ``slack`` is None, or
    ``(time [s], cable index)`` if the motion stopped because a cable went slack.
    """

    t: np.ndarray
    q: np.ndarray
    v_body: np.ndarray
    v_body_dot: np.ndarray
    zeta: np.ndarray
    zeta_dot: np.ndarray
    twist: np.ndarray
    tensions: np.ndarray
    lengths: np.ndarray
    energy: np.ndarray
    locked_lengths: np.ndarray
    slack: tuple[float, int] | None = None
    projections: int = 0

    @property
    def completed(self) -> bool:
        """The whole duration was integrated (no slack cable)."""
        return self.slack is None

    @property
    def ok(self) -> bool:
        """Same as :attr:`completed`."""
        return self.completed

    @property
    def status(self) -> str:
        """``"completed"`` or why the motion stopped."""
        if self.slack is None:
            return "completed"
        return f"stopped: cable {self.slack[1] + 1} went slack at t = {self.slack[0]:.4f} s"


def _rk4_step(
    dyn: LockedCableDynamics,
    q: NDArray[np.float64],
    v: NDArray[np.float64],
    a1: Any,
    dt: float,
    model: Any,
) -> tuple[Any, ...]:
    dxi1 = v
    v2 = v + 0.5 * dt * a1
    xi2 = 0.5 * dt * dxi1
    a2 = dyn.accelerations(pin.integrate(model, q, xi2), v2)[0]
    dxi2 = _dexp_inv(xi2, v2)
    v3 = v + 0.5 * dt * a2
    xi3 = 0.5 * dt * dxi2
    a3 = dyn.accelerations(pin.integrate(model, q, xi3), v3)[0]
    dxi3 = _dexp_inv(xi3, v3)
    v4 = v + dt * a3
    xi4 = dt * dxi3
    a4 = dyn.accelerations(pin.integrate(model, q, xi4), v4)[0]
    dxi4 = _dexp_inv(xi4, v4)
    xi = dt / 6.0 * (dxi1 + 2.0 * dxi2 + 2.0 * dxi3 + dxi4)
    return pin.integrate(model, q, xi), v + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)


def simulate(
    robot: Robot,
    q0: ArrayLike,
    v_body0: ArrayLike,
    locked_lengths: ArrayLike,
    duration: float,
    dt: float = 1e-3,
    damping: float = 0.0,
    min_tension: float = 0.0,
    on_slack: str = "raise",
    tol_length: float = 1e-11,
    tol_rate: float = 1e-10,
    progress: ProgressCallback | None = None,
    method: str = "dop853",
    rtol: float = 1e-10,
    atol: float = 1e-14,
) -> Trajectory:
    """Integrate the locked-winch free motion from (q0, v_body0) for ``duration`` [s].

    Parameters
    ----------
    q0, v_body0 : Pinocchio configuration (7,) and body twist (6,); they must satisfy the
        constraints (see :func:`~cdpr_pin.simulation.excitation.initial_state`).
    locked_lengths : (n,) [m]; dt : sample period (and RKMK4 step) [s]; damping : see
        :class:`LockedCableDynamics`.
    min_tension : a tension below this [N] means a slack cable: ``on_slack="raise"``
        raises :class:`SlackCableError`, ``"stop"`` returns the motion so far with
        ``trajectory.slack = (t, cable)``.
    progress : optional callable ``progress(step, total)``.
    method : ``"dop853"`` (default: SciPy's adaptive order-8 method with dense output at the
        sample times ``k dt``, the samples projected onto the constraints to ``tol_length``;
        tolerances ``rtol``, ``atol``; :mod:`cdpr_pin.simulation.adaptive`) or ``"rkmk4"``
        (fixed step ``dt`` Runge-Kutta-Munthe-Kaas 4, projected when the lengths drift by
        more than ``tol_length`` or their rates by ``tol_rate``).
    """
    if on_slack not in ("raise", "stop"):
        raise ConfigurationError(f"on_slack must be 'raise' or 'stop', got {on_slack!r}")
    if method not in ("dop853", "rkmk4"):
        raise ConfigurationError(f"method must be 'dop853' or 'rkmk4', got {method!r}")
    if not (dt > 0 and duration >= 0 and np.isfinite(duration)):
        raise ConfigurationError(f"need dt > 0 and duration >= 0, got dt={dt}, {duration}")
    dyn = LockedCableDynamics(robot, locked_lengths, damping)
    n_steps = round(duration / dt)
    q = np.array(q0, dtype=float)
    v = np.array(v_body0, dtype=float)
    q, v, res = dyn.project(q, v, tol=tol_length)
    if res > 1e-6:
        raise ConfigurationError(
            f"initial state is {res:.3g} m off the locked lengths: start on the manifold"
        )
    if method == "dop853":
        Q, V, A, tau, lengths, slack, projections, _ = adaptive.integrate(
            dyn, q, v, n_steps, dt, min_tension, tol_length, progress, rtol, atol
        )
    else:
        Q, V, A, tau, lengths, slack, projections = _rkmk4(
            dyn, q, v, n_steps, dt, min_tension, tol_length, tol_rate, progress
        )
    traj = replace(
        _trajectory(robot, dyn, dt, Q, V, A, tau, lengths, slack), projections=projections
    )
    if slack is not None and on_slack == "raise":
        t_s, i = slack
        raise SlackCableError(
            f"cable {i + 1} went slack at t = {t_s:.4f} s (tension {tau[-1, i]:.4g} N "
            f"< {min_tension:g} N); excitation too strong?",
            tensions=tau[-1].copy(),
        )
    return traj


def _rkmk4(
    dyn: LockedCableDynamics,
    q: NDArray[np.float64],
    v: NDArray[np.float64],
    n_steps: Any,
    dt: float,
    min_tension: Any,
    tol_length: Any,
    tol_rate: Any,
    progress: ProgressCallback | None,
) -> tuple[Any, ...]:
    """The fixed-step RKMK4 loop: the sample arrays up to the last step, slack, projections."""
    model, n = dyn.platform.model, len(dyn.locked_lengths)
    Q = np.empty((n_steps + 1, 7))
    V = np.empty((n_steps + 1, 6))
    A = np.empty((n_steps + 1, 6))
    tau = np.empty((n_steps + 1, n))
    lengths = np.empty((n_steps + 1, n))
    slack, projections, last = None, 0, n_steps
    for k in range(n_steps + 1):
        a1, tau_k, cs = dyn.accelerations(q, v)
        if (
            np.abs(cs.lengths - dyn.locked_lengths).max() > tol_length
            or np.abs(cs.J @ v).max() > tol_rate
        ):
            q, v, res = dyn.project(q, v, tol=tol_length)
            if res > 100 * tol_length:
                raise ConvergenceError(
                    f"projection onto the locked lengths failed at t = {k * dt:.4f} s "
                    f"(residual {res:.3g} m); step too large?",
                    {"t": k * dt, "residual": res, "q": q},
                )
            a1, tau_k, cs = dyn.accelerations(q, v)
            projections += 1
        Q[k], V[k], A[k], tau[k], lengths[k] = q, v, a1, tau_k, cs.lengths
        if tau_k.min() < min_tension:
            slack, last = (k * dt, int(np.argmin(tau_k))), k
            break
        if k == n_steps:
            break
        q, v = _rk4_step(dyn, q, v, a1, dt, model)
        if progress is not None and k % 1000 == 0:
            progress(k, n_steps)
    if progress is not None:
        progress(n_steps, n_steps)
    sl = slice(0, last + 1)
    return Q[sl], V[sl], A[sl], tau[sl], lengths[sl], slack, projections


def _trajectory(
    robot: Robot,
    dyn: LockedCableDynamics,
    dt: float,
    Q: Any,
    V: NDArray[np.float64],
    A: NDArray[np.float64],
    tau: NDArray[np.float64],
    lengths: Any,
    slack: Any,
) -> Trajectory:
    R = quaternion_matrix(Q)
    twist = np.concatenate(
        [np.einsum("Nij,Nj->Ni", R, V[:, :3]), np.einsum("Nij,Nj->Ni", R, V[:, 3:])], axis=1
    )
    eps = robot.orientation.from_matrix(R)
    H = robot.orientation.H(eps)
    eps_dot = np.linalg.solve(H, twist[:, 3:, None])[..., 0]
    return Trajectory(
        t=dt * np.arange(len(Q)),
        q=Q,
        v_body=V,
        v_body_dot=A,
        zeta=np.concatenate([Q[:, :3], eps], axis=1),
        zeta_dot=np.concatenate([twist[:, :3], eps_dot], axis=1),
        twist=twist,
        tensions=tau,
        lengths=lengths,
        energy=dyn.energy(Q, V),
        locked_lengths=dyn.locked_lengths.copy(),
        slack=slack,
    )
