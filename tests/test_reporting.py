"""Progress reporting (tqdm bar on a terminal, plain lines otherwise, --quiet) and exit codes."""

from __future__ import annotations

import io
from types import SimpleNamespace

import numpy as np
import pytest

from cdpr_pin import reporting
from cdpr_pin.app import cli, exit_codes
from cdpr_pin.exceptions import DataInconsistentError


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_plain_periodic_lines_when_not_a_terminal():
    stream = io.StringIO()
    bar = reporting.Progress("work", 10, stream, interval=0.0)
    for k in range(1, 11):
        bar.update(k)
    lines = stream.getvalue().splitlines()
    assert "\r" not in stream.getvalue() and len(lines) == 10
    assert lines[-1].startswith("work: 10/10 (100 %)")
    quiet = io.StringIO()
    slow = reporting.Progress("work", 10, quiet, interval=3600.0)
    for k in range(1, 11):
        slow.update(k)
    assert quiet.getvalue().count("\n") == 1  # only the final line


def test_a_bar_on_a_terminal():
    stream = Terminal()
    bar = reporting.Progress("work", 5, stream)
    for k in range(1, 6):
        bar.update(k, "cost 1.5")
    assert "\r" in stream.getvalue() and "5/5" in stream.getvalue()


def test_unknown_total_and_quiet():
    stream = io.StringIO()
    counter = reporting.Progress("iterations", None, stream, interval=0.0)
    counter.update(3, "cost 2")
    counter.close()
    assert stream.getvalue().splitlines()[0].startswith("iterations: 3, cost 2")
    reporting.set_quiet(True)
    try:
        silent = io.StringIO()
        reporting.Progress("x", 3, silent, interval=0.0).update(3)
        reporting.progress(1, 3, "y", stream=silent)
        assert silent.getvalue() == ""
    finally:
        reporting.set_quiet(False)


def test_progress_function_keeps_one_indicator_per_label(capsys):
    for k in (1, 2, 3):
        reporting.progress(k, 3, "alpha")
    err = capsys.readouterr().err
    assert err.count("alpha: 3/3") == 1


def test_json_conversion():
    out = reporting.to_jsonable({"a": np.float64(np.nan), "b": np.arange(2), "c": (np.int64(1),)})
    assert out == {"a": None, "b": [0, 1], "c": [1]}


def test_exit_status_of_results():
    ok = SimpleNamespace(converged=True)
    assert exit_codes.for_result(ok) == exit_codes.OK
    assert exit_codes.for_result(SimpleNamespace(converged=False)) == exit_codes.FAILED
    assert exit_codes.for_result(SimpleNamespace(ok=np.array([True, False]))) == 1
    inconsistent = SimpleNamespace(converged=True, consistent=False)
    assert exit_codes.for_result(inconsistent) == exit_codes.INCONSISTENT


def test_data_inconsistent_error_exits_3(monkeypatch, capsys):
    from cdpr_pin.app.commands import ik

    def fail(args):
        raise DataInconsistentError("dsigma_2 residuals 40 sd: stuck encoder?")

    monkeypatch.setattr(ik, "run", fail)
    assert cli.main(["ik"]) == exit_codes.INCONSISTENT == 3
    assert "data inconsistent with the model: dsigma_2" in capsys.readouterr().err


@pytest.mark.parametrize(("exc", "code"), [(KeyboardInterrupt, 130), (cli.Terminated, 143)])
def test_interruptions_exit_with_their_status(monkeypatch, capsys, exc, code):
    from cdpr_pin.app.commands import ik

    def stop(args):
        raise exc()

    monkeypatch.setattr(ik, "run", stop)
    assert cli.main(["ik"]) == code
