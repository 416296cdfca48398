"""Tables and figures of the dynamic calibration study (from its JSON results).

Used by analysis/dynamic_calibration_study.py; writes docs/dynamic_calibration_results.md and
docs/figures/dynamic_calibration_{l0_errors,validation_D,adequacy}.png.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from dynamic_calibration_prior import is_prior_setup, prior_section
from dynamic_calibration_real_report import real_section

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
FIGURES = DOCS / "figures"


def _max_abs(values) -> float:
    return float(np.abs(values).max())


def _median(values) -> float:
    return float(np.median(values)) if len(values) else float("nan")


def main_setups(data) -> list[str]:
    """The setups of the main table (the CAD-prior ones have their own section)."""
    setups = dict.fromkeys(r["setup"] for r in data["runs"])
    return [s for s in setups if not is_prior_setup(data["bounds"], s)]


def target_of(setup, bounds, targets, factor) -> tuple[float, str]:
    """(target [mm], how it is set) of a setup: the issue's, or ``factor`` x the CRB."""
    if setup in targets:
        return targets[setup], f"<= {targets[setup]:g}"
    value = factor * bounds[setup]["mass_estimated"]["median_max_mm"]
    return value, f"<= {value:.2f} ({factor:g} x CRB)"


def main_table(data, targets, factor) -> list[str]:
    runs, bounds = data["runs"], data["bounds"]
    lines = [
        "| setup | seeds | conv | fallback | ml_dynamic median [mm] | worst seed [mm] "
        "| kinematic start median [mm] | CRB sd / expected median [mm] | ratio to CRB "
        "| CRB with the default prior [mm] | target [mm] | met | CRB inertia known [mm] "
        "| median reported sd [mm] | median COG error [mm] | median max inertia error [%] "
        "| physical inertia | median CPU / wall [s] | median chi2/dof |",
        "|---" * 19 + "|",
    ]
    for setup in main_setups(data):
        sel = [r for r in runs if r["setup"] == setup]
        dyn = np.array([_max_abs(r["dyn_error_mm"]) for r in sel])
        kin = [_max_abs(r["kin_error_mm"]) for r in sel if r["kin_error_mm"] is not None]
        b = bounds[setup]
        crb = b["mass_estimated"]["median_max_mm"]
        target, how = target_of(setup, bounds, targets, factor)
        med = float(np.median(dyn))
        lines.append(
            f"| {setup} | {len(sel)} | {sum(r['converged'] for r in sel)} "
            f"| {sum(r['fallback'] for r in sel)} | **{med:.2f}** | {dyn.max():.2f} "
            f"| {f'{_median(kin):.2f}' if kin else '-'} "
            f"| {b['mass_estimated']['sd_max_mm']:.2f} / {crb:.2f} "
            f"| {med / crb:.2f} | {b['mass_estimated_prior']['median_max_mm']:.2f} | {how} "
            f"| {'yes' if med <= target else 'NO'} | {b['inertia_known']['median_max_mm']:.2f} "
            f"| {_median([max(r['dyn_std_mm']) for r in sel]):.2f} "
            f"| {_median([_max_abs(r['cog_error_mm']) for r in sel]):.3f} "
            f"| {_median([_max_abs(r['inertia_error_pct']) for r in sel]):.2f} "
            f"| {sum(r['physical'] for r in sel)}/{len(sel)} "
            f"| {_median([r['cpu_s'] for r in sel]):.1f} / "
            f"{_median([r['wall_s'] for r in sel]):.1f} "
            f"| {_median([r['adequacy']['chi2_per_dof'] for r in sel]):.3f} |"
        )
    return lines


def noise_free_table(rows) -> list[str]:
    lines = [
        "| swivel | max l0 error [m] | max COG error [m] | max rel. error I_xx, I_yy, I_zz "
        "| products of inertia [kg m^2] | damping [1/s] | iterations |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['swivel']} | {r['l0_error_m']:.1e} | {r['cog_error_m']:.1e} "
            f"| {r['inertia_rel_error']:.1e} | {r['products_error']:.1e} | {r['damping']:.1e} "
            f"| {r['iterations']} |"
        )
    return lines


def adequacy_table(case) -> list[str]:
    lines = [
        "| fit | rms [sd] | chi2/dof | F (limit) | Ljung-Box median p | verdict "
        "| dynamic l0 max error [mm] | reported l0 max error [mm] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, label in (("estimated", "mass properties estimated"),
                        ("held", "inertia held at the nominal value")):  # fmt: skip
        c, a = case[name], case[name]["adequacy"]
        verdict = "fallback to the kinematic l0" if c["fallback"] else "adequate"
        lines.append(
            f"| {label} | {a['rms']:.3f} | {a['chi2_per_dof']:.3f} | {a['F']:.3f} "
            f"({a['F_limit']:.3f}) | {a['ljung_box_median_p']:.2g} | {verdict} "
            f"| {_max_abs(c['dyn_error_mm']):.2f} | {_max_abs(c['reported_error_mm']):.2f} |"
        )
    return lines


def modes_of(data, robot, setup="D_abs", seed=0):
    """(measured, predicted, resolved, statics natural frequencies) of one run."""
    from cdpr_pin import statics
    from cdpr_pin.experiments import load_config

    run = next(r for r in data["runs"] if r["setup"] == setup and r["seed"] == seed)
    m = run["modes"]
    cfg = load_config(setup.split("_")[0])
    natural = []
    for c in cfg.centres:
        eq = statics.inverse_geometrico_static(robot, c)
        natural.append(statics.natural_frequencies(robot, eq.zeta))
    return (
        np.array(m["measured"]),
        np.array(m["predicted"]),
        np.array(m["resolved"]),
        np.array(natural),
    )


def modes_table(measured, predicted, resolved, natural) -> list[str]:
    lines = [
        "| segment | statics [Hz] | predicted [Hz] | measured [Hz] | resolved "
        "| predicted decay [1/s] | measured decay [1/s] |",
        "|---|---|---|---|---|---|---|",
    ]
    for k in range(len(measured)):

        def pair(a, fmt="{:.3f}"):
            return ", ".join(fmt.format(v) for v in a)

        lines.append(
            f"| {k} | {pair(natural[k])} | {pair(predicted[k, :, 0])} | {pair(measured[k, :, 0])}"
            f" | {pair(resolved[k], '{}')} | {pair(predicted[k, :, 1], '{:+.3f}')} "
            f"| {pair(measured[k, :, 1], '{:+.3f}')} |"
        )
    return lines


def figure_l0(data, targets, factor, path):
    import matplotlib.pyplot as plt

    runs, bounds = data["runs"], data["bounds"]
    setups = main_setups(data)
    fig, ax = plt.subplots(figsize=(10, 4))
    x = np.arange(len(setups))
    variants = (("dyn_error_mm", "ml_dynamic"), ("kin_error_mm", "kinematic start"))
    for j, (key, label) in enumerate(variants):
        med = []
        for s in setups:
            v = [_max_abs(r[key]) for r in runs if r["setup"] == s and r[key] is not None]
            med.append(_median(v))
        ax.bar(x + (j - 0.5) * 0.35, med, 0.35, label=label)
    crb = np.array([bounds[s]["mass_estimated"]["median_max_mm"] for s in setups])
    tgt = np.array([target_of(s, bounds, targets, factor)[0] for s in setups])
    ax.plot(x, crb, "k_", ms=22, mew=2, label="CRB, mass properties estimated (expected median)")
    ax.plot(x, tgt, "rv", ms=6, label="target (issue 17)")
    ax.set_xticks(x, setups, rotation=30, ha="right", fontsize=8)
    ax.set(ylabel="median of max |l0 error| [mm]", yscale="log")
    ax.legend(fontsize=7)
    n = max(sum(r["setup"] == s for r in runs) for s in setups)
    ax.set_title(f"{n} seeds, thesis noise; COG, inertia and damping estimated", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_modes(measured, predicted, resolved, natural, path):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    k = np.arange(len(measured))
    for m in range(measured.shape[1]):
        axes[0].plot(k, measured[:, m, 0], "o", mfc="none", label=f"measured mode {m + 1}")
        axes[0].plot(k, predicted[:, m, 0], "x", label=f"predicted mode {m + 1}")
        axes[0].plot(k, natural[:, m], "k.", ms=3)
        ok = resolved[:, m]
        axes[1].plot(k[ok], measured[ok, m, 1], "o", mfc="none", label=f"measured mode {m + 1}")
        axes[1].plot(k[ok], predicted[ok, m, 1], "x", label=f"predicted mode {m + 1}")
    axes[0].set(xlabel="segment", ylabel="frequency [Hz] (dots: statics)")
    axes[1].set(xlabel="segment", ylabel="decay rate [1/s] (resolved modes)")
    axes[0].legend(fontsize=7)
    fig.suptitle("Config D, absolute swivel, seed 0: swing modes per segment (inclinometer)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_adequacy(case, path):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    panels = (
        (axes[0], "estimated", "mass properties estimated"),
        (axes[1], "held", "inertia held at nominal (truth + 5 %)"),
    )
    for ax, name, label in panels:
        c, a = case[name], case[name]["adequacy"]
        ax.plot(c["roll_residual"], lw=0.7, label="inclinometer roll residual / sd")
        ax.plot(c["swivel_residual"], lw=0.7, label="swivel 1 residual / sd")
        verdict = "FALLBACK to kinematic" if c["fallback"] else "adequate"
        ax.set_title(
            f"{label}: rms {a['rms']:.2f}, chi2/dof {a['chi2_per_dof']:.3f}, F {a['F']:.3f} "
            f"(limit {a['F_limit']:.3f}) -> {verdict}",
            fontsize=8,
        )
        ax.legend(fontsize=7)
    axes[1].set_xlabel("sample of segment 1 (config C)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure(name, alt, caption) -> list[str]:
    """A captioned MyST figure of docs/figures/<name>.png."""
    return ["```{figure} figures/" + name + ".png", f":alt: {alt}", ":width: 100%", "",
            caption, "```", ""]  # fmt: skip


def verdict_lines(data, targets, factor) -> list[str]:
    """One sentence per setup: its median against its target and the bound."""
    runs, bounds, out = data["runs"], data["bounds"], []
    for setup in main_setups(data):
        med = float(np.median([_max_abs(r["dyn_error_mm"]) for r in runs if r["setup"] == setup]))
        target, how = target_of(setup, bounds, targets, factor)
        crb = bounds[setup]["mass_estimated"]["median_max_mm"]
        word = "meets" if med <= target else "**misses**"
        how = how.replace(" (", " mm (", 1) if "(" in how else f"{how} mm"
        out.append(f"- {setup}: {med:.2f} mm {word} the target {how} "
                   f"({med / crb:.2f} x the bound's expected median {crb:.2f} mm).")  # fmt: skip
    return out


def bench_section(bench) -> list[str]:
    lines = ["## Speed (config D, 11 swings, 2,200 samples)", "",
             "| swivel | ml_inclinometer CPU / wall [s] | ml_dynamic total CPU / wall [s] "
             "| CPU ratio |", "|---|---|---|---|"]  # fmt: skip
    for r in bench["runs"]:
        kin = f"{r['kinematic_cpu_s']:.2f} / {r['kinematic_wall_s']:.2f}"
        dyn = f"{r['dynamic_total_cpu_s']:.2f} / {r['dynamic_total_wall_s']:.2f}"
        lines.append(f"| {r['encoders']} | {kin} | {dyn} | {r['cpu_ratio']:.1f} |")
    load = bench.get("machine", {}).get("load_average")
    note = "" if load is None else f" Load average of the 2-core machine: {load[0]:.1f}."
    return [*lines, "", "`ml_dynamic` includes its kinematic start; target <= 30 s. The CPU "
            "time is the figure that does not depend on the other processes on the machine."
            + note, ""]  # fmt: skip


REPRODUCE = """## Reproduce

```text
python analysis/dynamic_calibration_study.py --seeds 10     # Monte Carlo, bounds, tables, figures
python analysis/dynamic_calibration_study.py --seeds 10 --setups C_inc_cad D_inc_cad C_abs_cad
                                                            # CAD-prior rows and the prior sweep
python analysis/dynamic_calibration_study.py --seeds 0      # this page again from the JSON
python analysis/dynamic_calibration_real.py --data <FreeMotion02 folder>  # real-data section
  # (or in parallel: --swivels absolute, and --swivels incremental --no-figures --out <b.json>,
  #  runs merged into docs/dynamic_calibration_real.json; each fit ~10-15 min on a shared core)
python benchmarks/bench_calibration_dynamic.py --repeats 2  # speed section
python analysis/dynamic_calibration_study.py --seeds 0      # the page with both sections
```

(with `OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1`; raw results in
`docs/dynamic_calibration_results.json`, `docs/dynamic_calibration_real.json`,
`benchmarks/results/calibration_dynamic.json`.)
"""


def write_report(data, robot, targets: dict, factor: float) -> str:
    """Write the markdown page and the figures; return the page. ``targets`` {setup: mm},
    the other setups' target is ``factor`` x the CRB."""
    import json

    import matplotlib

    matplotlib.use("Agg")
    FIGURES.mkdir(parents=True, exist_ok=True)
    n = max(sum(r["setup"] == s for r in data["runs"]) for s in {r["setup"] for r in data["runs"]})
    lines = [
        "# Dynamic calibration study: results",
        "",
        "Generated by `python analysis/dynamic_calibration_study.py` (method, design and",
        "limits: [dynamic_calibration](dynamic_calibration.md)). Thesis robot, thesis noise, 200",
        "samples per swing at 100 Hz; `ml_dynamic` estimates COG, inertia and damping and",
        "starts from `ml_inclinometer` (itself from the data-only guess); without swivel",
        "encoders from an l0 guess +-10 mm off. *median* = median over seeds of the largest",
        "|l0 error| over the 4 cables; *CRB* = Gaussian Cramer-Rao bound at the truth of seed 0",
        "(COG, inertia, damping unknown, no prior; expected median of the largest |error| by",
        "20,000 draws); *ratio* = median / CRB expected median; *perturbed*: truth COG moved by",
        "(1, -1, 1) mm and inertia x (1.01, 1.01, 0.99), estimator from the nominal values;",
        "*CPU / wall* per run, measured while up to four studies shared the 2-core machine",
        "(the wall time is mostly waiting; speed: the benchmark below).",
        "",
        *main_table(data, targets, factor),
        "",
        *verdict_lines(data, targets, factor),
        "",
        *figure("dynamic_calibration_l0_errors", "l0 errors of ml_dynamic",
                f"Median over {n} seeds of the largest |l0 error|: `ml_dynamic` and its "
                "kinematic start, with the Cramer-Rao bound's expected median (black) and the "
                "target of issue 17 (red)."),
        *prior_section(data, targets),
    ]  # fmt: skip
    if "noise_free" in data:
        lines += ["## Noise-free logs", "",
                  "Config C, 4 swings of 60 samples, truth COG + (1, -1, 1) mm and inertia x "
                  "(1.01, 0.99, 1.02); estimator from the nominal mass properties, RK4 with 3 "
                  "substeps, no prior, cost tolerance 0 (`tests/test_calibration_dynamic.py`).",
                  "", *noise_free_table(data["noise_free"]), ""]  # fmt: skip
    if "adequacy" in data:
        lines += ["## Adequacy check", "",
                  "Config C, absolute swivel, seed 0, truth inertia + 5 %.", "",
                  *adequacy_table(data["adequacy"]), "",
                  *figure("dynamic_calibration_adequacy", "Adequacy check",
                          "Weighted residuals of segment 1 (config C, truth inertia + 5 %): "
                          "with the mass properties estimated (top) they are white noise; with "
                          "the inertia held at the nominal value (bottom) they are larger and "
                          "coloured, the variance ratio F exceeds its limit and `ml_dynamic` "
                          "reports the kinematic l0.")]  # fmt: skip
        figure_adequacy(data["adequacy"], FIGURES / "dynamic_calibration_adequacy.png")
    if any(r["setup"] == "D_abs" and r["seed"] == 0 and r["modes"] for r in data["runs"]):
        modes = modes_of(data, robot)
        lines += ["## Swing modes per segment (config D, absolute swivel, seed 0)", "",
                  *modes_table(*modes), "",
                  *figure("dynamic_calibration_validation_D", "Swing modes per segment",
                          "Config D, absolute swivel, seed 0: the two swing frequencies "
                          "(left; dots: natural frequencies of the statics) and decay rates "
                          "(right, modes the 2-s record resolves) fitted to the measured "
                          "inclinometer signals and to the fitted model's prediction.",
                          )]  # fmt: skip
        figure_modes(*modes, FIGURES / "dynamic_calibration_validation_D.png")
    real_path = DOCS / "dynamic_calibration_real.json"
    if real_path.exists():
        lines += real_section(json.loads(real_path.read_text()))
    bench_path = ROOT / "benchmarks" / "results" / "calibration_dynamic.json"
    if bench_path.exists():
        lines += bench_section(json.loads(bench_path.read_text()))
    lines.append(REPRODUCE)
    figure_l0(data, targets, factor, FIGURES / "dynamic_calibration_l0_errors.png")
    text = "\n".join(lines)
    (DOCS / "dynamic_calibration_results.md").write_text(text)
    return text
