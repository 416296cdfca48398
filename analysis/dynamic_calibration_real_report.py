"""The FreeMotion02 section of the dynamic calibration results page.

Used by analysis/dynamic_calibration_report.py, from docs/dynamic_calibration_real.json
(written by analysis/dynamic_calibration_real.py). The verdict is computed from the runs: a
dynamic fit *helps* when it is reported (``ok``), passed the adequacy check and its largest
|l0 error| is below that of the kinematic result it started from.
"""

from __future__ import annotations

import numpy as np


def _figure(name, alt, caption) -> list[str]:
    return ["```{figure} figures/" + name + ".png", f":alt: {alt}", ":width: 100%", "",
            caption, "```", ""]  # fmt: skip


def _row(start, method, r) -> str:
    if "refused" in r:
        why = r["refused"].replace("|", "\\|")
        return f"| {start} | {method} | - | - | - | - | none | raises ConvergenceError: {why} |"
    err = ", ".join(f"{v:+.1f}" for v in r["error_mm"])
    sd = "-" if "std_mm" not in r else f"{max(r['std_mm']):.1f}"
    a = r.get("adequacy")
    adeq = "-" if a is None else (f"{a['rms']:.2f} / {a['F']:.3g} / {a['F_limit']:.3g}, "
                                  f"{a['ljung_box_median_p']:.2g}")  # fmt: skip
    if "fallback" in r:
        reported = "kinematic (fallback)" if r["fallback"] else (
            "dynamic" if r["ok"] else "none (ok = False)")  # fmt: skip
        status = r["status"].split(";")[0].split(":")[0]
    else:
        reported = "kinematic"
        status = "-" if "ok" not in r else ("ok" if r["ok"] else "ok = False")
    return (f"| {start} | {method} | {err} | {sd} | {r['converged']} | {adeq} | {reported} "
            f"| {status} |")  # fmt: skip


def _helps(real) -> tuple[list[str], list[str]]:
    """(keys of the dynamic fits that help, one sentence per dynamic fit)."""
    runs, helped, notes = real["runs"], [], []
    for key, r in runs.items():
        if "adequacy" not in r:
            continue
        start = key.split(": ", 1)[0]
        kin = [v for k, v in runs.items() if k.startswith(start) and "adequacy" not in v
               and "error_mm" in v]  # fmt: skip
        dyn_max = float(np.abs(r["error_mm"]).max())
        kin_max = float(np.abs(kin[0]["error_mm"]).max()) if kin else float("nan")
        good = bool(r["ok"] and r["adequacy"]["adequate"] and dyn_max < kin_max)
        helped += [key] if good else []
        notes.append(f"- {key}: largest |l0 error| {dyn_max:.1f} mm against {kin_max:.1f} mm "
                     f"of its kinematic start; residual rms {r['adequacy']['rms']:.2f} sd, "
                     f"chi2/dof {r['adequacy']['chi2_per_dof']:.2f}; "
                     f"{'helps' if good else 'does not help'} ({r['status']}).")  # fmt: skip
    return helped, notes


def real_section(real) -> list[str]:
    """The FreeMotion02 section (docs/dynamic_calibration_real.json)."""
    st = ", ".join(f"{a:.1f}-{b:.1f}" for a, b in real["stretches_s"])
    lines = [
        "## Real data: IRMA4U FreeMotion02", "",
        f"Free stretches (contact force < 5 N, all tensions > 5 N, >= 2 s): t = {st} s, "
        f"{100 * real['free_fraction']:.0f} % of the log; the platform is pushed "
        f"(smoothed contact force > 5 N) {100 * real['pushed_fraction']:.0f} % of the time "
        "(force bias at rest "
        + ", ".join(f"{v:+.1f}" for v in real["rest_bias_N"]) + " N removed). Starts: the "
        "package's default kinematic calibration of the *whole* log (load cells, as "
        "[calibration_real](calibration_real.md)), its poses at the free-stretch rows and swivel "
        "offsets, with its l0 or with the rigid lengths at each stretch's first pose (then "
        "the stretches' lengths are free within +-2 mm); `ml_dynamic` then fits the free "
        "stretches alone with the same swivel sensor and the JSON mass properties as a "
        "wide prior (COG 1 cm, second moments 20 %). Errors against the Vicon-fitted "
        "lengths (a few mm of limit).", "",
        "| start | method | l0 error [mm] | largest reported sd [mm] | converged "
        "| adequacy (rms [sd] / F / limit, Ljung-Box p) | reported | status |",
        "|---|---|---|---|---|---|---|---|",
    ]  # fmt: skip
    for key, r in real["runs"].items():
        lines.append(_row(*key.split(": ", 1), r))
    helped, notes = _helps(real)
    dyn = [r for r in real["runs"].values() if "adequacy" in r]
    durations = [b - a for a, b in real["stretches_s"]]
    why = (
        " Why: the platform is pushed by hand most of the time and only "
        f"{100 * real['free_fraction']:.0f} % of the log is free, in {len(durations)} "
        f"stretches of {min(durations):.1f}-{max(durations):.1f} s that start right after a "
        "contact: the initial states are poorly known and the few periods add little "
        "information on l0 to what the kinematic calibration of the whole log (every row, "
        "with the load cells) already has."
    )
    bad = [r for r in dyn if not r["adequacy"]["adequate"]]
    if bad:
        rms = ", ".join(f"{r['adequacy']['rms']:.1f}" for r in bad)
        why += (
            f" The adequacy check rejects {len(bad)} of {len(dyn)} fits (residual rms {rms} "
            "sd): the locked-rigid-cable model with one damping coefficient misses cable "
            "stretch (3-130 N of tension), pulley friction and amplitude-dependent damping "
            "(reasons: [dynamic_calibration](dynamic_calibration.md), real data)."
        )
    if helped:
        verdict = f"Dynamics help on this log in {len(helped)} of {len(dyn)} fits."
    else:
        verdict = (
            "Dynamics therefore do **not** help on this log: no dynamic fit is reported, "
            "adequate and better than its kinematic start; `ml_dynamic` says so: it raises on "
            "a start it cannot put on the locked-cable manifold, or reports the kinematic l0 "
            "(fallback, status)." + why
        )
    fit = real.get("figure_fit", "the first dynamic fit")
    lines += [
        "", *notes, "", verdict,
        "",
        *_figure("dynamic_calibration_real_contact", "FreeMotion02 contact force",
                 "FreeMotion02: contact force from the Vicon poses and the load cells "
                 "(Newton-Euler with the JSON mass properties, bias at rest removed; top) and "
                 "the Vicon angles (bottom); green: the free stretches the calibration uses."),
    ]  # fmt: skip
    if "figure_fit" in real:
        lines += _figure("dynamic_calibration_real_fit", "FreeMotion02 dynamic fit",
                         f"FreeMotion02, the fit '{fit}': measured inclinometer roll/pitch and "
                         "swivel angles (dots) against the prediction of the fitted free motion "
                         "(lines) per free stretch.")  # fmt: skip
    return lines
