"""Safe outputs: every file is written to a temporary name and renamed into place.

- :func:`atomic_path` (a context manager giving a temporary path beside the target, for
  writers that take a path: ``savefig``, ``np.savez``), :func:`write_text`,
  :func:`write_bytes`, :func:`write_json`: a crash, a full disk or a signal leaves either
  the previous file or the new one, never a truncated file.
- :func:`check_output_file`: validate a ``--out FILE`` before any long computation.
- :class:`RunFolder`: the output folder of a run (``cdpr simulate``, ``sensitivity``,
  ``demo``). Checked at once (a file in the way, a folder that cannot be created, another
  run's files without ``force``); the files are written into a staging folder
  ``NAME.incomplete-PID`` next to it, marked by an ``INCOMPLETE.txt``, and the staging folder
  replaces ``NAME`` in one rename at the end. An interrupted run therefore leaves the
  previous run's folder intact (plus, after SIGKILL, a clearly marked staging folder), never
  a mix of old and new files. Each finished folder holds a manifest :data:`MANIFEST`
  naming the command and its files; a folder with other files is never replaced.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from cdpr_pin.exceptions import OutputError
from cdpr_pin.reporting import to_jsonable

MANIFEST = "cdpr_run.json"
MARKER = "INCOMPLETE.txt"
MANIFEST_FORMAT = "cdpr_pin.run/1"


def _temporary_name(path: Path) -> Path:
    # keep the suffix: savefig and np.savez choose the format from it
    return path.with_name(f".{path.stem}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}{path.suffix}")


def _check_parent(path: Path, what: str) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.exists():
        raise OutputError(f"{what} {path}: the folder {parent} does not exist; create it first")
    if not parent.is_dir():
        raise OutputError(f"{what} {path}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{what} {path}: the folder {parent} is not writable")


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is renamed to ``path``.

    On an exception (or a signal turned into one) the temporary file is removed and
    ``path`` keeps its previous content.
    """
    path = Path(path)
    _check_parent(path, "output")
    if path.is_dir():
        raise OutputError(f"output {path}: is a folder, expected a file name")
    tmp = _temporary_name(path)
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc}") from exc
    finally:
        if tmp.exists():
            tmp.unlink()


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file + rename, fsynced)."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    return Path(path)


def write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return write_bytes(path, text.encode("utf-8"))


def write_json(path: str | Path, payload: Any) -> Path:
    """Write ``payload`` (numpy values allowed; NaN -> null) as indented JSON, atomically."""
    text = json.dumps(to_jsonable(payload), indent=2, allow_nan=False)
    return write_text(path, text + "\n")


def check_output_file(path: str | Path, force: bool = False, what: str = "--out") -> Path:
    """Validate an output file name before a computation: its folder exists and is writable,
    it is not a folder, and it does not exist unless ``force``."""
    path = Path(path)
    _check_parent(path, what)
    if path.is_dir():
        raise OutputError(f"{what} {path}: is a folder, expected a file name")
    if path.exists() and not force:
        raise OutputError(f"{what} {path}: the file exists; use --force to replace it")
    return path


def _block_signals() -> Any:
    """Block SIGINT/SIGTERM (POSIX) around the final renames; returns the previous mask."""
    if not hasattr(signal, "pthread_sigmask"):
        return None
    return signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})


def _restore_signals(mask: Any) -> None:
    if mask is not None:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)


def read_manifest(folder: str | Path) -> dict | None:
    """The manifest of a finished run folder, or None when there is none (or unreadable)."""
    try:
        data = json.loads((Path(folder) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("format") == MANIFEST_FORMAT else None


class RunFolder:
    """Output folder of one run, validated at construction, replaced in one rename.

    >>> run = RunFolder("out", force=False, command="cdpr demo")   # checks now
    >>> ...                                                         # long computation
    >>> with run.writing() as folder:                               # staging folder
    ...     write_text(folder / "a.txt", "...")
    """

    def __init__(
        self,
        path: str | Path,
        force: bool = False,
        command: str = "",
        metadata: dict[str, Any] | None = None,
    ) -> None:
        self.path = Path(os.path.abspath(path))
        self.force = bool(force)
        self.command = command
        self.metadata = dict(metadata or {})
        self.started = time.time()
        self.check()

    def check(self) -> None:
        """Raise :class:`OutputError` if the run could not write its folder."""
        path = self.path
        cwd = Path.cwd()
        if path == cwd or path in cwd.parents:
            raise OutputError(
                f"--out {path}: the current folder (or one above it) cannot be replaced; give a "
                "subfolder, e.g. --out results"
            )
        if path.exists() and not path.is_dir():
            raise OutputError(f"--out {path}: is a file, expected a folder")
        ancestor = path
        while not ancestor.exists():
            ancestor = ancestor.parent
        if not ancestor.is_dir():
            raise OutputError(f"--out {path}: {ancestor} is a file, not a folder")
        if not os.access(ancestor, os.W_OK | os.X_OK):
            raise OutputError(f"--out {path}: {ancestor} is not writable")
        if path.is_dir():
            self._check_contents()

    def _check_contents(self) -> None:
        entries = sorted(p.name for p in self.path.iterdir())
        if not entries:
            return
        manifest = read_manifest(self.path)
        if manifest is None:
            shown = ", ".join(entries[:5]) + (", ..." if len(entries) > 5 else "")
            raise OutputError(
                f"--out {self.path}: the folder is not empty and holds no cdpr run ({shown}); "
                "choose an empty or new folder"
            )
        owned = {MANIFEST, *manifest.get("files", [])}
        foreign = [e for e in entries if e not in owned]
        if foreign:
            raise OutputError(
                f"--out {self.path}: besides the files of a previous run it holds {foreign}; "
                "choose another folder (cdpr never deletes files it did not write)"
            )
        if not self.force:
            raise OutputError(
                f"--out {self.path}: holds the files of a previous run "
                f"({manifest.get('command', '?')!r}, {len(owned) - 1} files); "
                "use --force to replace them or choose another folder"
            )

    @contextlib.contextmanager
    def writing(self) -> Iterator[Path]:
        """Yield the staging folder; on success it replaces :attr:`path` with a manifest."""
        self.check()
        staging = self.path.with_name(f"{self.path.name}.incomplete-{os.getpid()}")
        if staging.exists():
            shutil.rmtree(staging)
        try:
            staging.mkdir(parents=True)
            (staging / MARKER).write_text(
                f"Partial output of an unfinished cdpr run ({self.command}), started "
                f"{time.strftime('%Y-%m-%d %H:%M:%S', time.localtime(self.started))}.\n"
                f"When the run finishes, this folder replaces {self.path.name}/; if you see "
                "it, the run was interrupted: delete it.\n",
                encoding="utf-8",
            )
        except OSError as exc:
            raise OutputError(f"cannot create {staging}: {exc}") from exc
        try:
            yield staging
            self._commit(staging)
        finally:
            if staging.exists():
                shutil.rmtree(staging, ignore_errors=True)

    def _commit(self, staging: Path) -> None:
        (staging / MARKER).unlink()
        files = sorted(str(p.relative_to(staging)) for p in staging.iterdir())
        manifest = {
            "format": MANIFEST_FORMAT,
            "command": self.command,
            "files": files,
            "elapsed_s": time.time() - self.started,
            "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            **self.metadata,
        }
        write_json(staging / MANIFEST, manifest)
        self.check()  # nothing foreign appeared meanwhile
        old = self.path.with_name(f"{self.path.name}.previous-{os.getpid()}")
        mask = _block_signals()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            if self.path.is_dir() and any(self.path.iterdir()):
                os.replace(self.path, old)
            os.replace(staging, self.path)
        except OSError as exc:
            if old.exists() and not self.path.exists():
                os.replace(old, self.path)
            raise OutputError(f"cannot move the results into {self.path}: {exc}") from exc
        finally:
            _restore_signals(mask)
        if old.exists():
            shutil.rmtree(old, ignore_errors=True)
