"""Monte Carlo study of ml_dynamic (issue 17) against the kinematic method and the CRB.

Logs: ``cdpr_pin.experiments.run_experiment`` (thesis robot, thesis noise: 0.5 deg uniform
swivel, 4 mm uniform length changes, 0.2 deg Gaussian inclinometers, 100 Hz, 200 samples per
swing) for configs C, D, A and the sensor sets of :data:`SETUPS`; truths with the nominal
mass properties, with the COG moved by 1 mm and the inertia 1 % off (``_perturbed``), or
drawn per seed from the CAD prior :data:`CAD_PRIOR` that the estimator then uses (``_cad``).
Every run: ``calibrate_dynamic`` with COG, inertia and damping estimated, from the kinematic
``ml_inclinometer`` result (itself from the data-only home-pose guess); without swivel
encoders from an l0 guess +-10 mm off. Recorded: l0 errors of both, mass-property errors,
adequacy, times. The Gaussian Cramer-Rao bound of every setup is computed once at the truth
of seed 0 (:func:`cdpr_pin.calibration.dynamic.bounds.cramer_rao`): inertia known, mass
properties estimated (the issue's table, no prior) and with the method's default prior.
Also: the noise-free recovery cases of the tests, a fit with the inertia held at the nominal
value on a 5 % heavier truth (the adequacy check), and the figures.

Writes docs/dynamic_calibration_results.{json,md} and docs/figures/dynamic_calibration_*.png.
Usage: python analysis/dynamic_calibration_study.py [--seeds 10] [--setups C_abs ...]
Tables and figures again from the committed results (resumes; seconds): --seeds 0
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from dynamic_calibration_report import write_report

import cdpr_pin
from cdpr_pin.calibration.dynamic import ESTIMABLE, DynamicOptions, calibrate_dynamic
from cdpr_pin.calibration.dynamic.bounds import cramer_rao, perturbed_robot, prior_draw_robot
from cdpr_pin.experiments import load_config, run_experiment
from cdpr_pin.reporting import progress

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
RESULTS = DOCS / "dynamic_calibration_results.json"
PERTURBATION = {"dp_PG": (1e-3, -1e-3, 1e-3), "inertia_scale": (1.01, 1.01, 0.99)}
# name: (config, log encoders, swivel residuals, inclinometer model, truth); truth "nominal",
# "perturbed" (PERTURBATION) or "prior" (drawn per seed from CAD_PRIOR, which the estimator uses)
SETUPS = {
    "C_abs": ("C", "absolute", "absolute", "ideal", "nominal"),
    "C_inc": ("C", "incremental", "incremental", "ideal", "nominal"),
    "C_noswivel": ("C", "incremental", "none", "ideal", "nominal"),
    "D_abs": ("D", "absolute", "absolute", "ideal", "nominal"),
    "D_inc": ("D", "incremental", "incremental", "ideal", "nominal"),
    "A_inc": ("A", "incremental", "incremental", "ideal", "nominal"),
    "D_abs_perturbed": ("D", "absolute", "absolute", "ideal", "perturbed"),
    "D_inc_perturbed": ("D", "incremental", "incremental", "ideal", "perturbed"),
    "C_abs_perturbed": ("C", "absolute", "absolute", "ideal", "perturbed"),
    "D_abs_accelerometer": ("D", "absolute", "absolute", "accelerometer", "nominal"),
    "C_inc_cad": ("C", "incremental", "incremental", "ideal", "prior"),
    "D_inc_cad": ("D", "incremental", "incremental", "ideal", "prior"),
    "C_abs_cad": ("C", "absolute", "absolute", "ideal", "prior"),
}
# A CAD model's mass properties as a prior of realistic width: COG sd 2 mm per axis, second
# moments of the mass sd 4 % (principal inertias ~3 %); the truth of every seed is a draw.
CAD_PRIOR = {"cog_prior_sd": 2e-3, "inertia_prior_sd": 0.04}
TARGETS = {"C_abs": 0.8, "D_abs": 0.8, "C_inc": 1.5, "D_inc": 1.5, "A_inc": 6.0}  # [mm]
TARGETS.update({f"{k}_cad": v for k, v in TARGETS.items() if f"{k}_cad" in SETUPS})
BOUND_FACTOR = 1.5  # the other setups: within 1.5 x the CRB's expected median
NO_SWIVEL_GUESS = 0.01  # [m] uniform amplitude of the l0 guess error without swivel encoders


def make_log(robot, setup, seed):
    config, encoders, _, incl, truth_kind = SETUPS[setup]
    cfg = load_config(config)
    if incl == "accelerometer":
        cfg = replace(cfg, sensors=replace(cfg.sensors, inclinometer_model="accelerometer"))
    truth_robot = robot
    if truth_kind == "perturbed":
        truth_robot = perturbed_robot(robot, **PERTURBATION)
    elif truth_kind == "prior":  # its own stream, independent of the noise of the seed
        truth_robot = prior_draw_robot(robot, **CAD_PRIOR, rng=np.random.default_rng(2000 + seed))
    log, truth = run_experiment(truth_robot, cfg, seed=seed, encoders=encoders)
    return log, truth, truth_robot


def options_for(setup, **extra) -> DynamicOptions:
    _, _, swivel, incl, truth_kind = SETUPS[setup]
    prior = CAD_PRIOR if truth_kind == "prior" else {}
    return DynamicOptions(swivel=swivel, inclinometer=incl, **{**prior, **extra})


def _mm(x):
    return None if x is None else (np.asarray(x) * 1e3).tolist()


def run(robot, setup, seed) -> dict:
    """One Monte Carlo run (module docstring)."""
    log, truth, truth_robot = make_log(robot, setup, seed)
    l0 = truth.initial_lengths
    guess = None
    if SETUPS[setup][2] == "none":
        rng = np.random.default_rng(1000 + seed)
        guess = l0 + rng.uniform(-NO_SWIVEL_GUESS, NO_SWIVEL_GUESS, robot.n_cables)
    wall, cpu = time.perf_counter(), time.process_time()
    res = calibrate_dynamic(robot, log, guess, options=options_for(setup))
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    pl = truth_robot.platform
    return {
        "setup": setup,
        "seed": seed,
        "dyn_error_mm": _mm(res.dynamic_lengths - l0),
        "reported_error_mm": _mm(res.initial_lengths - l0),
        "dyn_std_mm": _mm(res.dynamic_lengths_std),
        "kin_error_mm": None if res.kinematic_lengths is None else _mm(res.kinematic_lengths - l0),
        "guess_error_mm": None if guess is None else _mm(guess - l0),
        "truth_cog_offset_mm": _mm(pl.p_PG - robot.platform.p_PG),
        "truth_inertia_offset_pct": (
            100 * (np.diag(pl.I_G) / np.diag(robot.platform.I_G) - 1)
        ).tolist(),
        "cog_error_mm": _mm(res.p_PG - pl.p_PG),
        "inertia_error_pct": (100 * (np.diag(res.I_G) / np.diag(pl.I_G) - 1)).tolist(),
        "physical": bool(_physical(res.I_G)),
        "weak": [sorted(w["components"]) for w in res.weak_directions],
        "damping": res.damping,
        "ok": res.ok,
        "converged": res.converged,
        "fallback": res.fallback,
        "status": res.status,
        "iterations": res.iterations,
        "adequacy": res.adequacy.to_dict(),
        "modes": None if res.modes is None else res.to_dict()["modes"],
        "wall_s": wall,
        "cpu_s": cpu,
        "kinematic_s": res.elapsed_kinematic,
    }


def _physical(I_G) -> bool:
    m = np.linalg.eigvalsh(I_G)
    return m.min() > 0 and 2 * m.max() < m.sum()


def bound(robot, setup) -> dict:
    """CRB at the truth of seed 0: inertia known / mass properties estimated (no prior, the
    issue's table) / with the method's default prior / with CAD_PRIOR (its setups)."""
    log, truth, truth_robot = make_log(robot, setup, 0)
    no_prior = {"cog_prior_sd": None, "inertia_prior_sd": None}
    cases = [
        ("inertia_known", (), no_prior),
        ("mass_estimated", ESTIMABLE, no_prior),
        (
            "mass_estimated_prior",
            ESTIMABLE,
            {**no_prior, "inertia_prior_sd": DynamicOptions().inertia_prior_sd},
        ),
    ]
    if SETUPS[setup][4] == "prior":
        cases.append(("mass_estimated_cad", ESTIMABLE, CAD_PRIOR))
    out = {}
    for label, estimate, prior in cases:
        opt = options_for(setup, **prior)
        c = cramer_rao(robot, truth_robot, log, truth, estimate, opt)
        out[label] = {
            "sd_max_mm": float(c["sd"].max() * 1e3),
            "median_max_mm": 1e3 * c["median_max"],
        }
    return out


PRIOR_SWEEP = tuple((c * 1e-3, 0.04) for c in (2.0, 1.0, 0.5, 0.2, 0.1, 0.05, 0.02)) + tuple(
    (2e-3, i) for i in (0.02, 0.01, 0.005)
)  # (COG sd [m], second-moment sd) of the CRB sweep


def prior_sweep(robot, setup="C_inc") -> list:
    """CRB expected median of ``setup`` (truth of seed 0) against the width of the mass-
    property prior: how well must they be known for the target?"""
    log, truth, truth_robot = make_log(robot, setup, 0)
    rows = []
    for cog_sd, inertia_sd in PRIOR_SWEEP:
        opt = options_for(setup, cog_prior_sd=cog_sd, inertia_prior_sd=inertia_sd)
        c = cramer_rao(robot, truth_robot, log, truth, ESTIMABLE, opt)
        rows.append({"setup": setup, "cog_prior_sd_mm": 1e3 * cog_sd,
                     "inertia_prior_sd": inertia_sd, "sd_max_mm": float(c["sd"].max() * 1e3),
                     "median_max_mm": 1e3 * c["median_max"]})  # fmt: skip
    return rows


def noise_free(robot) -> list:
    """The noise-free recovery cases of tests/test_calibration_dynamic.py, with their errors."""
    truth_robot = perturbed_robot(robot, [1e-3, -1e-3, 1e-3], [1.01, 0.99, 1.02])
    cfg = load_config("C")
    sensors = replace(cfg.sensors, swivel_error=0.0, length_error=0.0, inclinometer_sd=0.0)
    cfg = replace(cfg, centres=cfg.centres[:4], samples_per_swing=np.full(4, 60), sensors=sensors)
    pl, rows = truth_robot.platform, []
    for encoders, swivel, guess_mm in (("absolute", "absolute", 0.0),
                                       ("incremental", "incremental", 0.0),
                                       ("absolute", "none", 3.0)):  # fmt: skip
        log, truth = run_experiment(truth_robot, cfg, encoders=encoders)
        opt = DynamicOptions(swivel=swivel, substeps=3, windows=(None,), cost_tolerance=0.0,
                             max_iterations=40, inertia_prior_sd=None)  # fmt: skip
        guess = truth.initial_lengths + guess_mm * 1e-3 * np.array([1, -1, 1, -1])
        res = calibrate_dynamic(robot, log, guess if guess_mm else None, options=opt)
        rows.append({
            "swivel": swivel,
            "l0_error_m": float(np.abs(res.dynamic_lengths - truth.initial_lengths).max()),
            "cog_error_m": float(np.abs(res.p_PG - pl.p_PG).max()),
            "inertia_rel_error": float(np.abs(np.diag(res.I_G) / np.diag(pl.I_G) - 1).max()),
            "products_error": float(np.abs(res.I_G - np.diag(np.diag(res.I_G))).max()),
            "damping": res.damping,
            "iterations": res.iterations,
            "status": res.status,
        })  # fmt: skip
    return rows


def adequacy_case(robot) -> dict:
    """Config C, truth inertia + 5 %: mass properties estimated vs inertia held nominal."""
    truth_robot = perturbed_robot(robot, (0.0, 0.0, 0.0), (1.05, 1.05, 1.05))
    log, truth = run_experiment(truth_robot, "C", seed=0, encoders="absolute")
    good = calibrate_dynamic(robot, log, options=DynamicOptions(modes=False))
    held = calibrate_dynamic(
        robot, log, good.kinematic, estimate=(), options=DynamicOptions(modes=False)
    )
    out = {}
    for name, res in (("estimated", good), ("held", held)):
        r = res.residuals[1]  # segment 1
        out[name] = {
            "adequacy": res.adequacy.to_dict(),
            "fallback": res.fallback,
            "status": res.status,
            "dyn_error_mm": _mm(res.dynamic_lengths - truth.initial_lengths),
            "reported_error_mm": _mm(res.initial_lengths - truth.initial_lengths),
            "roll_residual": r[:, res.channels.index("roll")].tolist(),
            "swivel_residual": r[:, 0].tolist(),
        }
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--setups", nargs="+", default=list(SETUPS), choices=list(SETUPS))
    ap.add_argument("--out", default=str(RESULTS))
    args = ap.parse_args(argv)
    robot = cdpr_pin.thesis_robot()
    path = Path(args.out)
    data = json.loads(path.read_text()) if path.exists() else {}
    for key, value in (("runs", []), ("bounds", {})):
        data.setdefault(key, value)
    done = {(r["setup"], r["seed"]) for r in data["runs"]}
    todo = [(s, k) for s in args.setups for k in range(args.seeds) if (s, k) not in done]
    for i, (setup, seed) in enumerate(todo):
        data["runs"].append(run(robot, setup, seed))
        if setup not in data["bounds"]:
            data["bounds"][setup] = bound(robot, setup)
        path.write_text(json.dumps(data, indent=1))
        progress(i + 1, len(todo), "dynamic calibration study")
    if args.seeds and "noise_free" not in data:
        data["noise_free"] = noise_free(robot)
    if (
        args.seeds
        and "prior_sweep" not in data
        and any(SETUPS[s][4] == "prior" for s in args.setups)
    ):
        data["prior_sweep"] = prior_sweep(robot)
    if args.seeds and "adequacy" not in data:
        data["adequacy"] = adequacy_case(robot)
    path.write_text(json.dumps(data, indent=1))
    data["cad_prior"] = CAD_PRIOR
    print(write_report(data, robot, TARGETS, BOUND_FACTOR))
    return 0


if __name__ == "__main__":
    sys.exit(main())
