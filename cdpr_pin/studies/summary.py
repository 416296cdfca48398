"""Summaries of a study's result table: the calibration table and figures of
docs/calibration_results.md, and the totals of a map study.

Calibration rows are grouped by ``label`` (the method variant), ``config`` and any other
input that varies in the study (robot, noise scale, sensors, source), over the seeds.
Errors are the largest absolute l0 error over the cables of a run; the table gives their
median and max over seeds in mm (reports use mm; the table itself is SI).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    import pandas as pd


GROUP_INPUTS = ("robot", "noise_scale", "sensors", "source")
COLUMNS = (
    "method", "config", "seeds", "conv", "median max abs [mm]", "max max abs [mm]",
    "median max [%]", "median std [mm]", "rank", "median min sv", "median time [s]",
)  # fmt: skip


def group_columns(table: pd.DataFrame) -> list[str]:
    """``label``, ``config`` and the other inputs that vary over the table."""
    extra = [c for c in GROUP_INPUTS if c in table and table[c].astype(str).nunique() > 1]
    return ["label", "config", *extra]


def _ordered_groups(table: Any, keys: Any) -> list[Any]:
    """(key tuple, rows) in the order of first appearance of each key's values, label first."""
    columns = [table[k].astype(str).tolist() for k in keys]
    ranks = [{v: i for i, v in enumerate(dict.fromkeys(col))} for col in columns]
    positions: dict[Any, Any] = {}
    for i, key in enumerate(zip(*columns)):
        positions.setdefault(key, []).append(i)
    order = sorted(positions, key=lambda g: tuple(r[v] for r, v in zip(ranks, g)))
    return [(g, table.iloc[positions[g]]) for g in order]


def calibration_summary(
    table: pd.DataFrame, reference: Mapping[tuple[str, str], str] | None = None
) -> str:
    """Markdown table: one line per group (method variant x config x ...), over seeds.

    ``reference``: optional mapping ``(label, config) -> text`` shown in a last column
    (e.g. what the thesis reports).
    """
    keys = group_columns(table)
    failed = bool((table["status"] != "ok").any())
    names = [*COLUMNS, *keys[2:], *(["failed"] if failed else [])]
    names += ["thesis (text)"] if reference is not None else []
    lines = ["| " + " | ".join(names) + " |", "|" + "---|" * len(names)]
    for key, rows in _ordered_groups(table, keys):
        ok = rows[rows["status"] == "ok"]
        line = [key[0], key[1], str(len(ok)), *(_stats(ok) if len(ok) else ["-"] * 8)]
        line += list(key[2:])
        line += [str(len(rows) - len(ok))] if failed else []
        line += [reference.get((key[0], key[1]), "")] if reference is not None else []
        lines.append("| " + " | ".join(line) + " |")
    return "\n".join(lines) + "\n"


def _stats(ok: Any) -> list[str]:
    worst = 1e3 * ok["max_abs_error_m"]
    return [
        str(int(ok["converged"].astype(bool).sum())),
        f"{np.median(worst):.2f}",
        f"{np.max(worst):.2f}",
        f"{np.median(ok['max_abs_error_pct']):.3f}",
        f"{np.median(1e3 * ok['max_std_m']):.2f}",
        f"{int(ok['rank'].min())}/{int(ok['n_globals'].iloc[0])}",
        f"{np.median(ok['smallest_sv']):.3g}",
        f"{np.median(ok['calibrate_s']):.2f}",
    ]


def cable_errors(
    rows: pd.DataFrame, n_cables: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(errors [mm], errors [%]) arrays (runs, cables) of calibration rows."""
    err = np.column_stack([rows[f"l0_error_m_{i + 1}"] for i in range(n_cables)])
    true = np.column_stack([rows[f"l0_true_m_{i + 1}"] for i in range(n_cables)])
    return 1e3 * err, 100 * err / true


def n_cables(table: pd.DataFrame) -> int:
    return sum(1 for c in table.columns if c.startswith("l0_error_m_"))


def calibration_figures(table: pd.DataFrame, out: str | Path) -> list[Path]:
    """One figure per config (and per other varying input): |l0 error| per cable, median
    over seeds with a bar to the max, one bar per method variant (like thesis Figs.
    3.2-3.18). Files ``out/calibration_<config>[_<input>...].png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = table[table["status"] == "ok"]
    keys = group_columns(ok) if len(ok) else []
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for key, rows in _ordered_groups(ok, keys[1:]) if keys else []:
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
        _bars(axes, rows, n_cables(ok))
        axes[0].set(xlabel="cable", ylabel="|l0 error| [%]", yscale="log")
        axes[1].set(xlabel="cable", ylabel="|l0 error| [mm]", yscale="log")
        axes[0].set_title(f"Config {' '.join(key)}: percentage error (median, bar to max)")
        axes[1].set_title("absolute error")
        axes[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        fig.tight_layout()
        name = "_".join("".join(c if c.isalnum() else "_" for c in k) for k in key)
        paths.append(out / f"calibration_{name}.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    return paths


def _bars(axes: Any, rows: Any, cables: int) -> None:
    labels = list(dict.fromkeys(rows["label"]))
    width = 0.8 / max(len(labels), 1)
    for j, label in enumerate(labels):
        err, pct = cable_errors(rows[rows["label"] == label], cables)
        x = np.arange(cables) + 1 + (j - len(labels) / 2 + 0.5) * width
        for ax, v in ((axes[0], np.abs(pct)), (axes[1], np.abs(err))):
            median = np.median(v, 0)
            ax.bar(x, median, width, label=label)
            ax.errorbar(x, median, yerr=[0 * x, v.max(0) - median], fmt="none", ecolor="k",
                        lw=0.6)  # fmt: skip


MAP_COUNTS = ("points", "converged", "stable", "feasible", "singular")


def map_summary(table: pd.DataFrame) -> list[dict]:
    """Totals of a map study, one dict per parameter set (the inputs that vary, chunks
    apart): chunks, failed chunks, points, converged, stable, feasible, singular, and the
    [min, max] of the accuracy bounds [m, rad] and the condition over the regular points."""
    from cdpr_pin.studies.spec import PARAMETERS

    inputs = [c for c in PARAMETERS["sensitivity_map"] if c in table]  # chunks apart
    keys = [c for c in inputs if table[c].astype(str).nunique() > 1]
    groups = _ordered_groups(table, keys) if keys else [((), table)]
    return [_map_totals(dict(zip(keys, key)), rows) for key, rows in groups]


def _map_totals(head: dict, rows: Any) -> dict:
    ok = rows[rows["status"] == "ok"]
    out = {**head, "chunks": len(rows), "failed_chunks": int(len(rows) - len(ok))}
    for name in MAP_COUNTS:
        if name in ok:
            out[name] = int(ok[name].sum())
    for name in ("position_error", "yaw_error", "condition"):
        if f"{name}_min" in ok:
            out[name] = [float(ok[f"{name}_min"].min()), float(ok[f"{name}_max"].max())]
    return out


def map_markdown(summaries: list[dict]) -> str:
    """Markdown table of :func:`map_summary` (ranges as min .. max, SI units)."""
    names = list(dict.fromkeys(k for s in summaries for k in s))
    lines = ["| " + " | ".join(names) + " |", "|" + "---|" * len(names)]
    for s in summaries:
        cells = [format_cell(s.get(k, "")) for k in names]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def format_cell(value: object) -> str:
    if isinstance(value, list):
        return " .. ".join(f"{v:.4g}" for v in value)
    return str(value)
