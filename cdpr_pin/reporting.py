"""Reporting helpers shared by the CLI, the demo, the analysis and benchmark scripts:
plain-Python conversion for JSON and progress indicators.

Progress goes to stderr. On a terminal it is a `tqdm <https://tqdm.github.io>`_ bar that
adapts to the terminal width; when stderr is not a terminal (a file, a pipe, CI) it is a
plain line every :data:`LINE_INTERVAL_S` seconds and at the end, so that a log file never
becomes one huge ``\\r`` line. :func:`set_quiet` (the CLI's ``--quiet``) silences both.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any, TextIO, TypeAlias

import numpy as np

#: the ``progress(done, total)`` (or ``progress(done, total, label)``) callback type taken by
#: the long-running functions (statics, DK, sensitivity, simulation)
ProgressCallback: TypeAlias = Callable[..., object]

LINE_INTERVAL_S = 5.0  # [s] between plain progress lines when stderr is not a terminal
_STATE = {"quiet": False}


def to_jsonable(value: Any) -> Any:
    """numpy arrays and scalars to plain Python for json.dumps (NaN and inf -> None)."""
    if isinstance(value, dict):
        return {k: to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        return to_jsonable(value.item())
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def set_quiet(quiet: bool = True) -> None:
    """Silence (or restore) every progress indicator of this module."""
    _STATE["quiet"] = bool(quiet)


def is_quiet() -> bool:
    return _STATE["quiet"]


def _is_terminal(stream: Any) -> bool:
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty())


class Progress:
    """Progress of one task with a known ``total`` (or None: a counter).

    ``update(done)`` sets the absolute count; ``close()`` ends the line. A terminal gets a
    tqdm bar, anything else plain lines ``label: done/total (p %), elapsed s``.
    """

    def __init__(
        self,
        label: str,
        total: int | None = None,
        stream: TextIO | None = None,
        interval: float | None = None,
    ) -> None:
        self.label, self.total = label, total
        self.stream = sys.stderr if stream is None else stream
        self.interval = LINE_INTERVAL_S if interval is None else float(interval)
        self.start = self._last_line = time.monotonic()
        self.done, self._bar, self.closed = 0, None, is_quiet()
        if not self.closed and _is_terminal(self.stream):
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=label, file=self.stream, leave=True,
                             dynamic_ncols=True)  # fmt: skip

    def update(self, done: int, postfix: str = "") -> None:
        if self.closed:
            return
        done = int(done)
        if self._bar is not None:
            self._bar.update(done - self.done)
            if postfix:
                self._bar.set_postfix_str(postfix, refresh=False)
        self.done = done
        now = time.monotonic()
        finished = self.total is not None and done >= self.total
        if self._bar is None and (finished or now - self._last_line >= self.interval):
            self._line(postfix)
            self._last_line = now
        if finished:
            self.close(final_line=False)

    def _line(self, postfix: str) -> None:
        share = f"/{self.total} ({100.0 * self.done / self.total:.0f} %)" if self.total else ""
        extra = f", {postfix}" if postfix else ""
        elapsed = time.monotonic() - self.start
        self.stream.write(f"{self.label}: {self.done}{share}{extra}, {elapsed:.1f} s\n")
        self.stream.flush()

    def close(self, final_line: bool = True) -> None:
        if self.closed:
            return
        if self._bar is not None:
            self._bar.close()
        elif final_line and self.done:
            self._line("done")
        self.closed = True


_OPEN: dict[str, Progress] = {}


def progress(step: int, total: int, label: str = "", stream: TextIO | None = None) -> None:
    """Report ``step`` of ``total`` for the task ``label`` (the ``progress(done, total,
    label)`` callback of the statics, DK and sensitivity functions); one indicator per
    label, closed when ``step >= total``. Tasks of a single step show nothing."""
    if total <= 1 or is_quiet():
        return
    label = label or "progress"
    bar = _OPEN.get(label)
    if bar is None or bar.closed or step < bar.done:
        bar = _OPEN[label] = Progress(label, total, stream)
    bar.update(step)
    if bar.closed:
        _OPEN.pop(label, None)


def labelled(label: str) -> ProgressCallback:
    """A ``progress(done, total)`` callback (two arguments) reporting under ``label``."""
    return lambda done, total, *_: progress(done, total, label)
