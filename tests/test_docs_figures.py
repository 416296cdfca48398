"""Every PNG in docs/figures appears, with a caption, on a page of the Sphinx toctree."""

from __future__ import annotations

import re
from pathlib import Path

DOCS = Path(__file__).resolve().parent.parent / "docs"
TOCTREE = re.compile(r"```\{toctree\}\n(.*?)```", re.S)
FIGURE = re.compile(r"^(`{3,})\{figure\}\s+(\S+)\n(.*?)^\1\s*$", re.S | re.M)
IMAGE = re.compile(r"!\[[^\]]*\]\(([^)]+\.png)\)")


def toctree_pages() -> list[Path]:
    """Markdown pages reachable from docs/index.md through {toctree} directives."""
    seen, todo = [], [DOCS / "index.md"]
    while todo:
        page = todo.pop()
        if page in seen or not page.is_file():
            continue
        seen.append(page)
        for body in TOCTREE.findall(page.read_text(encoding="utf-8")):
            for entry in body.splitlines():
                entry = entry.strip()
                if entry and not entry.startswith(":"):
                    todo.append((page.parent / entry).with_suffix(".md"))
    return seen


def captioned_figures(page: Path) -> dict[str, str]:
    """{png name: caption} of the {figure} directives of a page (options removed)."""
    out = {}
    for _, target, body in FIGURE.findall(page.read_text(encoding="utf-8")):
        caption = "\n".join(line for line in body.splitlines() if not line.startswith(":"))
        out[(page.parent / target).resolve().name] = caption.strip()
    return out


def test_the_toctree_holds_the_pages():
    names = {p.stem for p in toctree_pages()}
    assert {"getting_started", "conventions", "errata", "sensitivity", "calibration"} <= names


def test_every_figure_is_on_a_built_page_with_a_caption():
    pngs = sorted(p.name for p in (DOCS / "figures").glob("*.png"))
    assert len(pngs) >= 15
    shown = {}
    for page in toctree_pages():
        for name, caption in captioned_figures(page).items():
            if caption:
                shown.setdefault(name, page.name)
    missing = [name for name in pngs if name not in shown]
    assert not missing, f"figures not shown with a caption on any toctree page: {missing}"


def test_referenced_figures_exist_and_plain_images_are_not_used():
    for page in toctree_pages():
        text = page.read_text(encoding="utf-8")
        for _, target, _ in FIGURE.findall(text):
            assert (page.parent / target).is_file(), (page.name, target)
        assert not IMAGE.findall(text), f"{page.name}: use a captioned {{figure}} directive"
