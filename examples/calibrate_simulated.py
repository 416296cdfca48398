"""
Self-calibration of the initial cable lengths from a simulated experiment
=========================================================================

Simulate a free-swing experiment, calibrate the initial cable lengths, score the result.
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
from cdpr_pin.experiments.runner import load_config, run_experiment
from cdpr_pin.experiments.truth import score_initial_lengths


def report(name, result, truth):
    """Print the largest l0 error of ``result``; return the per-cable errors [mm]."""
    score = score_initial_lengths(truth, result.initial_lengths)
    print(
        f"{name:<40} max |l0 error| = {score['max_abs_error'] * 1e3:7.2f} mm "
        f"({score['max_abs_percent']:.3f} %), std <= {result.initial_lengths_std.max() * 1e3:6.2f}"
        f" mm, converged: {result.converged}, {result.elapsed:.1f} s"
    )
    return score["error"] * 1e3


def plot(errors):
    """Bar chart of the per-cable l0 errors of every run [mm]."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    width = 0.8 / len(errors)
    for k, (name, err) in enumerate(errors.items()):
        ax.bar(
            np.arange(1, len(err) + 1) + (k - (len(errors) - 1) / 2) * width, err, width, label=name
        )
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlabel("cable i")
    ax.set_ylabel("l0 estimate - true [mm]")
    ax.set_xticks(np.arange(1, len(err) + 1))
    ax.legend(fontsize=7)
    fig.tight_layout()


def main():
    ap = argparse.ArgumentParser(description="simulate, calibrate and score (thesis Ch. 3)")
    ap.add_argument("--config", default="C")
    ap.add_argument("--samples", type=int, default=100, help="samples per swing")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    errors = {}
    robot = cdpr_pin.thesis_robot()
    config = load_config(args.config)
    config = replace(config, samples_per_swing=np.full(config.n_segments, args.samples))
    for encoders in ("incremental", "absolute"):
        log, truth = run_experiment(robot, config, seed=args.seed, encoders=encoders)
        print(f"\nConfig {args.config}, {encoders} swivel encoders: {log.n_samples} samples")
        print("true l0 [mm]:", np.round(truth.initial_lengths * 1e3, 2))
        thesis = "swivel_inclinometer" if encoders == "incremental" else "absolute_swivel"
        # the thesis's protocol: its algorithms start from a guess 10 % off the true lengths
        res = calibrate(robot, log, thesis, initial_lengths=1.1 * truth.initial_lengths)
        errors[f"thesis {thesis}"] = report(f"thesis {thesis} (10 % off guess)", res, truth)
        res = calibrate(robot, log)  # best method for the columns, data-only guess
        errors[f"improved {res.method} ({encoders})"] = report(f"improved {res.method}", res, truth)
    plot(errors)


if __name__ == "__main__":
    main()
