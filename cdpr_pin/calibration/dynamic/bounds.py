"""Simulated truths and Cramer-Rao bounds of the dynamic self-calibration.

* :func:`perturbed_robot`: the robot with other mass properties (the "truth" of a study
  whose estimator starts from the nominal ones);
* :func:`prior_draw_robot`: the robot with mass properties drawn from the estimator's
  Gaussian prior about the nominal ones (a truth that the prior describes, not equals);
* :func:`true_estimate`: the estimator's unknowns at the truth of a simulated experiment
  (true initial states from :func:`cdpr_pin.simulation.initial_state`, lengths, mass
  properties), in the chart of :mod:`.chart`;
* :func:`cramer_rao`: the Gaussian Cramer-Rao bound of the globals from the tangent-equation
  Jacobian at the truth: sd of l0 and the expected median of the largest |l0 error|.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from cdpr_pin.calibration.dynamic import solver
from cdpr_pin.calibration.dynamic.body import (
    inertia_from_parameters,
    inertia_parameters,
    inertia_prior_sds,
)
from cdpr_pin.calibration.dynamic.chart import make_chart
from cdpr_pin.calibration.dynamic.problem import ESTIMABLE, DynamicOptions, make_layout, swing_data
from cdpr_pin.calibration.dynamic.residuals import DynamicModel, Estimate
from cdpr_pin.calibration.problem import NoiseModel
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.model.robot import Robot
from cdpr_pin.simulation import initial_state

if TYPE_CHECKING:
    from collections.abc import Sequence

    from numpy.typing import ArrayLike

    from cdpr_pin.experiments.logs import MeasurementLog
    from cdpr_pin.experiments.truth import GroundTruth


def perturbed_robot(
    robot: Robot,
    dp_PG: ArrayLike = (0.0, 0.0, 0.0),
    inertia_scale: ArrayLike = (1.0, 1.0, 1.0),
) -> Robot:
    """Copy of ``robot`` whose COG is moved by ``dp_PG`` (3,) [m] (platform axes) and whose
    inertia about the COG is ``diag(s) I_G`` symmetrized, ``s = inertia_scale`` (3,)."""
    pl = robot.platform
    I_G = np.diag(inertia_scale) @ pl.I_G
    return _with_mass_properties(robot, pl.p_PG + np.asarray(dp_PG, dtype=float), I_G)


def prior_draw_robot(
    robot: Robot, cog_prior_sd: float, inertia_prior_sd: float, rng: np.random.Generator
) -> Robot:
    """Copy of ``robot`` with mass properties drawn from the Gaussian prior that
    ``DynamicOptions(cog_prior_sd=..., inertia_prior_sd=...)`` puts about its nominal ones:
    COG + N(0, cog_prior_sd^2) per axis [m]; log-Cholesky inertia parameters + N(0, sd^2)
    with the sd of :func:`~.body.inertia_prior_sds` (every draw is a physical inertia)."""
    for name, value in (("cog_prior_sd", cog_prior_sd), ("inertia_prior_sd", inertia_prior_sd)):
        if not (np.isfinite(value) and value > 0):
            raise ConfigurationError(f"prior_draw_robot: {name} must be > 0, got {value!r}")
    pl = robot.platform
    params = inertia_parameters(pl.I_G, "nominal platform inertia")
    params = params + rng.normal(0.0, inertia_prior_sds(params, inertia_prior_sd))
    p_PG = np.asarray(pl.p_PG, dtype=float) + rng.normal(0.0, cog_prior_sd, 3)
    return _with_mass_properties(robot, p_PG, inertia_from_parameters(params))


def _with_mass_properties(robot: Robot, p_PG: np.ndarray, I_G: np.ndarray) -> Robot:
    platform = robot.platform.with_mass_properties(p_PG, I_G)
    return Robot(
        platform,
        robot.pulleys,
        robot.orientation.name,
        controlled=robot.controlled,
        name=robot.name + "_perturbed",
        home_pose=robot.home_pose,
        tension_limits=robot.tension_limits,
        urdf_path=robot.urdf_path,
    )


def true_states(true_robot: Robot, truth: GroundTruth) -> np.ndarray:
    """True initial states (K, 13) of the swings of a ``run_experiment`` ground truth."""
    fv = truth.metadata["free_velocity"]
    out = []
    for centre, L in zip(truth.centres, truth.segment_lengths):
        s = initial_state(true_robot, centre, fv, locked_lengths=L)
        out.append(np.concatenate([s.q, s.v_body]))
    return np.array(out)


def true_estimate(model: DynamicModel, true_robot: Robot, truth: GroundTruth) -> Estimate:
    """The estimator's unknowns at the truth (charts centred at the true initial states)."""
    x0 = true_states(true_robot, truth)
    chart = make_chart(model.cables, x0, model.W)
    K, n = truth.segment_lengths.shape
    pl = true_robot.platform
    return Estimate(
        chart,
        chart.velocity_coordinates(x0[:, 7:]),
        np.zeros((K, n)),
        truth.length_changes.copy(),
        truth.initial_lengths.copy(),
        truth.swivel_0.copy() if model.layout.has_sigma0 else None,
        np.array(pl.p_PG, dtype=float),
        inertia_parameters(pl.I_G, "true platform inertia"),
        0.0,
    )


def cramer_rao(
    robot: Robot,
    true_robot: Robot,
    log: MeasurementLog,
    truth: GroundTruth,
    estimate: Sequence[str] = ESTIMABLE,
    options: DynamicOptions | None = None,
    noise: NoiseModel | None = None,
    draws: int = 20_000,
    seed: int = 0,
) -> dict:
    """Gaussian CRB of the globals at the truth (priors of ``options`` included; the bound
    of the issue has none: ``DynamicOptions(inertia_prior_sd=None)``).

    Returns {"sd" (n,) [m] of l0, "cov" (n, n), "median_max" [m] (expected median of the
    largest |l0 error|, ``draws`` Gaussian draws), "covariance" of all globals,
    "cost_at_truth"}.
    """
    options = (options or DynamicOptions(inertia_prior_sd=None)).resolved(log)
    noise = noise or NoiseModel()
    data = swing_data(log, options, robot.n_cables)
    layout = make_layout(options, estimate, robot.n_cables, data.n_swings)
    model = DynamicModel(robot, data, options, layout, noise)
    lin = model.linearize(true_estimate(model, true_robot, truth))
    cov = np.linalg.inv(solver.reduced_information(solver.normal_equations(model, lin)))
    sl = layout.global_slices()["l0"]
    cov_l0 = cov[sl, sl]
    rng = np.random.default_rng(seed)
    e = rng.multivariate_normal(np.zeros(len(cov_l0)), cov_l0, size=draws)
    return {
        "sd": np.sqrt(np.diag(cov_l0)),
        "cov": cov_l0,
        "median_max": float(np.median(np.abs(e).max(axis=1))),
        "covariance": cov,
        "cost_at_truth": lin.cost,
    }
