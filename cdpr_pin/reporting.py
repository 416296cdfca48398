"""Reporting helpers shared by the CLI, the demo, the analysis and benchmark scripts:
plain-Python conversion for JSON and a progress indicator."""

from __future__ import annotations

import sys

import numpy as np


def to_jsonable(value):
    """numpy arrays and scalars to plain Python for json.dumps."""
    if isinstance(value, dict):
        return {k: to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def progress(step: int, total: int, label: str = "", stream=sys.stderr) -> None:
    """One-line progress indicator on stderr (only when it is a terminal or total > 1)."""
    if total <= 1:
        return
    end = "\n" if step >= total else ""
    stream.write(f"\r{label} {step}/{total} ({100.0 * step / total:5.1f} %)" + end)
    stream.flush()
