"""The one convention of every output table (docs/log_format.md, "Output tables").

- CSV, comma-separated, one header row first (no comment line before or after it), then
  one row per record: ``pandas.read_csv(path)`` and ``numpy.genfromtxt(path, delimiter=",",
  names=True)`` both read it as is.
- Column names are ``<quantity>_<unit>`` in SI: ``x_m``, ``yaw_rad``, ``tau_1_N``, ``t_s``;
  a ratio unit uses ``_per_`` (``position_m_per_m``); flags, counts and pure numbers have
  no unit suffix (``converged``, ``iterations``, ``condition``). Names are identifiers
  (letters, digits, ``_``), so numpy keeps them unchanged.
- Metadata (robot, command, package version, box/grid, seed, ...) go into a JSON sidecar
  ``<stem>.meta.json`` beside the table: ``{"format": "cdpr_pin.table/1", "table": ...,
  "columns": [{"name", "unit"}], "metadata": {...}}``.

Both files are written atomically (:mod:`cdpr_pin.outputs`).
"""

from __future__ import annotations

import io
import re
from pathlib import Path
from typing import Any

import numpy as np

from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.outputs import write_json, write_text

FORMAT = "cdpr_pin.table/1"
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


def unit_token(unit: str | None) -> str:
    """``"m/rad"`` -> ``"m_per_rad"``; None, ``""`` and ``"-"`` -> ``""``."""
    if unit in (None, "", "-", "1"):
        return ""
    return str(unit).replace(" ", "").replace("/", "_per_")


def column_name(quantity: str, unit: str | None = None) -> str:
    """``column_name("tau_1", "N")`` -> ``"tau_1_N"`` (no suffix without a unit)."""
    token = unit_token(unit)
    return f"{quantity}_{token}" if token else quantity


def sidecar_path(path: Path) -> Path:
    """``poses.csv`` -> ``poses.meta.json``."""
    path = Path(path)
    return path.with_name(f"{path.stem}.meta.json")


def _format_column(values: np.ndarray) -> Any:
    if values.dtype.kind == "b":
        return values.astype(int).astype(str)
    if values.dtype.kind in "iu":
        return values.astype(str)
    return np.array([repr(float(v)) if np.isfinite(v) else "nan" for v in values], dtype=object)


def table_text(columns: dict) -> str:
    """CSV text of ``columns`` (name -> (M,) values): header first, full float precision."""
    names = list(columns)
    bad = [n for n in names if not _NAME.fullmatch(n)]
    if bad or len(set(names)) != len(names):
        raise ConfigurationError(f"table columns must be distinct identifiers, got {names}")
    arrays = [np.asarray(v).reshape(-1) for v in columns.values()]
    lengths = {len(a) for a in arrays}
    if len(lengths) > 1:
        raise ConfigurationError(f"table columns have different lengths {sorted(lengths)}")
    cells = [_format_column(a) for a in arrays]
    out = io.StringIO()
    out.write(",".join(names) + "\n")
    for row in zip(*cells):
        out.write(",".join(row) + "\n")
    return out.getvalue()


def write_table(
    path: str | Path, columns: dict, units: dict | None = None, metadata: dict | None = None
) -> tuple[Path, Path]:
    """Write a table and its sidecar; returns (table path, sidecar path).

    ``columns`` maps final column names (with unit suffix) to (M,) arrays; ``units`` maps
    column names to their unit string for the sidecar (default: none recorded).
    """
    path = Path(path)
    if path.suffix != ".csv":
        raise ConfigurationError(f"{path}: a table is written as .csv")
    units = dict(units or {})
    text = table_text(columns)
    meta = {
        "format": FORMAT,
        "table": path.name,
        "columns": [{"name": n, "unit": units.get(n)} for n in columns],
        "rows": len(next(iter(columns.values()))) if columns else 0,
        "metadata": dict(metadata or {}),
    }
    write_text(path, text)
    write_json(sidecar_path(path), meta)
    return path, sidecar_path(path)
