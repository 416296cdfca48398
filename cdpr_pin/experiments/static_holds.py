"""Simulated static-hold self-calibration experiments (issue 16): the platform is driven
through a grid of equilibrium poses and held at each for a few samples.

What a tension-controlled UACDPR lab logs in such an experiment (University of Bologna,
IRMA4U): at every hold the winch encoders (absolute lengths from a homing value: an
unknown offset), the swivel encoders (absolute or incremental), the load cells and an AHRS
(roll, pitch and a yaw with an arbitrary heading reference), sampled at 10 Hz. The
winches hold tensions, not lengths, so the lengths drift by millimetres during a hold and
the platform follows quasi-statically.

The simulation: target poses on an x-y-z grid around the home pose (yaw 0); the *true*
robot (pulleys, anchors and COG moved by small geometry errors, cables that stretch
``c tau``) reaches their equilibrium (inverse geometrico-static problem: the tension loop
settles at the real robot's equilibrium, whose unstretched lengths are the commanded
ones) and then hangs at the direct geometrico-static solution of these lengths plus the
drift, row by row (Newton on the equilibrium and the stretched length equations,
warm-started from the hold's first row). Readings get the
noise of :class:`HoldNoise`. The truth of ``l0`` is the true geometric length of the first
row at the mean true tension (the quantity the calibration's compliance model estimates:
``l(zeta_k) = l0 + (l_k - l_0) + c (tau_k - mean tau)``).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.exceptions import ConfigurationError, ConvergenceError
from cdpr_pin.experiments.logs import MeasurementLog
from cdpr_pin.model.platform import Platform
from cdpr_pin.model.robot import Robot
from cdpr_pin.statics import inverse_geometrico_static, newton, wrench
from cdpr_pin.statics.equilibrium import Equilibrium

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

DEG = math.pi / 180.0
SWIVEL_KINDS = ("absolute", "incremental")
RETRIES = 4  # drift draws per hold (halved each time), target shrinks, before giving up
SHRINK = 0.8  # a hold target the robot as built cannot reach moves towards the home pose
YAW_STEPS = tuple(np.radians([0.0, 5.0, -5.0, 15.0, -15.0]))
MAX_TILT = 0.5  # [rad] a hold equilibrium tilted more than this is another branch
# per-cable load-cell offsets [N] of the real IRMA4U (FreeMotion02 against Vicon at its
# quasi-static rows, analysis/load_cells_real.py): what HoldNoise(load_cell_offset=...) adds
REAL_LOAD_CELL_OFFSET = (-11.0, 8.9, -22.4, -3.6)
# the same residuals explained by scale errors instead (FreeMotion02 cannot tell them apart)
REAL_LOAD_CELL_SCALE = (0.085, -0.113, -0.183, -0.340)


@dataclass(frozen=True)
class HoldNoise:
    """Sensor noise and model errors of a simulated static-hold experiment (SI units).

    Defaults: measured or data-sheet values of the IRMA4U hardware (issue 16).
    """

    swivel_sd: float = 0.16 * DEG  # white, per sample
    ahrs_sd: float = 0.25 * DEG  # roll/pitch, white per sample
    ahrs_hold_sd: float = 0.3 * DEG  # roll/pitch, constant within a hold (slow AHRS error)
    yaw_sd: float = 1.0 * DEG  # white, per sample
    yaw_offset: float | None = None  # heading reference [rad]; None: drawn in [-pi, pi)
    length_sd: float = 2e-5  # winch encoder reading, per sample [m]
    length_offset_sd: float = 0.02  # homing error of the absolute l_i readings [m]
    drift: float = 2e-3  # largest length drift of a cable during a hold [m]
    load_cell_sd: float = 1.0  # [N] per sample
    load_cell_bias_sd: float = 1.0  # [N] per cable
    load_cell_scale_sd: float = 0.005  # relative, per cable
    load_cell_offset: tuple[float, ...] | None = None  # fixed per-cable offsets [N] (added)
    load_cell_scale: tuple[float, ...] | None = None  # fixed per-cable scale errors (added)
    compliance: float = 2.5e-5  # cable stretch [m/N] (2.5 mm per 100 N)
    compliance_spread: float = 0.1  # relative, per cable
    pulley_sd: float = 1e-3  # pulley point errors of the true robot [m] per coordinate
    anchor_sd: float = 1e-3  # anchor errors of the true robot [m] per coordinate (P axes)
    cog_sd: float = 2e-3  # COG error of the true robot [m] per coordinate

    def exact(self) -> HoldNoise:
        """No noise, no drift, no model error (stretch kept at 0 too)."""
        keep = ("yaw_offset", "load_cell_offset", "load_cell_scale")
        zero = {f.name: 0.0 for f in dataclasses.fields(self) if f.name not in keep}
        return dataclasses.replace(
            self, yaw_offset=0.0, load_cell_offset=None, load_cell_scale=None, **zero
        )


@dataclass(frozen=True)
class HoldTruth:
    """Ground truth of a simulated static-hold log (for scoring only)."""

    poses: np.ndarray  # (N, 6) true poses
    tensions: np.ndarray  # (N, n) true tensions [N]
    unstretched: np.ndarray  # (N, n) true unstretched lengths [m]
    geometric: np.ndarray  # (N, n) true geometric lengths l(zeta) [m]
    initial_lengths: np.ndarray  # (n,) l0 at the mean true tension [m]
    compliance: np.ndarray  # (n,) [m/N]
    yaw_offset: float  # [rad] heading of the AHRS reference: yaw reading = yaw - offset
    true_robot: Robot = field(repr=False)
    tension_offsets: np.ndarray | None = None  # (n,) load-cell offsets [N] (with load cells)
    tension_scales: np.ndarray | None = (
        None  # (n,) relative scale errors: tau = (1 + s) tau_true + b
    )


def hold_grid(robot: Robot, holds: int, half_width: float = 0.3,
              z_range: tuple[float, float] = (-0.3, 0.0)) -> np.ndarray:  # fmt: skip
    """Controlled coordinates (holds, 4) of an x-y-z grid about the home pose (8: 2x2x2,
    27: 3x3x3; other counts: the first ``holds`` points of the 3x3x3 grid), yaw 0."""
    side = {8: 2, 27: 3}.get(holds, 3)
    if not 1 <= holds <= side**3:
        raise ConfigurationError(f"holds must be 1..27, got {holds!r}")
    home = np.asarray(robot.home_pose, dtype=float)
    xs = np.linspace(-half_width, half_width, side)
    zs = np.linspace(z_range[1], z_range[0], side)
    pts = [(home[0] + x, home[1] + y, home[2] + z, 0.0) for z, y, x in
           itertools.product(zs, xs, xs)]  # fmt: skip
    return np.array(pts[:holds])


def true_robot(robot: Robot, noise: HoldNoise, rng: np.random.Generator) -> Robot:
    """``robot`` with its pulley points, anchors and COG moved by the errors of ``noise``."""
    pul = robot.pulleys
    p_WD = np.asarray(pul.p_WD) + rng.normal(0.0, noise.pulley_sd, np.shape(pul.p_WD))
    pulleys = dataclasses.replace(pul, p_WD=p_WD)
    pl = robot.platform
    platform = pl.with_mass_properties(pl.p_PG + rng.normal(0.0, noise.cog_sd, 3))
    if noise.anchor_sd > 0:
        model = platform.model  # a copy (with_mass_properties)
        for fid in platform.anchor_ids:
            frame = model.frames[fid]
            placement = frame.placement
            placement.translation = placement.translation + rng.normal(0.0, noise.anchor_sd, 3)
            frame.placement = placement
            model.frames[fid] = frame
        platform = Platform(model, platform.anchor_ids, platform.gravity)
    return Robot(platform, pulleys, robot.orientation.name, controlled=robot.controlled,
                 name=robot.name + "_true", home_pose=robot.home_pose,
                 tension_limits=robot.tension_limits)  # fmt: skip


def _pulling(robot: Robot, c: np.ndarray, guess: np.ndarray | None) -> Equilibrium | None:
    """The equilibrium at the controlled ``c`` if every cable pulls there, else None."""
    for start in ((guess,) if guess is not None else ()) + (None,):
        eq = inverse_geometrico_static(robot, c, guess=start)
        tilt = np.abs(eq.zeta[list(robot.free)]).max() if robot.free else 0.0
        if eq.converged and np.all(eq.tensions > 0) and eq.stable and tilt < MAX_TILT:
            return eq
    return None


def commanded_lengths(robot: Robot, targets: ArrayLike, guesses: ArrayLike | None = None,
                      shrink: float = SHRINK) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Equilibrium poses (K, 6) of ``robot`` at the controlled ``targets`` (K, 4) and their
    lengths (K, n) (inverse geometrico-static problem, from the poses ``guesses`` (K, 6),
    e.g. the nominal robot's, else the default guess). Where no equilibrium has every
    cable pulling, the yaw is changed by :data:`YAW_STEPS` (a tension loop settles at some
    yaw) and the target moved towards the home pose by ``shrink`` (a lab picks reachable
    targets), up to :data:`RETRIES` times; then it raises."""
    poses, lengths = [], []
    home = np.asarray(robot.home_pose, dtype=float)[list(robot.controlled)]
    yaw = list(robot.controlled).index(5) if 5 in robot.controlled else None
    for k, target in enumerate(np.asarray(targets, dtype=float)):
        guess = None if guesses is None else np.asarray(guesses)[k][list(robot.free)]
        eq = None
        for attempt, dyaw in itertools.product(range(RETRIES), YAW_STEPS):
            c = home + shrink**attempt * (target - home)
            if yaw is not None:
                c[yaw] += dyaw
            if (eq := _pulling(robot, c, guess)) is not None:
                break
        if eq is None:
            raise ConvergenceError(f"no pulling equilibrium near the hold target {target.tolist()}")
        poses.append(eq.zeta)
        lengths.append(robot.inverse_kinematics(eq.zeta).lengths)
    return np.array(poses), np.array(lengths)


def hanging_poses(robot: Robot, unstretched: np.ndarray, compliance: np.ndarray,
                  guess: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Equilibrium poses (N, 6) and tensions (N, n) of cables of unstretched lengths
    ``unstretched`` (N, n) stretching ``compliance * tau``: Newton on ``[W; s (l - L -
    c tau)]`` (the direct geometrico-static problem of :mod:`cdpr_pin.statics.direct` with
    stretch) from ``guess`` (6,), one batch."""
    N, n = unstretched.shape
    zeta0 = np.tile(guess, (N, 1))
    tau0, _ = wrench.least_squares_tensions(wrench.pose_terms(robot, zeta0))
    scale = robot.platform.mass * float(np.linalg.norm(robot.platform.gravity))

    def fun(rows: np.ndarray, x: np.ndarray, jacobian: bool) -> object:
        terms = wrench.pose_terms(robot, x[:, :6])
        f = x[:, 6:]
        stretch = terms.lengths - unstretched[rows] - compliance * f
        F = np.concatenate([wrench.residual(terms, f), scale * stretch], axis=1)
        if not jacobian:
            return F
        J = np.zeros((len(x), 6 + n, 6 + n))
        J[:, :6, :6] = wrench.residual_jacobian(robot, terms, f)
        J[:, :6, 6:] = -np.swapaxes(terms.xi, -1, -2)
        J[:, 6:, :6] = scale * terms.J_lengths
        J[:, 6:, 6:] = -scale * np.diag(compliance)[None]
        return F, J

    tol = 1e-9 * scale
    result = newton.damped_newton(fun, np.concatenate([zeta0, tau0], axis=1), tol, 60)
    if not np.all(result.converged) or np.any(result.x[:, 6:] <= 0):
        raise ConvergenceError("the simulated platform found no pulling equilibrium")
    return result.x[:, :6], result.x[:, 6:]


def _hold(robot: Robot, commanded: np.ndarray, compliance: np.ndarray, centre: np.ndarray,
          rng: np.random.Generator, count: int,
          drift: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """Poses, tensions and unstretched lengths of one hold; a drift that would slacken a
    cable (this robot's yaw moves ~20 deg per mm of length) is drawn again at half size."""
    for attempt in range(RETRIES):
        unstretched = commanded + _drift(rng, count, len(commanded), drift * 0.5**attempt)
        try:
            return (*hanging_poses(robot, unstretched, compliance, centre), unstretched)
        except ConvergenceError:
            if attempt == RETRIES - 1:
                raise
    raise AssertionError("unreachable")


def _drift(rng: np.random.Generator, count: int, n: int, size: float) -> np.ndarray:
    """(count, n) drift of the lengths during a hold: a ramp and a random walk, |.| <= size."""
    if count == 1 or size == 0.0:
        return np.zeros((count, n))
    s = np.linspace(0.0, 1.0, count)[:, None]
    walk = np.cumsum(rng.normal(0.0, 1.0, (count, n)), axis=0)
    walk -= walk[0]
    walk /= max(np.abs(walk).max(), 1e-12)
    out = rng.uniform(-0.7, 0.7, n) * s + 0.3 * walk
    return size * out


def simulate_static_holds(robot: Robot, holds: int = 8, samples: int | ArrayLike = 10,
                          seed: int = 0, swivel: str = "incremental", load_cells: bool = True,
                          noise: HoldNoise | None = None, rate: float = 10.0,
                          travel: float = 20.0, half_width: float = 0.3,
                          z_range: tuple[float, float] = (-0.3, 0.0),
                          ) -> tuple[MeasurementLog, HoldTruth]:  # fmt: skip
    """A static-hold log of ``robot`` (module docstring) and its ground truth.

    holds : number of equilibrium poses (8: 2x2x2 grid, 27: 3x3x3).
    samples : samples per hold (an int, or one per hold: 1 allowed) at ``rate`` [Hz].
    swivel : "absolute" (``sigma_i``) or "incremental" (``dsigma_i``) encoders.
    load_cells : write ``tau_i`` columns.
    travel : [s] between the holds. Columns: t, segment (one per hold), sigma_i/dsigma_i,
    l_i (absolute, with the homing offset), tau_i, roll, pitch, yaw.
    """
    if swivel not in SWIVEL_KINDS:
        raise ConfigurationError(f"swivel must be one of {SWIVEL_KINDS}, not {swivel!r}")
    noise = HoldNoise() if noise is None else noise
    rng = np.random.default_rng(seed)
    counts = np.broadcast_to(np.asarray(samples, dtype=int), (holds,))
    if np.any(counts < 1):
        raise ConfigurationError(f"samples per hold must be >= 1, got {samples!r}")
    n = robot.n_cables
    c = noise.compliance * (1.0 + noise.compliance_spread * rng.standard_normal(n))
    targets = hold_grid(robot, holds, half_width, z_range)
    truth_robot, centres, L_cmd = _robot_as_built(robot, targets, noise, rng)
    poses, tau, L_u = _holds(truth_robot, centres, L_cmd, c, counts, noise, rng)
    seg = np.repeat(np.arange(holds), counts)
    t = np.concatenate([k * travel + np.arange(m) / rate for k, m in enumerate(counts)])
    log, yaw_offset, bias, scale = _readings(robot, truth_robot, poses, tau, L_u, seg, t, swivel,
                                      load_cells, noise, rng)  # fmt: skip
    geometric = truth_robot.inverse_kinematics_batch(poses).lengths
    l0 = L_u[0] + c * tau.mean(axis=0)
    truth = HoldTruth(poses, tau, L_u, geometric, l0, c, yaw_offset, truth_robot,
                      bias if load_cells else None,
                      scale - 1.0 if load_cells else None)  # fmt: skip
    return log, truth


def _robot_as_built(robot: Robot, targets: np.ndarray, noise: HoldNoise,
                    rng: np.random.Generator) -> tuple[Robot, np.ndarray, np.ndarray]:  # fmt: skip
    """The true robot, its hold equilibria (K, 6) and commanded lengths (K, n); a robot as
    built that cannot hold the grid is drawn again."""
    nominal, _ = commanded_lengths(robot, targets)
    for attempt in range(RETRIES):
        truth_robot = true_robot(robot, noise, rng)
        try:  # tension-controlled winches reach the equilibrium of the robot as built
            centres, L_cmd = commanded_lengths(truth_robot, targets, nominal)
            return truth_robot, centres, L_cmd
        except ConvergenceError:
            if attempt == RETRIES - 1:
                raise
    raise AssertionError("unreachable")


def _holds(robot: Robot, centres: np.ndarray, L_cmd: np.ndarray, c: np.ndarray,
           counts: np.ndarray, noise: HoldNoise,
           rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """Poses, tensions and unstretched lengths of every row of every hold (stacked)."""
    poses, tau, L_u = [], [], []
    for k, count in enumerate(counts):
        eq_tau = inverse_geometrico_static(robot, centres[k][list(robot.controlled)],
                                           guess=centres[k][list(robot.free)]).tensions  # fmt: skip
        p, f, unstretched = _hold(robot, L_cmd[k] - c * eq_tau, c, centres[k], rng, int(count),
                                  noise.drift)  # fmt: skip
        poses.append(p)
        tau.append(f)
        L_u.append(unstretched)
    return np.vstack(poses), np.vstack(tau), np.vstack(L_u)


def _readings(robot: Robot, truth_robot: Robot, poses: np.ndarray, tau: np.ndarray,
              L_u: np.ndarray, seg: np.ndarray, t: np.ndarray, swivel: str, load_cells: bool,
              noise: HoldNoise,
              rng: np.random.Generator,
              ) -> tuple[MeasurementLog, float, np.ndarray, np.ndarray]:  # fmt: skip
    N, n = L_u.shape
    swivel_true = truth_robot.inverse_kinematics_batch(poses).swivel
    assert swivel_true is not None
    sw = swivel_true + rng.normal(0.0, noise.swivel_sd, (N, n))
    lengths = (
        L_u + rng.normal(0.0, noise.length_offset_sd, n) + rng.normal(0.0, noise.length_sd, (N, n))
    )
    per_hold = rng.normal(0.0, noise.ahrs_hold_sd, (int(seg.max()) + 1, 2))
    rp = poses[:, 3:5] + per_hold[seg] + rng.normal(0.0, noise.ahrs_sd, (N, 2))
    offset = rng.uniform(-np.pi, np.pi) if noise.yaw_offset is None else float(noise.yaw_offset)
    yaw = np.angle(np.exp(1j * (poses[:, 5] - offset + rng.normal(0.0, noise.yaw_sd, N))))
    scale = 1.0 + np.asarray(rng.normal(0.0, noise.load_cell_scale_sd, n), dtype=float)
    bias = np.asarray(rng.normal(0.0, noise.load_cell_bias_sd, n), dtype=float)
    for name, extra in (("load_cell_offset", "bias"), ("load_cell_scale", "scale")):
        value = getattr(noise, name)
        if value is None:
            continue
        if len(value) != n:
            raise ConfigurationError(f"{name} needs {n} values, got {value!r}")
        if extra == "bias":
            bias = bias + np.asarray(value, dtype=float)
        else:
            scale = scale + np.asarray(value, dtype=float)
    tau_meas = scale * tau + bias + rng.normal(0.0, noise.load_cell_sd, (N, n))
    if swivel == "absolute":
        kw = {"swivel": sw}
    else:
        inc = sw - sw[0]
        kw = {"swivel_increments": np.unwrap(inc, axis=0) if N > 1 else inc}
    log = MeasurementLog(
        t=t, segment=seg, roll_pitch=rp, lengths=lengths, yaw=yaw,
        tensions=tau_meas if load_cells else None,
        comments=(f"simulated static holds of robot {robot.name!r}: {int(seg.max()) + 1} holds, "
                  f"{N} samples, {swivel} swivel, load cells {'on' if load_cells else 'off'}",),
        **kw,
    )  # fmt: skip
    return log, offset, bias, scale
