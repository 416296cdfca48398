"""Safe outputs (issue 10): atomic files, run folders replaced in one step, and the kill test
(SIGTERM or SIGKILL during ``cdpr demo`` never leaves a mix of old and new files)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cdpr_pin.exceptions import OutputError
from cdpr_pin.outputs import MANIFEST, MARKER, RunFolder, atomic_path, read_manifest, write_text

DEMO_FILES = ("log.csv", "log.meta.json", "truth.json", "results.json", "calibration.png")


def test_atomic_write_keeps_the_old_file_on_error(tmp_path):
    path = tmp_path / "a.txt"
    write_text(path, "old")
    with pytest.raises(RuntimeError), atomic_path(path) as tmp:
        tmp.write_text("half")
        raise RuntimeError("disk full")
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]  # no temporary left
    with atomic_path(tmp_path / "b.npz") as tmp:
        assert tmp.suffix == ".npz" and tmp.parent == tmp_path
        np.savez(tmp, x=np.arange(3))
    assert np.load(tmp_path / "b.npz")["x"].tolist() == [0, 1, 2]


def test_run_folder_replaces_in_one_step(tmp_path):
    out = tmp_path / "run"
    with RunFolder(out, command="test").writing() as folder:
        assert folder != out and (folder / MARKER).is_file()
        write_text(folder / "a.txt", "1")
        assert not out.exists()  # nothing visible before the end
    assert sorted(p.name for p in out.iterdir()) == sorted([MANIFEST, "a.txt"])
    assert read_manifest(out)["files"] == ["a.txt"]
    with pytest.raises(OutputError, match="--force"):
        RunFolder(out)
    with pytest.raises(KeyboardInterrupt), RunFolder(out, force=True).writing() as folder:
        write_text(folder / "a.txt", "2")
        raise KeyboardInterrupt
    assert (out / "a.txt").read_text() == "1"  # interrupted: the previous run is intact
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # staging removed
    with RunFolder(out, force=True).writing() as folder:
        write_text(folder / "b.txt", "2")
    assert sorted(p.name for p in out.iterdir()) == sorted([MANIFEST, "b.txt"])  # no stale a.txt


def test_empty_existing_folder_is_fine(tmp_path):
    (tmp_path / "empty").mkdir()
    with RunFolder(tmp_path / "empty").writing() as folder:
        write_text(folder / "x.txt", "x")
    assert (tmp_path / "empty" / "x.txt").is_file()


# -- kill test ------------------------------------------------------------------------------
def _previous_run(out: Path) -> dict:
    with RunFolder(out, command="cdpr demo").writing() as folder:
        for name in DEMO_FILES:
            write_text(folder / name, f"OLD {name}")
    return {p.name: p.read_bytes() for p in out.iterdir()}


def _state(out: Path, old: dict) -> str:
    """'old' (exactly the previous files), 'new' (a complete new run), else 'MIX'."""
    now = {p.name: p.read_bytes() for p in out.iterdir()}
    if now == old:
        return "old"
    manifest = read_manifest(out)
    if manifest and set(manifest["files"]) | {MANIFEST} == set(now):
        if not any(v.startswith(b"OLD") for v in now.values()):
            return "new"
    return "MIX"


def _start_demo(out: Path) -> subprocess.Popen:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MPLBACKEND": "Agg"}  # fmt: skip
    cmd = [sys.executable, "-m", "cdpr_pin.app.cli", "demo", "--out", str(out), "--force",
           "--config", "P0", "--quiet", "--json"]  # fmt: skip
    return subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _wait_for_staging(out: Path, proc, timeout=300.0) -> Path:
    staging = out.with_name(f"{out.name}.incomplete-{proc.pid}")
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if (staging / "log.csv").exists():
            return staging
        time.sleep(0.005)
    pytest.fail(f"the demo never started writing (rc {proc.poll()})")


@pytest.mark.slow
@pytest.mark.parametrize("when", ["computing", "writing"])
def test_sigterm_during_demo_leaves_the_previous_run(tmp_path, when):
    out = tmp_path / "demo"
    old = _previous_run(out)
    proc = _start_demo(out)
    if when == "writing":
        _wait_for_staging(out, proc)
    else:
        time.sleep(3.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    state = _state(out, old)
    assert state != "MIX"
    assert proc.returncode == 143 and state == "old", (proc.returncode, state, err[-500:])
    assert b"terminated" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo"]  # staging cleaned up


@pytest.mark.slow
def test_sigkill_while_writing_leaves_a_marked_incomplete_folder(tmp_path):
    out = tmp_path / "demo"
    old = _previous_run(out)
    proc = _start_demo(out)
    staging = _wait_for_staging(out, proc)
    proc.kill()
    proc.communicate(timeout=60)
    assert _state(out, old) == "old"
    assert staging.is_dir() and "interrupted" in (staging / MARKER).read_text()
    assert staging.name.startswith("demo.incomplete-")


@pytest.mark.slow
def test_a_finished_demo_replaces_the_whole_folder(tmp_path):
    out = tmp_path / "demo"
    old = _previous_run(out)
    proc = _start_demo(out)
    _, err = proc.communicate(timeout=600)
    # 1: P0 (one swing) does not calibrate (thesis: it diverges); the run is finished anyway
    assert proc.returncode in (0, 1), err[-2000:]
    assert _state(out, old) == "new"
    results = json.loads((out / "results.json").read_text())
    assert set(results["files"].values()) | {MANIFEST} == {p.name for p in out.iterdir()}
