"""Jacobians of the maximum-likelihood calibration model against central differences:
pose block A (lengths, swivel, inclinometer, AHRS yaw) and the compact global block B (l0,
sigma0, segment changes, compliance, inclinometer mount and lag, yaw offset), on the thesis
robot and on the offset robot (pulley radius > 0)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import cdpr_pin
from cdpr_pin.calibration import SensorModel
from cdpr_pin.calibration.data import build_data
from cdpr_pin.calibration.model import Problem
from cdpr_pin.calibration.options import CalibrationOptions, make_layout, start_sd
from cdpr_pin.experiments.runner import load_config, run_experiment

EPS = 1e-6


@pytest.fixture(scope="module", params=["thesis", "offset"])
def problem(request):
    robot = cdpr_pin.embedded_robot(request.param)
    config = load_config("C")
    sensors = replace(config.sensors, load_cell_sd=0.5)
    config = replace(config, samples_per_swing=np.full(config.n_segments, 12), sensors=sensors,
                     centres=config.centres if request.param == "thesis" else None)  # fmt: skip
    if request.param != "thesis":
        from cdpr_pin.app.demo import workspace_step
        from cdpr_pin.experiments.runner import workspace_config

        ws, _ = workspace_step(robot)
        config = replace(workspace_config(robot, ws), sensors=sensors)
        config = replace(config, samples_per_swing=np.full(config.n_segments, 12))
    log, truth = run_experiment(robot, config, seed=0)
    rng = np.random.default_rng(0)
    yaw = truth.zeta[:, 5] + rng.normal(0, 0.01, log.n_samples)
    log = replace(log, yaw=yaw)
    model = SensorModel(estimate_mount=3, estimate_lag=True)
    data = build_data(log, None, model)
    layout = make_layout(robot, data, model, CalibrationOptions(compliance=True))
    sd, _, _ = start_sd(data, model)
    pr = Problem(robot, data, layout, sd, mount0=model.mount, lag0=model.lag)
    g = np.zeros(layout.size)
    values = layout.unpack(g)
    values["l0"] = truth.initial_lengths
    for name in values:
        if name != "l0":
            values[name] = values[name] + rng.normal(0, 1e-3, np.shape(values[name]))
    return pr, layout.pack(values), truth.zeta + rng.normal(0, 1e-3, truth.zeta.shape)


def test_layout_has_every_nuisance(problem):
    pr, _, _ = problem
    names = set(pr.layout.slices())
    assert {"l0", "sigma0", "compliance", "mount", "lag", "yaw_offset"} <= names


def test_pose_jacobian_matches_central_differences(problem):
    pr, g, poses = problem
    _, A, _ = pr.evaluate(poses, g)
    num = np.zeros_like(A)
    for j in range(6):
        d = np.zeros(6)
        d[j] = EPS
        num[:, :, j] = (pr.evaluate(poses + d, g, jacobians=False)
                        - pr.evaluate(poses - d, g, jacobians=False)) / (2 * EPS)  # fmt: skip
    valid = pr.data.valid
    np.testing.assert_allclose(A[valid], num[valid], atol=2e-6)


def test_global_jacobian_matches_central_differences(problem):
    pr, g, poses = problem
    _, _, B = pr.evaluate(poses, g)
    cols = pr.columns  # (N, q): the global index of every compact column
    valid = pr.data.valid
    names = pr.layout.names()
    assert len(g) == pr.layout.size
    dummy = cols == len(g)  # segment 0 has no change: its compact columns must be zero
    assert np.all(B[dummy.nonzero()[0], :, dummy.nonzero()[1]] == 0.0)
    for c in np.unique(cols[~dummy]):
        label = names[c] if c < len(names) else f"segment change {c - len(names)}"
        d = np.zeros_like(g)
        d[c] = EPS
        num = (pr.evaluate(poses, g + d, jacobians=False)
               - pr.evaluate(poses, g - d, jacobians=False)) / (2 * EPS)  # fmt: skip
        ana = np.zeros_like(num)
        for k, j in zip(*np.nonzero(cols == c)):
            ana[k] += B[k, :, j]
        np.testing.assert_allclose(ana[valid], num[valid], atol=2e-6,
                                   err_msg=label)  # fmt: skip


def test_global_jacobian_alone_equals_evaluate(problem):
    """:meth:`Problem.global_jacobian` (used by ``linearize`` after a pose solve, from the
    rotations only) gives the B of :meth:`Problem.evaluate`."""
    pr, g, poses = problem
    rows = np.arange(1, len(poses), 2)
    _, _, B = pr.evaluate(poses[rows], g, rows=rows)
    np.testing.assert_allclose(pr.global_jacobian(poses[rows], g, rows=rows), B,
                               rtol=1e-12, atol=1e-12)  # fmt: skip


def test_batched_pose_solves_match_numpy():
    """The batched 6 x 6 solves of the Schur steps (component-wise, :mod:`cdpr_pin.dk.small`,
    at >= ``SPD_MIN_BLOCKS`` blocks) against ``np.linalg``; a singular block falls back."""
    from cdpr_pin.calibration import schur

    rng = np.random.default_rng(3)
    A = rng.normal(size=(300, 11, 6))
    H = np.swapaxes(A, 1, 2) @ A
    b = rng.normal(size=(300, 6))
    assert len(H) >= schur.SPD_MIN_BLOCKS
    np.testing.assert_allclose(schur.batched_solve(H, b),
                               np.linalg.solve(H, b[..., None])[..., 0],
                               rtol=1e-9, atol=1e-12)  # fmt: skip
    M = H + (
        schur.TIKHONOV * np.trace(H, axis1=1, axis2=2)[:, None, None] + schur.TIKHONOV
    ) * np.eye(6)
    np.testing.assert_allclose(schur.batched_inverse(H), np.linalg.inv(M), rtol=1e-9, atol=1e-12)
    H[7] = 0.0  # singular: the component-wise solve gives NaN, np.linalg's fallback serves
    x = schur.batched_solve(H, b)
    assert np.isfinite(x[np.arange(300) != 7]).all()
