"""Sphinx configuration of the cdpr_pin documentation (built in CI with -W)."""

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "docs"))
os.environ.setdefault("MPLBACKEND", "Agg")

project = "cdpr_pin"
author = "cdpr_pin developers"
copyright = "2026, cdpr_pin developers"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "sphinx_gallery.gen_gallery",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = [
    "_build",
    "_generated",
    "dev",
    "figures",
    "auto_examples/*.ipynb",
    "**/*.py.md5",
]
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]
suppress_warnings = ["myst.header", "myst.xref_missing", "config.cache"]

autodoc_typehints = "description"
autodoc_member_order = "bysource"
napoleon_numpy_docstring = True
napoleon_google_docstring = False

sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r".*\.py$",
    "ignore_pattern": r"__init__\.py|_common\.py",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "plot_gallery": "True",
}

html_theme = "furo"
html_title = "cdpr_pin"


def _write_cli_help() -> None:
    """docs/_generated/cli_help.md: the --help of every subcommand (included by cli.md)."""
    import argparse

    sys.path.insert(0, str(ROOT))
    from cdpr_pin.app.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    parts = []
    for name, subparser in sorted(sub.choices.items()):
        subparser.prog = f"cdpr {name}"
        parts.append(f"## `cdpr {name}`\n\n```text\n{subparser.format_help()}```\n")
    out = ROOT / "docs" / "_generated"
    out.mkdir(exist_ok=True)
    (out / "cli_help.md").write_text("\n".join(parts))


os.environ.setdefault("COLUMNS", "100")
_write_cli_help()
