"""Exit status of every ``cdpr`` command (printed by ``--help``, tested)."""

from __future__ import annotations

from typing import Any

OK = 0
FAILED = 1  # a solver did not converge, or some samples failed
USAGE = 2  # bad option, bad input file (robot description, log, config), bad output path
INCONSISTENT = 3  # an estimator found the data inconsistent with the model
INTERRUPTED = 130  # Ctrl-C (128 + SIGINT)
TERMINATED = 143  # SIGTERM (128 + 15)

TABLE = (
    (OK, "success"),
    (FAILED, "a solver did not converge or samples failed (results are written, flagged)"),
    (USAGE, "usage or input error: bad option, robot description, log, config or output path"),
    (INCONSISTENT, "data inconsistent with the model (an estimator's consistency check)"),
    (INTERRUPTED, "interrupted by Ctrl-C (outputs: the previous run's files are kept)"),
    (TERMINATED, "terminated by SIGTERM (outputs: the previous run's files are kept)"),
)


def epilog() -> str:
    """The exit-status table as help text."""
    return "exit status:\n" + "\n".join(f"  {code:>3}  {text}" for code, text in TABLE)


def for_result(result: Any) -> int:
    """Exit status of an estimator result: :data:`INCONSISTENT` when it reports data
    inconsistent with the model (``consistent`` False), :data:`FAILED` when it is not
    ``ok``/``converged`` (arrays: any sample), else :data:`OK`."""
    import numpy as np

    if not np.all(getattr(result, "consistent", True)):
        return INCONSISTENT
    for flag in ("ok", "converged"):
        if not np.all(getattr(result, flag, True)):
            return FAILED
    return OK
