"""Every fenced code block of README.md and docs/*.md runs exactly as shown.

Rules (the info string after the opening fence decides):

- ``python``: executed in a fresh namespace, in a fresh temporary directory (files a block
  writes stay there); warnings are errors, as in the rest of the suite.
- ``bash``: every command of the block (lines joined at ``\\``, split at ``&&`` and ``;``)
  that starts with ``cdpr`` runs through the CLI entry point in the block's temporary
  directory and must exit with status 0; ``pip``, ``pytest`` and ``sphinx-build`` are
  the installation and CI steps ``.ci/run`` executes and are not run here; any other
  command fails the test (show it in a ``text`` block instead).
- ``yaml``: parsed with ``yaml.safe_load``; ``json``: parsed with ``json.loads``.
- ``text``: deliberately not run (file excerpts, formats, output); MyST directives
  (``{toctree}``, ``{figure}``, ``{include}``, ...) are Sphinx's.

A fence without an info string, or with another one, fails. Blocks known to fail because of
an open issue owned elsewhere are listed in ``KNOWN_FAILURES`` (strict xfail: the test says
so as soon as they pass).
"""

from __future__ import annotations

import json
import re
import shlex
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
SKIPPED_DIRS = ("_build", "_generated", "auto_examples")
SETUP_COMMANDS = ("pip", "pytest", "sphinx-build")
RUN_KINDS = ("python", "bash", "yaml", "json")
FENCE = re.compile(r"^(?P<fence>`{3,}|~{3,})\s*(?P<info>[^`\s]*)")
#: (page, text in the block) -> reason; xfail(strict=True): remove the entry once it passes.
KNOWN_FAILURES: dict[tuple[str, str], str] = {}


@dataclass(frozen=True)
class Block:
    page: str  # path relative to the repository
    line: int  # line of the opening fence (1-based)
    info: str
    source: str

    @property
    def id(self) -> str:
        return f"{self.page}:{self.line}"


def pages() -> list[Path]:
    found = [ROOT / "README.md"]
    for path in sorted(DOCS.rglob("*.md")):
        if not any(part in SKIPPED_DIRS for part in path.relative_to(DOCS).parts):
            found.append(path)
    return found


def blocks_of(path: Path) -> list[Block]:
    """Fenced blocks (outermost only) of a Markdown page."""
    out, lines, k = [], path.read_text(encoding="utf-8").splitlines(), 0
    while k < len(lines):
        match = FENCE.match(lines[k])
        if not match:
            k += 1
            continue
        fence, start = match["fence"], k
        k += 1
        while k < len(lines) and not (
            lines[k].startswith(fence[0] * len(fence)) and not lines[k].strip(fence[0]).strip()
        ):
            k += 1
        body = "\n".join(lines[start + 1 : k]) + "\n"
        out.append(Block(str(path.relative_to(ROOT)), start + 1, match["info"], body))
        k += 1
    return out


ALL_BLOCKS = [block for page in pages() for block in blocks_of(page)]
RUNNABLE = [b for b in ALL_BLOCKS if b.info in RUN_KINDS]


def _param(block: Block):
    marks = [
        pytest.mark.xfail(strict=True, reason=reason)
        for (page, text), reason in KNOWN_FAILURES.items()
        if block.page == page and text in block.source
    ]
    return pytest.param(block, id=block.id, marks=marks)


def test_every_block_has_a_known_info_string():
    bad = [
        b.id
        for b in ALL_BLOCKS
        if b.info not in (*RUN_KINDS, "text") and not b.info.startswith("{")
    ]
    assert not bad, f"fences without a runnable or 'text' info string: {bad}"
    assert len(RUNNABLE) >= 15


def test_text_blocks_are_few():
    text = [b.id for b in ALL_BLOCKS if b.info == "text"]
    assert len(text) <= 0.6 * len(RUNNABLE), text


def commands(source: str) -> list[list[str]]:
    """Shell commands of a bash block (comments removed, split at ``&&`` and ``;``)."""
    out = []
    for line in source.replace("\\\n", " ").splitlines():
        lexer = shlex.shlex(line, posix=True, punctuation_chars=True)
        lexer.commenters = "#"
        words = []
        for token in [*lexer, ";"]:
            if token in ("&&", ";"):
                if words:
                    out.append(words)
                words = []
            else:
                words.append(token)
    return out


def run_bash(block: Block) -> None:
    from cdpr_pin.app.cli import main

    for words in commands(block.source):
        if words[0] in SETUP_COMMANDS:
            continue
        assert words[0] == "cdpr", f"{block.id}: not a cdpr command: {' '.join(words)}"
        status = main(words[1:])
        assert status == 0, f"{block.id}: `{' '.join(words)}` exited with {status}"


@pytest.mark.slow
@pytest.mark.parametrize("block", [_param(b) for b in RUNNABLE])
def test_block_runs(block, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    if block.info == "python":
        code = compile(block.source, block.id, "exec")
        exec(code, {"__name__": "__docs__"})
    elif block.info == "bash":
        run_bash(block)
    elif block.info == "yaml":
        assert yaml.safe_load(block.source) is not None
    else:
        json.loads(block.source)


LINK = re.compile(r"\]\(([^)\s]+)\)")


def test_docs_cite_no_file_outside_the_repository():
    texts = {p: p.read_text(encoding="utf-8") for p in pages()}
    texts.update({p: p.read_text(encoding="utf-8") for p in DOCS.glob("*.rst")})
    for path, text in texts.items():
        for outside in ("NOTES.md", "../shared", "/work/", "STYLE.md"):
            assert outside not in text, f"{path.relative_to(ROOT)} cites {outside}"
        for target in LINK.findall(text):
            if target.startswith(("http://", "https://", "#", "mailto:")):
                continue
            resolved = (path.parent / target.split("#")[0]).resolve()
            assert resolved.is_relative_to(ROOT), f"{path.name}: link outside the repo {target}"
            assert resolved.exists(), f"{path.relative_to(ROOT)}: broken link {target}"
