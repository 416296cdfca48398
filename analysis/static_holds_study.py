"""Static-hold self-calibration of IRMA4U on simulated experiments (issue 16).

Simulates 8 and 27 equilibrium holds (``cdpr_pin.experiments.static_holds``, 5-30 samples
per hold at 10 Hz, IRMA4U noise and model errors) with absolute and incremental swivel
encoders, with and without load cells, and calibrates each log from the defaults
(``calibrate(robot, log)``, the path of ``cdpr calibrate LOG --robot-json robot.json``).
Writes ``analysis/results/static_holds.{md,json}``: per case the worst l0 error over the
seeds, the median, how many runs have every cable within 2 reported sd, and flags.

    CDPR_REAL_DATA=<IRMA4U FreeMotion02 folder> python analysis/static_holds_study.py
        [--seeds 10] [--first-seed 0] [--cases 8:absolute:lc ...] [--merge earlier.json ...]

A case ``HOLDS:SWIVEL:lc|lcreal|nolc[:cont]``; ``lcreal``: load cells with the per-cable
offsets of the real IRMA4U (``REAL_LOAD_CELL_OFFSET``, analysis/load_cells_real.py);
``lcscale``: the same misfit as per-cable scale errors (``REAL_LOAD_CELL_SCALE``);
``:scales`` estimates the load-cell scales too (``CalibrationOptions(tension_scales=True)``);
``:nooffsets`` calibrates without estimating the load-cell offsets
(``CalibrationOptions(tension_offsets=False)``, the behaviour before them); ``:cont``
calibrates the same holds given as one continuous log
(``cdpr_pin.experiments.continuous_holds``: transit rows, one segment id, stale AHRS rows,
NaN, jitter), which the hold finder cuts.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings
from pathlib import Path

import numpy as np

import cdpr_pin
from cdpr_pin.calibration import CalibrationOptions, calibrate
from cdpr_pin.experiments.continuous_holds import continuous_log
from cdpr_pin.experiments.static_holds import (
    REAL_LOAD_CELL_OFFSET,
    REAL_LOAD_CELL_SCALE,
    HoldNoise,
    simulate_static_holds,
)

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "analysis" / "results"
DEFAULT_DATA = ROOT.parent.parent / "shared" / "data" / "irma4u_freemotion02"
CASES = [f"{h}:{s}:{lc}" for h in (8, 27) for s in ("absolute", "incremental")
         for lc in ("lc", "nolc")]  # fmt: skip


def robot() -> cdpr_pin.Robot:
    folder = Path(os.environ.get("CDPR_REAL_DATA", DEFAULT_DATA))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the IRMA4U pulley-frame warning (docs/bologna_json.md)
        return cdpr_pin.load_grab_json(folder / "robot.json")


def run_case(rob: cdpr_pin.Robot, case: str, seed: int) -> dict:
    holds, swivel, lc, *kind = case.split(":")
    rng = np.random.default_rng(1000 + seed)
    samples = rng.integers(5, 31, int(holds))
    noise = HoldNoise(
        load_cell_offset=REAL_LOAD_CELL_OFFSET if lc == "lcreal" else None,
        load_cell_scale=REAL_LOAD_CELL_SCALE if lc == "lcscale" else None,
    )
    log, truth = simulate_static_holds(rob, int(holds), samples, seed=seed, swivel=swivel,
                                       load_cells=lc != "nolc", noise=noise)  # fmt: skip
    expected = truth.initial_lengths
    if "cont" in kind:  # one continuous log: transit, stale AHRS rows, NaN, jitter
        holds_log = log
        log, _, _ = continuous_log(holds_log, seed=seed)
        L = np.asarray(log.lengths)  # l0 at the first reading of every cable
        first = L[np.argmax(np.isfinite(L), axis=0), np.arange(L.shape[1])]
        expected = expected + first - holds_log.lengths[0]
    t0 = time.process_time()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        opts = CalibrationOptions(
            tension_offsets=False if "nooffsets" in kind else None,
            tension_scales="scales" in kind,
        )
        res = calibrate(rob, log, options=opts)
    cpu = time.process_time() - t0
    err = res.initial_lengths - expected
    z = np.abs(err) / res.initial_lengths_std
    return {"case": case, "seed": seed, "samples": int(log.n_samples), "ok": bool(res.ok),
            "converged": bool(res.converged), "iterations": int(res.iterations),
            "error_mm": (1e3 * err).tolist(), "sd_mm": (1e3 * res.initial_lengths_std).tolist(),
            "max_error_mm": float(1e3 * np.abs(err).max()), "max_z": float(z.max()),
            "covered": bool(np.all(z <= 2.0)), "cpu_s": cpu, "status": res.status,
            "warnings": len(caught), "statics": "force_x" in res.extra["sensor_sd"],
            "holds": res.extra.get("holds", {}).get("describe", "")}  # fmt: skip


LOAD_CELLS = {
    "lc": "yes",
    "lcreal": "real offsets",
    "lcscale": "real as scale errors",
    "nolc": "no",
}


def table(rows: list[dict]) -> str:
    out = [
        "| holds | swivel | load cells | runs | ok | worst l0 error [mm] | median max "
        "error [mm] | median max sd [mm] | all cables within 2 sd | worst error/sd | "
        "median CPU [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for case in dict.fromkeys(r["case"] for r in rows):
        rs = [r for r in rows if r["case"] == case]
        h, s, lc, *kind = case.split(":")
        h = f"{h} (one continuous log)" if "cont" in kind else h
        lc_text = LOAD_CELLS[lc] + (", offsets not estimated" if "nooffsets" in kind else "")
        lc_text += ", scales estimated" if "scales" in kind else ""
        mx = [r["max_error_mm"] for r in rs]
        sd = [max(r["sd_mm"]) for r in rs]
        out.append(
            f"| {h} | {s} | {lc_text} | {len(rs)} | "
            f"{sum(r['ok'] for r in rs)} | {max(mx):.2f} | {np.median(mx):.2f} | "
            f"{np.median(sd):.2f} | {sum(r['covered'] for r in rs)} of {len(rs)} | "
            f"{max(r['max_z'] for r in rs):.2f} | {np.median([r['cpu_s'] for r in rs]):.1f} |"
        )
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--merge", nargs="*", default=(), help="JSON files of earlier runs to add")
    ap.add_argument("--cases", nargs="+", default=CASES)
    ap.add_argument("--out", default=str(OUT / "static_holds"))
    args = ap.parse_args()
    rob = robot()
    rows: list[dict] = [r for f in args.merge for r in json.loads(Path(f).read_text())]
    for seed in range(args.first_seed, args.seeds):  # seed-major: a partial run covers every case
        for case in args.cases:
            rows.append(run_case(rob, case, seed))
            r = rows[-1]
            print(f"{case} seed {seed}: max error {r['max_error_mm']:.2f} mm, error/sd "
                  f"{r['max_z']:.2f}, ok {r['ok']}, {r['cpu_s']:.1f} s", flush=True)  # fmt: skip
            md = write(rows, args.out, args.seeds)
    print(md)


def write(rows: list[dict], out: str, seeds: int) -> str:
    """The markdown table and the JSON of ``rows`` (rewritten after every run)."""
    md = (
        "Static-hold self-calibration of IRMA4U, simulated (analysis/static_holds_study.py, "
        f"up to {seeds} seeds per case, 5-30 samples per hold, defaults)\n\n" + table(rows)
    )
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out + ".md").write_text(md + "\n")
    Path(out + ".json").write_text(json.dumps(rows, indent=1) + "\n")
    return md


if __name__ == "__main__":
    main()
