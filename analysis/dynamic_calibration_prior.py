"""The CAD-prior section of the dynamic calibration study (setups ``*_cad``).

Used by analysis/dynamic_calibration_report.py. Per seed the true COG and inertia are drawn
from the prior the estimator uses (``CAD_PRIOR`` of analysis/dynamic_calibration_study.py),
so the truth is described by the prior, never equal to its centre.
"""

from __future__ import annotations

import numpy as np


def is_prior_setup(bounds: dict, setup: str) -> bool:
    """True for the setups whose bound has the CAD prior (their own table)."""
    return "mass_estimated_cad" in bounds[setup]


def coverage(runs) -> tuple[float, float]:
    """(fraction of cable errors within 2 reported sd, rms of error / sd) over ``runs``."""
    z = np.concatenate([np.asarray(r["dyn_error_mm"]) / np.asarray(r["dyn_std_mm"]) for r in runs])
    return float(np.mean(np.abs(z) <= 2.0)), float(np.sqrt(np.mean(z**2)))


def _max_abs_median(runs, key) -> float:
    return float(np.median([np.abs(r[key]).max() for r in runs]))


def prior_table(data, targets) -> list[str]:
    runs, bounds = data["runs"], data["bounds"]
    setups = [s for s in dict.fromkeys(r["setup"] for r in runs) if is_prior_setup(bounds, s)]
    if not setups:
        return []
    lines = [
        "| setup | seeds | conv | ml_dynamic median [mm] | worst seed [mm] "
        "| CRB no prior: sd / expected median [mm] | CRB with the CAD prior: sd / expected "
        "median [mm] | ratio to the CAD-prior CRB | within 2 sd | rms error / sd "
        "| target [mm] | met | median truth COG offset [mm] | median truth max inertia "
        "offset [%] | median COG error [mm] | median max inertia error [%] | median chi2/dof |",
        "|---" * 17 + "|",
    ]
    no_prior = [s[: -len("_cad")] for s in setups]
    for setup in [*setups, *[s for s in no_prior if any(r["setup"] == s for r in runs)]]:
        sel = [r for r in runs if r["setup"] == setup]
        b = bounds[setup]
        med = float(np.median([np.abs(r["dyn_error_mm"]).max() for r in sel]))
        none = b["mass_estimated"]
        ref = b.get("mass_estimated_cad", none)
        within, rms = coverage(sel)
        cad = (f"{ref['sd_max_mm']:.2f} / {ref['median_max_mm']:.2f}"
               if setup in setups else "- (no prior)")  # fmt: skip
        ratio_ref = ref["median_max_mm"]
        truth = ("-", "-")
        if "truth_cog_offset_mm" in sel[0] and setup in setups:
            truth = (f"{_max_abs_median(sel, 'truth_cog_offset_mm'):.2f}",
                     f"{_max_abs_median(sel, 'truth_inertia_offset_pct'):.2f}")  # fmt: skip
        target = targets.get(setup)
        lines.append(
            f"| {setup} | {len(sel)} | {sum(r['converged'] for r in sel)} | **{med:.2f}** "
            f"| {max(np.abs(r['dyn_error_mm']).max() for r in sel):.2f} "
            f"| {none['sd_max_mm']:.2f} / {none['median_max_mm']:.2f} "
            f"| {cad} | {med / ratio_ref:.2f} | {100 * within:.0f} % | {rms:.2f} "
            f"| {'-' if target is None else f'<= {target:g}'} "
            f"| {'-' if target is None else ('yes' if med <= target else 'NO')} "
            f"| {truth[0]} | {truth[1]} "
            f"| {_max_abs_median(sel, 'cog_error_mm'):.3f} "
            f"| {_max_abs_median(sel, 'inertia_error_pct'):.2f} "
            f"| {np.median([r['adequacy']['chi2_per_dof'] for r in sel]):.3f} |"
        )
    return lines


def sweep_lines(data, targets) -> list[str]:
    """The CRB against the width of the mass-property prior (``prior_sweep`` of the JSON)."""
    rows = data.get("prior_sweep")
    if not rows:
        return []
    setup = rows[0]["setup"]
    target = targets.get(setup, float("nan"))
    b = data["bounds"].get(setup, {})
    lines = [
        f"How well must the mass properties be known for {setup} to reach {target:g} mm? "
        f"The bound at the truth of seed 0 against the prior's width (no prior: "
        f"{b.get('mass_estimated', {}).get('median_max_mm', float('nan')):.2f} mm; COG, "
        f"inertia and damping known: "
        f"{b.get('inertia_known', {}).get('median_max_mm', float('nan')):.2f} mm):",
        "",
        "| COG prior sd [mm] | second-moment prior sd [%] | CRB sd [mm] | CRB expected median "
        f"[mm] | <= {target:g} mm |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        ok = "yes" if r["median_max_mm"] <= target else "no"
        lines.append(f"| {r['cog_prior_sd_mm']:g} | {100 * r['inertia_prior_sd']:g} "
                     f"| {r['sd_max_mm']:.2f} | {r['median_max_mm']:.2f} | {ok} |")  # fmt: skip
    wide = rows[0]["inertia_prior_sd"]
    cog_ok = [r["cog_prior_sd_mm"] for r in rows
              if r["median_max_mm"] <= target and r["inertia_prior_sd"] == wide]  # fmt: skip
    inertia = [
        r["median_max_mm"] for r in rows if r["cog_prior_sd_mm"] == rows[0]["cog_prior_sd_mm"]
    ]
    runs = [r for r in data["runs"] if r["setup"] == setup]
    cog_err = float(np.median([np.abs(r["cog_error_mm"]).max() for r in runs])) if runs else 0.0
    lines += [
        "",
        (f"The bound reaches {target:g} mm only with the COG known to {max(cog_ok):g} mm or "
         "better" if cog_ok else f"No prior width of the sweep brings the bound to {target:g} mm")
        + f" (the data alone give it to a median {cog_err:.2f} mm, so a CAD COG of a few mm adds "
        f"nothing); the inertia prior moves the bound only from {max(inertia):.2f} to "
        f"{min(inertia):.2f} mm. The limit of C_inc is the COG-l0 correlation with incremental "
        "swivel encoders, not the inertia; a 1.5 mm median needs a measured COG (e.g. a "
        "suspension or load-cell test), not a CAD model.",
    ]  # fmt: skip
    return [*lines, ""]


def prior_section(data, targets) -> list[str]:
    """The markdown section (empty without ``*_cad`` runs)."""
    table = prior_table(data, targets)
    if not table:
        return []
    p = data.get("cad_prior", {})
    cog = 1e3 * p.get("cog_prior_sd", float("nan"))
    inertia = 100 * p.get("inertia_prior_sd", float("nan"))
    runs, bounds = data["runs"], data["bounds"]
    verdicts = []
    for setup in dict.fromkeys(r["setup"] for r in runs):
        if not is_prior_setup(bounds, setup) or setup not in targets:
            continue
        med = float(
            np.median([np.abs(r["dyn_error_mm"]).max() for r in runs if r["setup"] == setup])
        )
        crb = bounds[setup]["mass_estimated_cad"]["median_max_mm"]
        word = "meets" if med <= targets[setup] else "**misses**"
        verdicts.append(f"- {setup}: {med:.2f} mm {word} the target <= {targets[setup]:g} mm "
                        f"({med / crb:.2f} x the CAD-prior bound's expected median "
                        f"{crb:.2f} mm).")  # fmt: skip
    base = [r for r in runs if r["setup"] == "C_inc"]
    intro = ""
    if base and "C_inc" in bounds:
        crb = bounds["C_inc"]["mass_estimated"]["median_max_mm"]
        med = float(np.median([np.abs(r["dyn_error_mm"]).max() for r in base]))
        intro = (f"Without information on the mass properties, C_inc **cannot** meet "
                 f"{targets.get('C_inc', 1.5):g} mm on average: the Cramer-Rao bound's "
                 f"expected median is {crb:.2f} mm, and `ml_dynamic`'s {med:.2f} mm over "
                 f"{len(base)} seeds is already {med / crb:.2f} x that bound. ")  # fmt: skip
    return [
        "## Mass properties from a CAD model as a prior",
        "",
        intro + "The realistic extra information is the "
        "CAD model's mass properties. In the `_cad` setups the estimator gets the prior "
        f"`DynamicOptions(cog_prior_sd={cog / 1e3:g}, inertia_prior_sd={inertia / 100:g})` "
        f"(COG sd {cog:g} mm per axis; second moments of the mass sd {inertia:g} %, i.e. "
        "principal inertias about 3 %) centred on the nominal values, and the truth of every "
        "seed is drawn from that same prior (`bounds.prior_draw_robot`, its own random "
        "stream): the truth is described by the prior, never equal to its centre. The bound "
        "with the prior is the Gaussian CRB with the prior's information added (at the truth "
        "of seed 0); *within 2 sd*: share of the 4 x seeds cable errors inside twice the "
        "reported sd (95 % if calibrated); *rms error / sd*: 1 if the reported sd is right. "
        "The rows without `_cad` are the no-prior runs of the table above, for comparison.",
        "",
        *table,
        "",
        *verdicts,
        "",
        *sweep_lines(data, targets),
        "Is such a prior realistic? A CAD model whose mass has been matched to the weighed "
        "platform typically places the COG within a few mm and the principal inertias within "
        "a few % (unmodelled cables, electronics, fasteners); the values above are that "
        "assumption, not a measurement on this robot. The prior is therefore **not the "
        "default**: a prior wrong by more than its sd (a CAD model that misses a battery or a "
        "sensor, or a platform modified since) biases l0 in the same way as the fixed-inertia "
        "errors of issue 17 (COG x +1 mm: 2.4 / 8.5 mm in config D abs / inc), and the "
        "adequacy check cannot see a bias that the prior, not the data, holds. The default "
        "stays the weak 50 % inertia prior; pass the CAD prior only when the CAD mass "
        "properties have been checked (weighed mass, a pendulum or bifilar test).",
        "",
    ]
