"""Simulate a free-swing experiment, calibrate the initial cable lengths, score the result.

Runs Config C of the thesis (six swing centres) on the thesis robot with the thesis sensor
noise, once with incremental and once with absolute swivel encoders, and compares the
published algorithm of Sec. 3.3 (incremental swivel + inclinometers, 10 % off guess) with
the improved maximum-likelihood formulation (data-only guess). Small by default
(``--samples 100`` per swing, < 1 min); ``--samples 200`` is the thesis's size.

Usage: python examples/calibrate_simulated.py [--config C] [--samples 100] [--seed 0]
"""

import argparse
from dataclasses import replace

import numpy as np

import cdpr_pin
from cdpr_pin.calibration import calibrate
from cdpr_pin.experiments import load_config, run_experiment
from cdpr_pin.truth import score_initial_lengths


def report(name, result, truth):
    score = score_initial_lengths(truth, result.initial_lengths)
    print(
        f"{name:<40} max |l0 error| = {score['max_abs_error'] * 1e3:7.2f} mm "
        f"({score['max_abs_percent']:.3f} %), std <= {result.initial_lengths_std.max() * 1e3:6.2f}"
        f" mm, converged: {result.converged}, {result.elapsed:.1f} s"
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="C")
    ap.add_argument("--samples", type=int, default=100, help="samples per swing")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    robot = cdpr_pin.thesis_robot()
    config = load_config(args.config)
    config = replace(config, samples_per_swing=np.full(config.n_segments, args.samples))
    for encoders in ("incremental", "absolute"):
        log, truth = run_experiment(robot, config, seed=args.seed, encoders=encoders)
        print(f"\nConfig {args.config}, {encoders} swivel encoders: {log.n_samples} samples")
        print("true l0 [mm]:", np.round(truth.initial_lengths * 1e3, 2))
        thesis = "swivel_inclinometer" if encoders == "incremental" else "absolute_swivel"
        res = calibrate(robot, log, thesis, initial_lengths=1.1 * truth.initial_lengths)
        report(f"thesis {thesis} (10 % off guess)", res, truth)
        res = calibrate(robot, log)  # best method for the columns, data-only guess
        report(f"improved {res.method}", res, truth)


if __name__ == "__main__":
    main()
