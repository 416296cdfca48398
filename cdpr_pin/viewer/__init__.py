"""Meshcat view of a cable robot and of workspace maps (headless server, HTML export)."""

from .colors import ColorScale
from .session import Viewer, export_html, show

__all__ = ["ColorScale", "Viewer", "export_html", "show"]
