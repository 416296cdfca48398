"""Shared helpers of the benchmark scripts: timing and JSON/markdown reports."""

from __future__ import annotations

import json
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"


def time_call(fn, repeat: int = 7, number: int = 1) -> dict:
    """Median/min wall time [s] of ``number`` calls of ``fn``, over ``repeat`` runs."""
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        samples.append((time.perf_counter() - t0) / number)
    return {"median_s": statistics.median(samples), "min_s": min(samples), "runs": repeat}


def cpu_time(fn, repeat: int = 7, number: int = 1) -> float:
    """Min CPU time [s] (``time.process_time``) per call of ``fn`` over ``repeat`` runs of
    ``number`` calls: less sensitive than wall time to other processes on a shared machine."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        for _ in range(number):
            fn()
        best = min(best, (time.process_time() - t0) / number)
    return best


def machine() -> dict:
    return {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "load_average": os.getloadavg(),
    }


def write_text_report(name: str, payload: dict, text: str) -> None:
    """Write results/<name>.json (``payload``) and results/<name>.md (``text``); print it."""
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f"{name}.json").write_text(json.dumps(payload, indent=2) + "\n")
    (RESULTS / f"{name}.md").write_text(text)
    print(text)


def write_report(name: str, payload: dict, rows: list[tuple], header: tuple) -> None:
    """Write results/<name>.json and results/<name>.md (a table of ``rows``)."""
    RESULTS.mkdir(exist_ok=True)
    payload = {"benchmark": name, "machine": machine(), **payload}
    (RESULTS / f"{name}.json").write_text(json.dumps(payload, indent=2) + "\n")
    lines = [f"# Benchmark: {name}", "", f"Machine: {payload['machine']}", ""]
    lines.append("| " + " | ".join(header) + " |")
    lines.append("|" + "---|" * len(header))
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    (RESULTS / f"{name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def trajectory(robot, n=300, dt=0.01):
    """A smooth (n, 6) pose trajectory around the home pose sampled at 1 / dt [Hz] (the
    warm-started DK benchmarks; no cdpr_pin import, so old checkouts can use it)."""
    t = np.arange(n) * dt
    z = np.tile(robot.home_pose, (n, 1))
    z[:, 0] += 0.2 * np.sin(0.7 * t)
    z[:, 1] += 0.1 * np.sin(1.3 * t)
    z[:, 2] += 0.1 * np.sin(0.5 * t)
    z[:, 3] += 0.05 * np.sin(2.0 * t)
    z[:, 4] += 0.05 * np.cos(1.7 * t)
    z[:, 5] += 0.1 * np.sin(1.1 * t)
    return z
